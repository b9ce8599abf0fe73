"""uuv_mujoco: an underactuated UUV in MuJoCo with the robust tracking controller of
Baviskar, Feemster, Dawson and Xian.

Subpackages: :mod:`uuv_mujoco.paper` (the paper's mathematics, numpy only),
:mod:`uuv_mujoco.plant` (the MuJoCo plant), :mod:`uuv_mujoco.analytic` (eqs. (1)-(5) with
scipy), :mod:`uuv_mujoco.compare`.
"""

__version__ = "0.1.0"

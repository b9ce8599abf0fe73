"""Theorem 1's monitors along a run, every row in one compiled pass.

:func:`batched_monitors` returns what ``uuv_mujoco.closed_loop.monitors`` returns (the same
dict, keys and constants; the monitors' table is in :mod:`uuv_mujoco.closed_loop`), with the
per-row work (sampling p_d, the continuous law (7)-(31), V of (35), the margins of (14), (29)
and (40)) done by :func:`~uuv_mujoco.paper.monitor_kernel.monitor_rows` instead of a Python loop
over the rows. ``tests/test_monitor_kernel.py`` compares the two on every row.

=========  ======================  =====  ========================================================
symbol     code name               unit   meaning
=========  ======================  =====  ========================================================
t          ``t``                   s      the logged times (n,)
x          ``x``                   mixed  the logged states (n, 13): p (m, inertial), q, v (m/s,
                                          body), ω (rad/s, body)
θ1, θ2     ``th1``, ``th2``        —      the true vehicle's, (3) and (28)
θ̂1, θ̂2     ``theta1_hat``, …       —      the law's estimates
=========  ======================  =====  ========================================================
"""

from __future__ import annotations

import numpy as np

from .laws.registry import law_theorem
from .paper.controller import theta2
from .paper.fast import N_OUT, O_U1, O_U2, O_UBAR1
from .paper.monitor_kernel import monitor_rows, monitor_rows_sampled
from .paper.theorem import Theorem1Law, lyapunov_bound, theorem1_constants
from .paper.vehicle import VehicleParams
from .scenario import Scenario

__all__ = ["batched_monitors", "assemble", "monitor_law"]


def monitor_law(law, vehicle: VehicleParams, trajectory=None):
    """(what the monitors need, :class:`~uuv_mujoco.paper.theorem.Theorem1Law`; the trajectory)
    of ``law``: a law's own ``theorem1()`` (the run's law, never built again), the result of
    one, or a scenario of the paper's law (its law built once, here); any other law is refused
    (Theorem 1 is about (7)-(31))."""
    if isinstance(law, Scenario):
        trajectory = law.trajectory if trajectory is None else trajectory
        law = law.make_controller(vehicle, "analytic")  # the continuous form
    theorem = law if isinstance(law, Theorem1Law) else law_theorem(law)
    if theorem is None:
        raise TypeError(f"Theorem 1's monitors are for the paper's law, not {type(law).__name__}")
    trajectory = theorem.trajectory if trajectory is None else trajectory
    return theorem, trajectory


def batched_monitors(law, vehicle: VehicleParams, t: np.ndarray, x: np.ndarray,
                     trajectory=None) -> tuple[dict, dict]:
    """Theorem 1 along a run: the margins, V(t) and its bound (42), and the constants.

    The arguments and the result are those of ``uuv_mujoco.closed_loop.monitors``: ``law`` is the
    paper's law that drove the run or its ``theorem1()`` (the monitors use the continuous law's
    definitions whatever its form), or a scenario of the paper's law; ``trajectory`` the p_d the run tracked
    (default: the law's, or the scenario's). A trajectory with a packed form (``native()``) is
    sampled inside the kernel; any other is sampled here, row by row, first.
    """
    law, trajectory = monitor_law(law, vehicle, trajectory)
    th1 = vehicle.theta1
    th2 = theta2(vehicle.J, vehicle.g, th1)
    th1_tilde = np.asarray(law.theta1_hat, float) - np.asarray(th1, float)  # (14)
    th2_tilde = np.asarray(th2, float) - np.asarray(law.theta2_hat, float)  # (29)
    M, J = np.asarray(vehicle.M, float), np.ascontiguousarray(vehicle.J, float)
    G = law.gains
    consts = theorem1_constants(G, M, J, trajectory.speed_bound())
    Mi = 1.0 / M
    t = np.ascontiguousarray(t, float)
    x = np.ascontiguousarray(x, float)
    n = len(t)
    V, m1, m2, m40 = (np.zeros(n) for _ in range(4))
    out0 = np.zeros(N_OUT)
    law_args = (law.cfg, law.theta1_hat, law.theta2_hat, law.delta2, J, Mi, float(G.delta1),
                float(consts["eta0"]), th1_tilde, th2_tilde, V, m1, m2, m40, out0)
    native = getattr(trajectory, "native", None)
    if callable(native):
        kind, prm = native()
        monitor_rows(int(kind), np.ascontiguousarray(prm, float), t, x, *law_args)
    else:
        samples = np.zeros((n, 4, 3))
        for k in range(n):
            trajectory.sample(t[k], samples[k])
        monitor_rows_sampled(samples, x, *law_args)
    return assemble(t, V, m1, m2, m40, out0 if n else None, consts, G, Mi), consts


def assemble(t, V, m1, m2, m40, out0, consts: dict, gains, Mi) -> dict:
    """The monitors' dict from the per-row arrays: V (35) and its bound (42), the margins of
    (14), (29), (40), the one number of (41), and what the continuous law asks for at the first
    row (``out0``, its ``out``; None without rows)."""
    o = out0
    start = {"u1_N": float(o[O_U1]), "u2_Nm": float(np.abs(o[O_U2:O_U2 + 3]).max()),
             "demanded_w_radps": float(np.linalg.norm(o[O_UBAR1 + 1:O_UBAR1 + 3]))} if o is not None else {}
    bound = lyapunov_bound(t, V[0], consts["c"], consts["eps"])
    return {
        "V": V,
        "V_bound": bound,
        "margin_bound": bound - V,
        "margin_rho1": m1,
        "margin_rho2": m2,
        "margin_eq40": m40,
        "margin_eq41": float(2.0 * gains.alpha * float(np.min(Mi)) - consts["eps3"]),
        "start": start,
    }

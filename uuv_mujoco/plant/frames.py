"""The one place where MuJoCo's free-joint coordinates meet the paper's variables.

=================  ==================  ======  ===============================================
paper              MuJoCo              unit    frame
=================  ==================  ======  ===============================================
p                  qpos[a:a+3]         m       inertial (world)
q = [q0, qv]       qpos[a+3:a+7]       --      body -> world, scalar first (same convention)
v                  Rᵀ qvel[b:b+3]      m/s     MuJoCo: world frame; paper: body frame
ω                  qvel[b+3:b+6]       rad/s   body frame in both
u1                 ctrl['u1']          N       body x
u2                 ctrl['u2_x/y/z']    N m     body axes
=================  ==================  ======  ===============================================

``a = jnt_qposadr``, ``b = jnt_dofadr`` of the free joint; R = R(q) of eq. (2).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .. import _numba_cache  # noqa: F401  (the package-wide cache stamp: before the first kernel)
from ..paper.dynamics import State
from ..paper.kinematics import rotate, rotate_t, rotation_entries

__all__ = ["state_from_mujoco", "mujoco_from_state", "paper_state_into", "exploded"]


def state_from_mujoco(qpos: np.ndarray, qvel: np.ndarray, qposadr: int = 0, dofadr: int = 0) -> State:
    """(p, q, v, ω) from qpos/qvel; q is normalised (MuJoCo normalises it on every step)."""
    q = np.array(qpos[qposadr + 3 : qposadr + 7], dtype=float)
    q /= np.linalg.norm(q)
    R = rotation_entries(float(q[0]), float(q[1]), float(q[2]), float(q[3]))
    a = dofadr
    return State(
        p=np.array(qpos[qposadr : qposadr + 3]),
        q=q,
        v=np.array(rotate_t(R, float(qvel[a]), float(qvel[a + 1]), float(qvel[a + 2]))),
        w=np.array(qvel[dofadr + 3 : dofadr + 6]),
    )


def mujoco_from_state(state: State) -> tuple[np.ndarray, np.ndarray]:
    """(qpos, qvel) of the free joint (7 and 6 entries) for a paper state."""
    qpos = np.concatenate([state.p, state.q])
    R = rotation_entries(*(float(c) for c in state.q))
    qvel = np.concatenate([rotate(R, *(float(c) for c in state.v)), state.w])
    return qpos, qvel


@numba.njit(cache=True)
def paper_state_into(qpos, qvel, out):
    """The closed loops' fast path of :func:`state_from_mujoco` for the free joint's own slices
    (qpos 7, qvel 6): writes x = [p, q, v, ω] (13) into ``out``, q normalised, v = Rᵀqvel[0:3]."""
    n = math.sqrt(qpos[3] ** 2 + qpos[4] ** 2 + qpos[5] ** 2 + qpos[6] ** 2)
    q0, q1, q2, q3 = qpos[3] / n, qpos[4] / n, qpos[5] / n, qpos[6] / n
    out[0], out[1], out[2] = qpos[0], qpos[1], qpos[2]
    out[3], out[4], out[5], out[6] = q0, q1, q2, q3
    out[7], out[8], out[9] = rotate_t(rotation_entries(q0, q1, q2, q3), qvel[0], qvel[1], qvel[2])  # Rᵀ, R of (2)
    out[10], out[11], out[12] = qvel[3], qvel[4], qvel[5]


#: beyond these the state is taken as having exploded (a run stops, naming the quantity)
EXPLODED_POSITION_M = 1e6
EXPLODED_SPEED_MPS = 1e4
EXPLODED_RATE_RADPS = 1e7


@numba.njit(cache=True)
def exploded(x) -> int:
    """0 if x = [p, q, v, ω] is finite and within the limits above, else 1 (p), 2 (q), 3 (v), 4 (ω)."""
    for i in range(3):
        if not abs(x[i]) <= EXPLODED_POSITION_M:
            return 1
    for i in range(3, 7):
        if not abs(x[i]) <= 1.0 + 1e-6:
            return 2
    for i in range(7, 10):
        if not abs(x[i]) <= EXPLODED_SPEED_MPS:
            return 3
    for i in range(10, 13):
        if not abs(x[i]) <= EXPLODED_RATE_RADPS:
            return 4
    return 0

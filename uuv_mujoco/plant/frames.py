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

import numpy as np

from ..paper.dynamics import State
from ..paper.kinematics import rotation

__all__ = ["state_from_mujoco", "mujoco_from_state"]


def state_from_mujoco(qpos: np.ndarray, qvel: np.ndarray, qposadr: int = 0, dofadr: int = 0) -> State:
    """(p, q, v, ω) from qpos/qvel; q is normalised (MuJoCo normalises it on every step)."""
    q = np.array(qpos[qposadr + 3 : qposadr + 7], dtype=float)
    q /= np.linalg.norm(q)
    R = rotation(q)
    return State(
        p=np.array(qpos[qposadr : qposadr + 3]),
        q=q,
        v=R.T @ qvel[dofadr : dofadr + 3],
        w=np.array(qvel[dofadr + 3 : dofadr + 6]),
    )


def mujoco_from_state(state: State) -> tuple[np.ndarray, np.ndarray]:
    """(qpos, qvel) of the free joint (7 and 6 entries) for a paper state."""
    qpos = np.concatenate([state.p, state.q])
    qvel = np.concatenate([rotation(state.q) @ state.v, state.w])
    return qpos, qvel

"""Attitude and translational kinematics of the paper, eqs. (1)-(4) and (6).

Pure numpy. Quaternions are scalar-first, ``q = [q0, qv]`` (Hamilton), and describe the
orientation of the body frame B relative to the inertial frame I.

=========  =============================  ========  =====================
symbol     code name                      unit      frame
=========  =============================  ========  =====================
q = [q0,   ``q`` (shape (4,))             --        B relative to I
qv]
ω          ``w``                          rad/s     B (body)
R(q)       ``rotation(q)``                --        maps B-coordinates to I
S(ξ)       ``skew(xi)``                   --        --
p          ``p``                          m         I
v          ``v``                          m/s       B
=========  =============================  ========  =====================

References
----------
Baviskar, Feemster, Dawson, Xian, "Tracking Control of an Underactuated Unmanned
Underwater Vehicle", eqs. (1)-(4), (6). The sign of the S(qv) term of (2) is printed as
"-"; only "+" agrees with (1) and property I of (6), Ṙ = R S(ω) (see
docs/paper.md, "The paper's printed inconsistencies", and ``tests/test_kinematics.py``).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "skew",
    "rotation",
    "quat_derivative",
    "quat_multiply",
    "quat_conjugate",
    "quat_from_rotvec",
    "orientation_error_angle",
    "to_body",
]


def skew(xi: np.ndarray) -> np.ndarray:
    """S(ξ) of eq. (3): ``skew(a) @ b == np.cross(a, b)``."""
    x1, x2, x3 = xi
    return np.array([[0.0, -x3, x2], [x3, 0.0, -x1], [-x2, x1, 0.0]])


def rotation(q: np.ndarray) -> np.ndarray:
    """R(q) of eq. (2), body -> inertial, with the consistent sign ``+2 q0 S(qv)``.

    R = (q0² − qvᵀqv) I₃ + 2 qv qvᵀ + 2 q0 S(qv).   (2, sign corrected)
    """
    q0 = q[0]
    qv = q[1:4]
    return (q0 * q0 - qv @ qv) * np.eye(3) + 2.0 * np.outer(qv, qv) + 2.0 * q0 * skew(qv)


def quat_derivative(q: np.ndarray, w: np.ndarray) -> np.ndarray:
    """q̇ of eq. (1): q̇v = ½(qv × ω + q0 ω), q̇0 = −½ qvᵀω, with ω in the body frame."""
    q0 = q[0]
    qv = q[1:4]
    dq = np.empty(4)
    dq[0] = -0.5 * (qv @ w)
    dq[1:4] = 0.5 * (np.cross(qv, w) + q0 * w)
    return dq


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a ⊗ b (scalar first); rotation(a ⊗ b) = rotation(a) @ rotation(b)."""
    a0, av = a[0], a[1:4]
    b0, bv = b[0], b[1:4]
    out = np.empty(4)
    out[0] = a0 * b0 - av @ bv
    out[1:4] = a0 * bv + b0 * av + np.cross(av, bv)
    return out


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """q* = [q0, −qv], the inverse of a unit quaternion."""
    return np.array([q[0], -q[1], -q[2], -q[3]])


def quat_from_rotvec(phi: np.ndarray) -> np.ndarray:
    """Unit quaternion of a rotation by |φ| about φ/|φ| (the exponential map)."""
    angle = float(np.linalg.norm(phi))
    if angle < 1e-300:
        return np.array([1.0, 0.0, 0.0, 0.0])
    axis = np.asarray(phi, dtype=float) / angle
    return np.concatenate([[np.cos(0.5 * angle)], np.sin(0.5 * angle) * axis])


def orientation_error_angle(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """Angle (rad, in [0, π]) of the rotation between orientations ``qa`` and ``qb``.

    Accepts shape (4,) or (N, 4). Uses 2·atan2(‖vec(qa* ⊗ qb)‖, |scalar|), which keeps full
    precision for small angles (arccos of the dot product would not).
    """
    single = np.ndim(qa) == 1 and np.ndim(qb) == 1
    qa = np.atleast_2d(qa)
    qb = np.atleast_2d(qb)
    a0, av = qa[:, :1], qa[:, 1:]
    b0, bv = qb[:, :1], qb[:, 1:]
    scalar = (a0 * b0 + np.sum(av * bv, axis=1, keepdims=True))[:, 0]
    vec = a0 * bv - b0 * av - np.cross(av, bv)
    angle = 2.0 * np.arctan2(np.linalg.norm(vec, axis=1), np.abs(scalar))
    return float(angle[0]) if single else angle


def to_body(q: np.ndarray, d: np.ndarray) -> np.ndarray:
    """R(q)ᵀ d for rows of unit quaternions q (N, 4) and vectors d (N, 3), R of (2).

    Rᵀd = d − 2q0 (qv × d) + 2 qv × (qv × d): the rotation by the conjugate quaternion.
    """
    q = np.asarray(q, float)
    d = np.asarray(d, float)
    q0, qv = q[..., 0:1], q[..., 1:4]
    c = np.cross(qv, d)
    return d - 2.0 * q0 * c + 2.0 * np.cross(qv, c)

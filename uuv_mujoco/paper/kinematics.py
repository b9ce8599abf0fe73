"""Attitude and translational kinematics of the paper, eqs. (1)-(4) and (6).

Numpy, and numba for R(q): :func:`rotation_entries` (with :func:`rotate`, :func:`rotate_t` and
:func:`body_from_inertial`) is the one implementation of R(q) of (2); the kernels, the passive
callback and the numpy functions here (:func:`rotation`, :func:`to_body`) all call it, so every
module forms R(q) and Rᵀx with the same operations. Quaternions are scalar-first, ``q = [q0, qv]``
(Hamilton), and describe the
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

import numba
import numpy as np

from .. import _numba_cache  # noqa: F401  (the package-wide cache stamp: before the first kernel)

__all__ = [
    "skew",
    "rotation",
    "rotation_entries",
    "cross",
    "quat_rate",
    "rotate",
    "rotate_t",
    "body_from_inertial",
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


@numba.njit(cache=True, inline="always")
def rotation_entries(q0, q1, q2, q3):
    """R(q) of eq. (2), body -> inertial, sign corrected, as a row-major 9-tuple (R00, R01, ..., R22).

    R = (q0² − qvᵀqv) I₃ + 2 qv qvᵀ + 2 q0 S(qv), entry by entry: R00 = q0² + q1² − q2² − q3²,
    R01 = 2(q1q2 − q0q3), ... (each sum left to right). The one R(q) of the package: compiled
    callers inline it, Python callers get the tuple (:func:`rotation` makes it a matrix).
    """
    return (q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3, 2.0 * (q1 * q2 - q0 * q3), 2.0 * (q1 * q3 + q0 * q2),
            2.0 * (q1 * q2 + q0 * q3), q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3, 2.0 * (q2 * q3 - q0 * q1),
            2.0 * (q1 * q3 - q0 * q2), 2.0 * (q2 * q3 + q0 * q1), q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3)


@numba.njit(cache=True, inline="always")
def rotate(R, x0, x1, x2):
    """R x for R the 9-tuple of :func:`rotation_entries` (body -> inertial), each row summed left to right."""
    return (R[0] * x0 + R[1] * x1 + R[2] * x2,
            R[3] * x0 + R[4] * x1 + R[5] * x2,
            R[6] * x0 + R[7] * x1 + R[8] * x2)


@numba.njit(cache=True, inline="always")
def rotate_t(R, x0, x1, x2):
    """Rᵀ x for R the 9-tuple of :func:`rotation_entries` (inertial -> body), each column summed top down."""
    return (R[0] * x0 + R[3] * x1 + R[6] * x2,
            R[1] * x0 + R[4] * x1 + R[7] * x2,
            R[2] * x0 + R[5] * x1 + R[8] * x2)


@numba.njit(cache=True, inline="always")
def body_from_inertial(q0, q1, q2, q3, d0, d1, d2):
    """R(q)ᵀ d without forming R: d − 2q0 (qv × d) + 2 qv × (qv × d), the rotation by the conjugate
    quaternion (:func:`to_body`'s form, for rows of logged states)."""
    c0 = q2 * d2 - q3 * d1
    c1 = q3 * d0 - q1 * d2
    c2 = q1 * d1 - q2 * d0
    tq = 2.0 * q0
    return ((d0 - tq * c0) + 2.0 * (q2 * c2 - q3 * c1),
            (d1 - tq * c1) + 2.0 * (q3 * c0 - q1 * c2),
            (d2 - tq * c2) + 2.0 * (q1 * c1 - q2 * c0))


def rotation(q: np.ndarray) -> np.ndarray:
    """R(q) of eq. (2) as a (3, 3) array: :func:`rotation_entries`.

    R = (q0² − qvᵀqv) I₃ + 2 qv qvᵀ + 2 q0 S(qv).   (2, sign corrected)
    """
    return np.array(rotation_entries(float(q[0]), float(q[1]), float(q[2]), float(q[3]))).reshape(3, 3)


@numba.njit(cache=True, inline="always")
def cross(a, b):
    """S(a) b = a × b of eq. (3) for 3-tuples (or 3-arrays), as a 3-tuple."""
    return a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]


@numba.njit(cache=True, inline="always")
def quat_rate(q0, q1, q2, q3, w0, w1, w2):
    """q̇ of eq. (1) as a 4-tuple: q̇0 = −½ qvᵀω, q̇v = ½(q0 ω + qv × ω), ω in the body frame."""
    return (-0.5 * (q1 * w0 + q2 * w1 + q3 * w2),
            0.5 * (q0 * w0 + q2 * w2 - q3 * w1),
            0.5 * (q0 * w1 + q3 * w0 - q1 * w2),
            0.5 * (q0 * w2 + q1 * w1 - q2 * w0))


def quat_derivative(q: np.ndarray, w: np.ndarray) -> np.ndarray:
    """q̇ of eq. (1): q̇v = ½(qv × ω + q0 ω), q̇0 = −½ qvᵀω, with ω in the body frame (:func:`quat_rate`)."""
    return np.array(quat_rate(float(q[0]), float(q[1]), float(q[2]), float(q[3]),
                              float(w[0]), float(w[1]), float(w[2])))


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


@numba.njit(cache=True)
def _to_body_rows(q, d, out):
    for k in range(q.shape[0]):
        out[k, 0], out[k, 1], out[k, 2] = body_from_inertial(q[k, 0], q[k, 1], q[k, 2], q[k, 3],
                                                             d[k, 0], d[k, 1], d[k, 2])


def to_body(q: np.ndarray, d: np.ndarray) -> np.ndarray:
    """R(q)ᵀ d for rows of unit quaternions q (N, 4) and vectors d (N, 3), R of (2).

    Rᵀd = d − 2q0 (qv × d) + 2 qv × (qv × d): the rotation by the conjugate quaternion
    (:func:`body_from_inertial`, row by row; q and d broadcast against each other).
    """
    q = np.asarray(q, float)
    d = np.asarray(d, float)
    shape = np.broadcast_shapes(q.shape[:-1], d.shape[:-1])
    qb = np.ascontiguousarray(np.broadcast_to(q, shape + (4,)).reshape(-1, 4))
    db = np.ascontiguousarray(np.broadcast_to(d, shape + (3,)).reshape(-1, 3))
    out = np.empty((qb.shape[0], 3))
    _to_body_rows(qb, db, out)
    return out.reshape(shape + (3,))

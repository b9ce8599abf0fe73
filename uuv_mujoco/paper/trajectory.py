"""Desired trajectories p_d(t) with three analytic derivatives (Section III requires p_d,
ṗ_d, p̈_d, p⃛_d bounded).

=========  ==========  ======  ========
symbol     code name   unit    frame
=========  ==========  ======  ========
p_d        ``pd``      m       inertial
ṗ_d        ``dpd``     m/s     inertial
p̈_d        ``ddpd``    m/s²    inertial
p⃛_d        ``dddpd``   m/s³    inertial
=========  ==========  ======  ========
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from .. import _numba_cache  # noqa: F401  (the package-wide cache stamp: before the first kernel)

__all__ = ["SoftStart", "Helix", "Lawnmower", "TrajectorySample", "TRAJECTORIES", "sample_kernel"]

# Compiled samplers: every trajectory's ``sample`` calls its kernel, and the native closed loop
# (:mod:`uuv_mujoco.native`) calls :func:`sample_kernel` with the same packed parameters
# (``trajectory.native()``), so both loops see p_d, ṗ_d, p̈_d, p⃛_d bit for bit alike.
KIND_SOFT_START, KIND_HELIX, KIND_LAWNMOWER = 0, 1, 2


@numba.njit(cache=True, nogil=True)
def _soft_start(prm, t, out):
    """(48)-(49); prm = a (3), k, τ (3)."""
    k = prm[3]
    for i in range(3):
        s = t - prm[4 + i]
        if s < 0.0:
            for j in range(4):
                out[j, i] = 0.0
            continue
        a = prm[i]
        s2 = s * s
        s3 = s2 * s
        f = math.exp(-k * s3)
        out[0, i] = a * (1.0 - f)
        out[1, i] = 3.0 * a * k * s2 * f
        out[2, i] = a * f * (6.0 * k * s - 9.0 * k * k * s3 * s)
        out[3, i] = a * f * (6.0 * k - 54.0 * k * k * s3 + 27.0 * k * k * k * s3 * s3)


@numba.njit(cache=True, nogil=True)
def _helix(prm, t, out):
    """prm = radius, rate, climb, centre (3)."""
    R, w, climb = prm[0], prm[1], prm[2]
    ct, st = math.cos(w * t), math.sin(w * t)
    out[0, 0] = prm[3] + R * ct
    out[0, 1] = prm[4] + R * st
    out[0, 2] = prm[5] + climb * t
    out[1, 0] = -R * w * st
    out[1, 1] = R * w * ct
    out[1, 2] = climb
    out[2, 0] = -R * w * w * ct
    out[2, 1] = -R * w * w * st
    out[2, 2] = 0.0
    out[3, 0] = R * w * w * w * st
    out[3, 1] = -R * w * w * w * ct
    out[3, 2] = 0.0


@numba.njit(cache=True, nogil=True)
def _lawnmower(prm, t, out):
    """prm = length, spacing, period, sharpness, depth, centre (2)."""
    L, d, T, k = prm[0], prm[1], prm[2], prm[3]
    c = math.pi / T
    A = 0.5 * L / math.tanh(k)
    phi = c * t
    sp, cp = math.sin(phi), math.cos(phi)
    u, u1, u2, u3 = sp, c * cp, -c * c * sp, -(c * c * c) * cp
    g = math.tanh(k * u)
    g1 = k * (1.0 - g * g)
    g2 = -2.0 * k * k * g * (1.0 - g * g)
    g3 = -2.0 * k * k * k * (1.0 - g * g) * (1.0 - 3.0 * g * g)
    out[0, 0] = prm[5] + A * g
    out[1, 0] = A * g1 * u1
    out[2, 0] = A * (g2 * u1 * u1 + g1 * u2)
    out[3, 0] = A * (g3 * u1 * u1 * u1 + 3.0 * g2 * u1 * u2 + g1 * u3)
    # y = d [t/T − (2/(3π)) sin ψ + (1/(12π)) sin 2ψ], ψ = 2πt/T
    w = 2.0 * math.pi / T
    psi = w * t
    a1, a2 = 2.0 / (3.0 * math.pi), 1.0 / (12.0 * math.pi)
    s1, c1, s2, c2 = math.sin(psi), math.cos(psi), math.sin(2.0 * psi), math.cos(2.0 * psi)
    out[0, 1] = prm[6] + d * (t / T - a1 * s1 + a2 * s2)
    out[1, 1] = d * (1.0 / T - a1 * w * c1 + 2.0 * a2 * w * c2)
    out[2, 1] = d * (a1 * w * w * s1 - 4.0 * a2 * w * w * s2)
    out[3, 1] = d * (a1 * w * w * w * c1 - 8.0 * a2 * w * w * w * c2)
    out[0, 2] = prm[4]
    out[1, 2] = 0.0
    out[2, 2] = 0.0
    out[3, 2] = 0.0


@numba.njit(cache=True, nogil=True)
def sample_kernel(kind, prm, t, out):
    """p_d, ṗ_d, p̈_d, p⃛_d at t into ``out`` (4, 3) for a trajectory packed by its ``native()``."""
    if kind == KIND_SOFT_START:
        _soft_start(prm, t, out)
    elif kind == KIND_HELIX:
        _helix(prm, t, out)
    else:
        _lawnmower(prm, t, out)


@dataclass(frozen=True)
class TrajectorySample:
    pd: np.ndarray
    dpd: np.ndarray
    ddpd: np.ndarray
    dddpd: np.ndarray


class _Sampled:
    """What the trajectories share: a sample is their compiled kernel's (:meth:`sample`), as an array
    or, by calling the trajectory, as a :class:`TrajectorySample` (the same numbers)."""

    def __call__(self, t: float) -> TrajectorySample:
        s = self.sample(t)
        return TrajectorySample(s[0].copy(), s[1].copy(), s[2].copy(), s[3].copy())


@dataclass(frozen=True)
class SoftStart(_Sampled):
    """Eqs. (48)-(49): p_d,i = a_i (1 − exp(−k (t − τ_i)³)) for t ≥ τ_i, else 0.

    Defaults are the paper's: a = 20 m on each axis, k = 0.05 s⁻³, τ = (0, 10, 20) s.
    With s = t − τ_i and f = exp(−k s³):
    ṗ = 3aks² f, p̈ = a f (6ks − 9k²s⁴), p⃛ = a f (6k − 54k²s³ + 27k³s⁶).
    p⃛ jumps from 0 to 6ak at s = 0 (bounded, as the paper requires).
    """

    amplitude: tuple = (20.0, 20.0, 20.0)
    k: float = 0.05
    tau: tuple = (0.0, 10.0, 20.0)

    def __post_init__(self):
        if not self.k > 0.0:
            raise ValueError(f"SoftStart k must be positive, got {self.k}")
        object.__setattr__(self, "_prm", self.native()[1])

    def native(self) -> tuple[int, np.ndarray]:
        """(kind, packed parameters) for :func:`sample_kernel`."""
        return KIND_SOFT_START, np.array([*self.amplitude, self.k, *self.tau], float)

    def sample(self, t: float, out: np.ndarray | None = None) -> np.ndarray:
        """(4, 3) rows p_d, ṗ_d, p̈_d, p⃛_d at t (the compiled kernel; the closed loops' fast path)."""
        out = np.zeros((4, 3)) if out is None else out
        _soft_start(self._prm, float(t), out)
        return out

    def speed_bound(self) -> float:
        """sup_t ‖ṗ_d‖: each axis peaks at s³ = 2/(3k) with 3ak s² e^{−ks³}; the norm of the
        per-axis peaks bounds the norm (the peaks need not coincide, so this is an upper bound)."""
        s = (2.0 / (3.0 * self.k)) ** (1.0 / 3.0)
        peak = 3.0 * np.abs(np.asarray(self.amplitude, float)) * self.k * s * s * np.exp(-self.k * s**3)
        return float(np.linalg.norm(peak))


@dataclass(frozen=True)
class Helix(_Sampled):
    """A helix about the inertial z axis: radius ``radius`` m, angular rate ``rate`` rad/s,
    climbing ``climb`` m/s, centred at ``centre``."""

    radius: float = 5.0
    rate: float = 0.1
    climb: float = 0.1
    centre: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        object.__setattr__(self, "_prm", self.native()[1])

    def native(self) -> tuple[int, np.ndarray]:
        """(kind, packed parameters) for :func:`sample_kernel`."""
        return KIND_HELIX, np.array([self.radius, self.rate, self.climb, *self.centre], float)

    def sample(self, t: float, out: np.ndarray | None = None) -> np.ndarray:
        """(4, 3) rows p_d, ṗ_d, p̈_d, p⃛_d at t (the compiled kernel)."""
        out = np.zeros((4, 3)) if out is None else out
        _helix(self._prm, float(t), out)
        return out

    def speed_bound(self) -> float:
        """‖ṗ_d‖ = √((Rω)² + climb²), constant."""
        return float(math.hypot(self.radius * self.rate, self.climb))


@dataclass(frozen=True)
class Lawnmower(_Sampled):
    """A lawnmower survey at constant depth with smooth turns; every derivative is continuous.

    Along-lane x = (L/2) tanh(κ sin φ)/tanh κ with φ = πt/T: one lane of length L per period T,
    nearly straight across the middle of the lane (κ sets how square the sweep is), turning
    smoothly at the lane ends. Cross-lane y steps by the spacing d once per lane, during the turns:
    ẏ = (d/T)(1 − cos 2φ)²/1.5, which vanishes mid-lane and integrates to d over a period.
    Starts mid-lane at ``centre`` heading +x.
    """

    length: float = 20.0
    spacing: float = 4.0
    period: float = 40.0
    sharpness: float = 3.0
    depth: float = 0.0
    centre: tuple = (0.0, 0.0)

    def __post_init__(self):
        for name in ("length", "spacing", "period", "sharpness"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"Lawnmower {name} must be positive, got {getattr(self, name)}")
        object.__setattr__(self, "_prm", self.native()[1])

    def native(self) -> tuple[int, np.ndarray]:
        """(kind, packed parameters) for :func:`sample_kernel`."""
        return KIND_LAWNMOWER, np.array([self.length, self.spacing, self.period, self.sharpness, self.depth,
                                         *self.centre], float)

    def sample(self, t: float, out: np.ndarray | None = None) -> np.ndarray:
        """(4, 3) rows p_d, ṗ_d, p̈_d, p⃛_d at t (the compiled kernel)."""
        out = np.zeros((4, 3)) if out is None else out
        _lawnmower(self._prm, float(t), out)
        return out

    def speed_bound(self) -> float:
        """|ẋ| ≤ (L/2)κπ/(T tanh κ) (at mid-lane), |ẏ| ≤ 8d/(3T) (at the turns); their norm bounds ‖ṗ_d‖."""
        vx = 0.5 * self.length * self.sharpness * math.pi / (self.period * math.tanh(self.sharpness))
        vy = 4.0 * self.spacing / (1.5 * self.period)
        return float(math.hypot(vx, vy))


#: trajectory kinds by their scenario-file name
TRAJECTORIES = {"soft_start": SoftStart, "helix": Helix, "lawnmower": Lawnmower}

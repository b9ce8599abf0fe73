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

from dataclasses import dataclass

import numpy as np

__all__ = ["SoftStart", "Helix", "TrajectorySample"]


@dataclass(frozen=True)
class TrajectorySample:
    pd: np.ndarray
    dpd: np.ndarray
    ddpd: np.ndarray
    dddpd: np.ndarray


@dataclass(frozen=True)
class SoftStart:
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

    def __call__(self, t: float) -> TrajectorySample:
        a = np.asarray(self.amplitude, float)
        k = self.k
        s = np.maximum(t - np.asarray(self.tau, float), 0.0)
        on = (t - np.asarray(self.tau, float)) >= 0.0
        f = np.exp(-k * s**3)
        pd = np.where(on, a * (1.0 - f), 0.0)
        dpd = np.where(on, 3.0 * a * k * s**2 * f, 0.0)
        ddpd = np.where(on, a * f * (6.0 * k * s - 9.0 * k**2 * s**4), 0.0)
        dddpd = np.where(on, a * f * (6.0 * k - 54.0 * k**2 * s**3 + 27.0 * k**3 * s**6), 0.0)
        return TrajectorySample(pd, dpd, ddpd, dddpd)


@dataclass(frozen=True)
class Helix:
    """A helix about the inertial z axis: radius ``radius`` m, angular rate ``rate`` rad/s,
    climbing ``climb`` m/s, centred at ``centre``."""

    radius: float = 5.0
    rate: float = 0.1
    climb: float = 0.1
    centre: tuple = (0.0, 0.0, 0.0)

    def __call__(self, t: float) -> TrajectorySample:
        R, w, c = self.radius, self.rate, np.asarray(self.centre, float)
        ct, st = np.cos(w * t), np.sin(w * t)
        pd = c + np.array([R * ct, R * st, self.climb * t])
        dpd = np.array([-R * w * st, R * w * ct, self.climb])
        ddpd = np.array([-R * w**2 * ct, -R * w**2 * st, 0.0])
        dddpd = np.array([R * w**3 * st, -R * w**3 * ct, 0.0])
        return TrajectorySample(pd, dpd, ddpd, dddpd)

"""Independent references for tests/test_closed_form_solves.py: the discrete-time law's r⁺ and z⁺
by bisection, in numpy (the solvers before the closed form, as uuv_mujoco/paper/controller.py had
them). The package's solves are the compiled ones of :mod:`uuv_mujoco.paper.solvers`; these are
another text of the bisection fallback there, checked against it."""

from __future__ import annotations

import numpy as np

_BISECTIONS = 80


def solve_r_plus_bisect(bn, c0, N, rho_m, eps, sigma) -> float:
    """The reference: s = ‖r⁺‖ by bisection on [0, bn/c0] (the solver before the closed form).

    The left side is 0 at s = 0 and at least bn at bn/c0, so a root lies in between; the
    bisection is deterministic and returns the lower end of its final bracket. Its limits:
    80 halvings resolve s only to bn/c0 · 2⁻⁸⁰, and √(s² + σ) − √σ cancels for s ≪ √σ.
    """
    sq = np.sqrt(sigma)
    lo, hi = 0.0, bn / c0
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        if mid * (c0 + N / (rho_m * (np.sqrt(mid * mid + sigma) - sq) + eps)) < bn:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-15 * hi:
            break
    return lo


def solve_z_plus_bisect(b, D, rho, eps, sigma) -> np.ndarray:
    """The reference: z⁺ by bisection on s = ‖z⁺‖ in [0, ‖b/D‖] (the solver before Newton)."""
    sq = np.sqrt(sigma)
    rho2 = rho * rho

    def excess(s):
        g = rho2 / (rho * (np.sqrt(s * s + sigma) - sq) + eps)
        x = b / (D + g)
        return np.sqrt(x @ x) - s

    lo, hi = 0.0, float(np.sqrt((b / D) @ (b / D)))
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        if excess(mid) > 0.0:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-15 * hi:
            break
    g = rho2 / (rho * (np.sqrt(hi * hi + sigma) - sq) + eps)
    return b / (D + g)

"""Theorem 1: the Lyapunov function (35), its derivative (38), and the mismatch monitors.

Pure numpy. These use the true J, θ1, θ2 (the analysis knows them; the controller does not).

=========  ==========================  =====================================================
symbol     code name                   meaning
=========  ==========================  =====================================================
V          ``lyapunov_V``              ½rᵀr + ½zᵀJz + ½e_pᵀe_p, eq. (35)
V̇          ``lyapunov_Vdot_eq38``      right side of (38), with ρ2² in the last bracket
θ̃1         ``theta1_hat − theta1``     eq. (14)
θ̃2         ``theta2 − theta2_hat``     eq. (29)
=========  ==========================  =====================================================

Printed inconsistency handled here: the last bracket of (38) is printed with ρ2 (not ρ2²) in
the numerator; substituting (32) gives ρ2², which is what is used.
"""

from __future__ import annotations

import numpy as np

from .controller import ControlTerms, Gains, norm_m

__all__ = ["lyapunov_V", "lyapunov_Vdot_eq38", "mismatch_margins"]


def lyapunov_V(terms: ControlTerms, J) -> float:
    """V of (35)."""
    J = np.asarray(J, float)
    r, z, ep = terms.r, terms.z, terms.ep
    return float(0.5 * r @ r + 0.5 * z @ (J * z) + 0.5 * ep @ ep)


def lyapunov_Vdot_eq38(
    terms: ControlTerms, gains: Gains, M, Rt_dpd, theta1, theta2, theta1_hat, theta2_hat
) -> float:
    """The right side of (38) at one state. ``Rt_dpd`` is Rᵀṗ_d."""
    M = np.asarray(M, float)
    Mi = 1.0 / M
    r, z, ep = terms.r, terms.z, terms.ep
    delta = np.array([gains.delta1, 0.0, 0.0])
    th1_tilde = np.asarray(theta1_hat) - np.asarray(theta1)  # (14)
    th2_tilde = np.asarray(theta2) - np.asarray(theta2_hat)  # (29)
    nrm = norm_m(r, gains.sigma)
    nzm = norm_m(z, gains.sigma)
    return float(
        -gains.kr * r @ r
        - gains.kz * z @ z
        - gains.alpha * ep @ (Mi * ep)
        + ep @ (-Mi * delta + (Mi - 1.0) * Rt_dpd)
        + r @ (terms.Y1 @ th1_tilde)
        - terms.rho1_s**2 * (r @ r) / (terms.rho1_m * nrm + gains.eps1)
        + z @ (terms.Y2 @ th2_tilde)
        - terms.rho2**2 * (z @ z) / (terms.rho2 * nzm + gains.eps2)
    )


def mismatch_margins(terms: ControlTerms, theta1, theta2, theta1_hat, theta2_hat) -> tuple[float, float]:
    """ρ1(‖v‖) − ‖Y1θ̃1‖ and ρ2 − ‖Y2θ̃2‖: assumptions (14) and (29) hold where both are ≥ 0.

    ρ1 at ‖v‖ lies between ρ1(‖v‖_m) and ρ1(‖v‖_s) (24); the smaller, ρ1(‖v‖_m), is used, so
    a non-negative margin is sufficient.
    """
    m1 = terms.rho1_m - np.linalg.norm(terms.Y1 @ (np.asarray(theta1_hat) - np.asarray(theta1)))
    m2 = terms.rho2 - np.linalg.norm(terms.Y2 @ (np.asarray(theta2) - np.asarray(theta2_hat)))
    return float(m1), float(m2)

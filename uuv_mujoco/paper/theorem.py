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

from dataclasses import dataclass

import numpy as np

from .controller import ControlTerms, GainError, Gains, norm_m

__all__ = [
    "lyapunov_V",
    "lyapunov_Vdot_eq38",
    "mismatch_margins",
    "theorem1_constants",
    "lyapunov_bound",
    "Theorem1Law",
]


@dataclass(frozen=True, eq=False)
class Theorem1Law:
    """What Theorem 1's monitors need of the law that drove a run: the continuous law (7)-(31)
    with that law's M, gains, estimates θ̂1, θ̂2, bounding functions ρ1, ρ2, J_predict and p_d.

    A law that carries the theorem returns one from ``law.theorem1()`` (the paper's law, in
    either form: the monitors use the continuous law's definitions); any other returns None.
    ``cfg`` and ``delta2`` are the compiled kernel's parameters of the continuous form
    (:func:`uuv_mujoco.paper.fast.control_kernel`, Δ = 0), read as they are, never rebuilt.
    """

    M: np.ndarray
    gains: Gains
    theta1_hat: np.ndarray
    theta2_hat: np.ndarray
    rho1: object
    rho2: object
    J_predict: np.ndarray
    trajectory: object
    cfg: np.ndarray
    delta2: np.ndarray

    def continuous_law(self, trajectory=None):
        """The continuous law itself, evaluable row by row (the monitors' Python reference)."""
        from .fast import PaperLaw

        return PaperLaw(self.M, self.gains, self.theta1_hat, self.theta2_hat, self.rho1, self.rho2,
                        self.trajectory if trajectory is None else trajectory, dt=None, J_predict=self.J_predict)


def lyapunov_V(terms: ControlTerms, J):
    """V of (35). ``terms`` may carry a leading batch axis (rows of r, z, e_p): then V per row."""
    J = np.asarray(J, float)
    r, z, ep = (np.asarray(a, float) for a in (terms.r, terms.z, terms.ep))
    V = 0.5 * np.sum(r * r, axis=-1) + 0.5 * np.sum(z * (J * z), axis=-1) + 0.5 * np.sum(ep * ep, axis=-1)
    return float(V) if np.ndim(V) == 0 else V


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


def mismatch_margins(terms: ControlTerms, theta1, theta2, theta1_hat, theta2_hat):
    """ρ1(‖v‖) − ‖Y1θ̃1‖ and ρ2 − ‖Y2θ̃2‖: assumptions (14) and (29) hold where both are ≥ 0.

    (14) is stated at ‖v‖ itself; the proof of (38)'s bound uses it through (24). ``terms`` may
    carry a leading batch axis (rows of ρ1, Y1, ρ2, Y2): then the margins per row.
    """
    th1_tilde = np.asarray(theta1_hat, float) - np.asarray(theta1, float)  # (14)
    th2_tilde = np.asarray(theta2, float) - np.asarray(theta2_hat, float)  # (29)
    m1 = terms.rho1_v - np.linalg.norm(np.asarray(terms.Y1) @ th1_tilde, axis=-1)
    m2 = terms.rho2 - np.linalg.norm(np.asarray(terms.Y2) @ th2_tilde, axis=-1)
    if np.ndim(m1) == 0:
        return float(m1), float(m2)
    return m1, m2


# --------------------------------------------------------------------------------------------
# Theorem 1's constants and bound, stated consistently (README, printed inconsistencies):
# (39) with Young's inequality gives −(α λmin(M⁻¹) − ε3/2)‖e_p‖² and η0²/(2ε3); then (41),
# α > ε3/(2 λmin(M⁻¹)), makes λ3 > 0; (42) gives V(t) ≤ V(0)e^{−ct} + (ε/c)(1 − e^{−ct}),
# c = λ3/λ2, and ‖e_p‖ ≤ √(2V) since ½‖e_p‖² ≤ V.


def theorem1_constants(gains: Gains, M, J, speed_bound: float, eps3: float | None = None) -> dict:
    """λ1, λ2 (37), η0 (40), ε3, λ3 and ε (42), c = λ3/λ2, and the ultimate bound on ‖e_p‖.

    ``speed_bound`` bounds ‖ṗ_d(t)‖ for all t. η0 is taken as ‖M⁻¹δ‖ + max|1/m_i − 1|·speed_bound
    (R is orthogonal), which satisfies (40) with "≥"; the strict inequality of (40) is only
    needed for a strict bound. If ``eps3`` is None it is chosen in (0, 2αλmin(M⁻¹)) to minimise
    the ultimate bound ε/c on V. Raises GainError if (41) fails for a given ``eps3``.
    """
    M = np.asarray(M, float)
    J = np.asarray(J, float)
    mu = float(np.min(1.0 / M))  # λmin(M⁻¹)
    lam1 = min(0.5, 0.5 * float(J.min()))
    lam2 = max(0.5, 0.5 * float(J.max()))
    eta0 = gains.delta1 / M[0] + float(np.max(np.abs(1.0 / M - 1.0))) * speed_bound
    top = 2.0 * gains.alpha * mu  # (41): ε3 < 2αλmin(M⁻¹)

    def consts(e3):
        """λ3 and ε of (42) for ε3 (a number or an array of candidates)."""
        lam3 = np.minimum(min(gains.kr, gains.kz), gains.alpha * mu - 0.5 * e3)
        eps = gains.eps1 + gains.eps2 + eta0**2 / (2.0 * e3)
        return lam3, eps

    if eps3 is None:
        grid = top * np.linspace(1e-4, 1.0 - 1e-4, 20001)
        lam3_grid, eps_grid = consts(grid)
        eps3 = float(grid[int(np.argmin(eps_grid * lam2 / lam3_grid))])
    elif not (0.0 < eps3 < top):
        raise GainError(
            f"condition (41) fails: α = {gains.alpha} needs ε3 < 2αλmin(M⁻¹) = {top:.6g}, got ε3 = {eps3}"
        )
    lam3, eps = (float(x) for x in consts(eps3))
    c = lam3 / lam2
    return {
        "lambda1": lam1,
        "lambda2": lam2,
        "lambda3": lam3,
        "eta0": eta0,
        "eps3": eps3,
        "eps": eps,
        "c": c,
        "ultimate_V": eps / c,
        "ultimate_ep_m": float(np.sqrt(2.0 * eps / c)),
    }


def lyapunov_bound(t, V0: float, c: float, eps: float):
    """V(0)e^{−ct} + (ε/c)(1 − e^{−ct}), from (42) by the comparison lemma."""
    decay = np.exp(-c * np.asarray(t, float))
    return V0 * decay + (eps / c) * (1.0 - decay)

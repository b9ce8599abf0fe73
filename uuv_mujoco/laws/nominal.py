"""The nominal law: the paper's law (7)-(31) with its robust terms off (ρ1 = ρ2 = 0).

Everything else is the paper's law as the scenario builds it: the same gains (k_r, k_z, α, δ1,
σ), the same constant estimates θ̂1, θ̂2, the same discrete-time form (the backward-Euler
predictions r⁺, z⁺ over the control period Δ) and the same J_predict, evaluated by the same
compiled kernel (:func:`uuv_mujoco.paper.fast.control_kernel`). Without the robust terms,
(21) and (31) become

=========  =================================================  ==============================
symbol     nominal law                                        the paper's law adds
=========  =================================================  ==============================
ū1         B_μ⁻¹[… + Y1θ̂1 − k_r r_fb]                         − γ1 r_fb, γ1 = ρ1²/(ρ1‖r_fb‖_m + ε1)
u2         S(v)Mv − Y2θ̂2 − k_z z_fb − B_μᵀr                    − γ2 z_fb, γ2 = ρ2²/(ρ2‖z_fb‖_m + ε2)
r⁺ (Δ)     (1/Δ + k_r) r⁺ = r/Δ − M⁻¹e_p                      γ1 inside the bracket
z⁺ (Δ)     (Ĵ/Δ + k_z) z⁺ = Ĵz/Δ − B_μᵀr                      γ2 inside the bracket
=========  =================================================  ==============================

(ε1, ε2 appear only in γ1, γ2, so the nominal law does not depend on them at all.)

How ρ = 0 passes through the kernel
-----------------------------------
Neither bounding-function family takes ρ1 ≡ 0: :class:`~uuv_mujoco.paper.controller.Rho1Published`
and :class:`~uuv_mujoco.paper.controller.Rho1Box` require their floor B > 0, and the kernel's
slope formulas divide by ρ1 (at ρ1 = 0 they give 0/0 = NaN). ρ2 = 0 is allowed:
``Rho2Box`` with 23 zero widths gives ρ2 = 0.0 exactly, hence γ2 = 0 and z⁺ = b/(Ĵ/Δ + k_z).
For ρ1 this module uses ``Rho1Box(a=0, b=0, B=2⁻¹⁰⁷⁴)``, the smallest positive double, which the
validator accepts: then ρ1 = 2⁻⁵³⁷ exactly, its slope is exactly 0, N = ρ1² = 2⁻¹⁰⁷⁴, and

* γ1 = N/(ρ1‖r⁺‖_m + ε1) ≤ 2⁻¹⁰⁷⁴/ε1 is below half an ulp of k_r, so K = k_r + γ1 == k_r and
  1/Δ + k_r + γ1 == 1/Δ + k_r bit for bit (checked when the law is built: :data:`RHO1_FLOOR`);
* ∂γ1/∂‖r⁺‖_m = N ρ1/(…)² underflows to exactly 0 (2⁻¹⁶¹¹) and ∂γ1/∂t = 0 (the slope is 0);

so every signal the kernel computes (ū1, u1, z, r⁺, z⁺, φa, φb, Y2, u2) is, bit for bit, that of
ρ1 = ρ2 = 0. The tests check it: the outputs do not change in a single bit when ε1, ε2 change by
six orders of magnitude, and they equal the numpy reference law run with exact zeros. Only the
reported ρ1 values (``terms().rho1_s`` …) read 2⁻⁵³⁷ ≈ 2.2e-162 instead of 0.

Theorem 1
---------
Theorem 1 is proved for the robust law under assumptions (14) and (29); with ρ1 = ρ2 = 0 those
fail for any estimate error, so this law must not be reported as the paper's.
:meth:`NominalController.theorem1` returns None, so a run of it has no monitors and reports
Theorem 1 as not applicable (:func:`uuv_mujoco.laws.registry.law_theorem`).
"""

from __future__ import annotations

import dataclasses
import math

from ..paper.controller import N_THETA2, Controller, GainError, Gains, Rho1Box, Rho2Box
from ..paper.fast import PaperLaw

__all__ = ["NominalController", "nominal", "make_nominal", "RHO1_FLOOR", "DEFAULT_ESTIMATE_FRACTION"]

#: B of ρ1 = √B: the smallest positive double, 2⁻¹⁰⁷⁴ (see the module docstring)
RHO1_FLOOR = math.ulp(0.0)
#: θ̂ = fraction·θ when the scenario has no estimates of its own (``default``'s fraction)
DEFAULT_ESTIMATE_FRACTION = 0.8


class NominalController(PaperLaw):
    """The paper's law with ρ1 = ρ2 = 0 (module docstring), compiled; a controller of the protocol.

    Parameters are those of :class:`~uuv_mujoco.paper.controller.PaperLawReference` without the
    bounding functions. ``theorem1()`` is None: Theorem 1 does not apply to this law.
    """

    def theorem1(self):
        """None: Theorem 1 needs the robust terms under (14) and (29) (module docstring)."""
        return None

    def __init__(self, M, gains: Gains, theta1_hat, theta2_hat, trajectory, dt: float | None = None,
                 J_predict=None):
        # K = k_r + γ1 and 1/Δ + k_r + γ1 must round to k_r and 1/Δ + k_r exactly: γ1 ≤ B/ε1
        # (the denominator of γ1 is at least ε1); and (ρ1‖r⁺‖_m + ε1)² must not underflow
        if gains.kr + RHO1_FLOOR / gains.eps1 != gains.kr or not gains.eps1 * gains.eps1 > 0.0:
            raise GainError(f"the nominal law needs k_r·ε1 above about 1e-292 and ε1 above 1e-154 so that "
                            f"ρ1 = √{RHO1_FLOOR:g} acts as 0 exactly; got k_r = {gains.kr!r}, ε1 = {gains.eps1!r} "
                            "(ε1 does not enter the nominal law: any ordinary value, e.g. 1, will do)")
        super().__init__(M, gains, theta1_hat, theta2_hat, Rho1Box(a=0.0, b=0.0, B=RHO1_FLOOR),
                         Rho2Box((0.0,) * N_THETA2), trajectory, dt=dt, J_predict=J_predict)

    @property
    def name(self) -> str:
        form = "continuous" if self.dt is None else f"discrete-time, Δ = {self.dt * 1e3:g} ms"
        return f"nominal (7)-(31), robust terms off (ρ1 = ρ2 = 0), {form}"


def nominal(controller: Controller) -> NominalController:
    """The nominal law of a paper's law: same M, gains, θ̂1, θ̂2, trajectory, Δ and J_predict.

    ``controller``: a :class:`~uuv_mujoco.paper.controller.Controller` or
    :class:`~uuv_mujoco.paper.fast.PaperLaw` (e.g. ``scenario.make_controller(vehicle)``).
    """
    if not isinstance(controller, Controller):
        raise TypeError(f"nominal() takes the paper's law (a paper.controller.Controller), got "
                        f"{type(controller).__name__}")
    return NominalController(controller.M, controller.gains, controller.theta1_hat, controller.theta2_hat,
                             controller.trajectory, dt=controller.dt, J_predict=controller.J_predict)


def make_nominal(vehicle, scenario, estimate_fraction=None, form=None, **gains) -> NominalController:
    """The registry's ``nominal`` (:mod:`uuv_mujoco.laws.registry`; also ``[controller] kind =
    "python"``, ``object = "uuv_mujoco.laws.nominal:make_nominal"``): the paper's factory with
    the robust terms off (:func:`uuv_mujoco.laws.paper.paper_law`, ``robust=False``).

    A scenario of the paper's law (its [controller], [estimates], [bounds] tables) gives the
    nominal law of its paper's law. A scenario of another law has none of those tables: then the
    paper's table (gains, form and the bounds that fix J_predict) is ``default``'s, and the
    estimates θ̂ = ``estimate_fraction``·θ with ``estimate_fraction`` = 0.8 (``default``'s)
    unless given. Given, ``estimate_fraction`` overrides the scenario's estimates; ``form``
    ("discrete" or "continuous") overrides the form (the default: the scenario's, and continuous
    when the scenario's plant is analytic, as for the paper's law); ``gains`` (kr, kz, alpha,
    delta1, sigma, eps1, eps2) override single gains. Δ is the scenario's control period.
    """
    from .paper import PaperTable, paper_law

    sc = scenario
    if not isinstance(sc.law.params, PaperTable):
        from ..scenario import load_scenario

        sc = sc.replace(law=load_scenario("default").law, estimate_fraction=DEFAULT_ESTIMATE_FRACTION,
                        estimate_fractions=None)
    if estimate_fraction is not None:
        ef = float(estimate_fraction)
        if not (math.isfinite(ef) and ef > 0.0):
            raise ValueError(f"make_nominal: estimate_fraction must be a positive number, got {estimate_fraction!r}")
        sc = sc.replace(estimate_fraction=ef, estimate_fractions=None)
    if gains:
        unknown = sorted(set(gains) - {f.name for f in dataclasses.fields(Gains)})
        if unknown:
            raise TypeError(f"make_nominal: unknown gain(s) {unknown}; the gains are "
                            f"{[f.name for f in dataclasses.fields(Gains)]}")
        sc = sc.replace(gains=dataclasses.replace(sc.gains, **gains))
    if form is None:
        form = "continuous" if sc.plant.kind == "analytic" else sc.form
    if form not in ("discrete", "continuous"):
        raise ValueError(f"make_nominal: form must be 'discrete' or 'continuous', got {form!r}")
    return paper_law(vehicle, sc, form=form, robust=False)

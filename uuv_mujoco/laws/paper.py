"""The paper's law (7)-(31) as a scenario asks for it: its table, its estimates, its bounding
functions and J_predict, and its factory (``[controller] kind = "paper"``, the registry's
``paper``, :mod:`uuv_mujoco.laws.registry`).

A scenario describes the task; this module reads the law's own tables and builds the law:

===============  ===========================  ==========================================================
symbol           code name                    where it comes from
===============  ===========================  ==========================================================
form             ``PaperTable.form``          [controller] form: "discrete" (period Δ = control_period)
                                              or "continuous" (always on the analytic model)
k_r … ε2         ``PaperTable.gains``         [controller] kr, kz, alpha, delta1, sigma, eps1, eps2
θ̂1, θ̂2           :func:`estimates`            the scenario's [estimates]: fraction·θ, entry by entry
ρ1, ρ2           :func:`bounding_functions`   [bounds] published (52) or box (θ in [lower·θ, upper·θ])
J_predict        :func:`j_predict`            lower·J with box bounds (lower > 0), else θ̂2[0:3]
===============  ===========================  ==========================================================

The nominal law (:mod:`uuv_mujoco.laws.nominal`) is this factory with the robust terms off
(``robust=False``): the same table, estimates, form and J_predict on the same compiled kernel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..paper.controller import GainError, Gains, PaperLawReference, Rho1Box, Rho1Published, Rho2Box, Rho2Published, \
    theta2
from ..paper.fast import PaperLaw
from ..paper.vehicle import VehicleParams

__all__ = ["PaperTable", "FORMS", "BOX_B", "PUBLISHED_B", "box_bounds", "estimates", "bounding_functions",
           "j_predict", "paper_law", "parse_paper_table"]

#: the law's forms: the discrete-time one over the control period, and the continuous (7)-(31)
FORMS = ("discrete", "continuous")
#: the floor B of ρ1 with box bounds, and with the published ones (52), when the file gives none
BOX_B = 1e-6
PUBLISHED_B = 0.1


@dataclass(frozen=True)
class PaperTable:
    """The paper's law's own table: ``[controller]`` (form, gains) and ``[bounds]``.

    ``bounds`` is ``{"kind": "published", "theta_bar", "B"}`` or ``{"kind": "box", "lower",
    "upper", "B"}`` as the file gives it (:func:`parse_paper_table`, :func:`box_bounds`)."""

    form: str
    gains: Gains
    bounds: dict


def box_bounds(lower: float, upper: float, B: float = BOX_B) -> dict:
    """Box bounds: θ known to lie in [lower·θ, upper·θ], entry by entry (``[bounds] kind = "box"``)."""
    return {"kind": "box", "lower": float(lower), "upper": float(upper), "B": float(B)}


def estimates(vehicle: VehicleParams, fraction: float | None, fractions=None) -> tuple[np.ndarray, np.ndarray]:
    """θ̂1, θ̂2 of the scenario's [estimates]: each entry ``fraction`` of the true one, or entry
    by entry ``fractions`` (6 for θ1, then 23 for θ2) when given."""
    th1 = vehicle.theta1
    th2 = theta2(vehicle.J, vehicle.g, th1)
    if fractions is not None:
        f = np.asarray(fractions, float)
        return f[:6] * th1, f[6:] * th2
    return fraction * th1, fraction * th2


def bounding_functions(vehicle: VehicleParams, bounds: dict, th1h, th2h):
    """ρ1, ρ2 from [bounds]: the published (52) (A = max θ̄1, C = max θ̄2, θ̄ = theta_bar·θ), or
    the box's about the estimates θ̂1, θ̂2."""
    th1 = vehicle.theta1
    th2 = theta2(vehicle.J, vehicle.g, th1)
    b = bounds
    if b["kind"] == "published":
        return (Rho1Published(A=float(np.max(b["theta_bar"] * th1)), B=b["B"]),
                Rho2Published(C=float(np.max(b["theta_bar"] * th2))))
    lo, hi = b["lower"], b["upper"]
    lo2 = theta2(lo * vehicle.J, lo * vehicle.g, lo * th1)  # every θ2 entry is a product of
    hi2 = theta2(hi * vehicle.J, hi * vehicle.g, hi * th1)  # non-negative parameters
    return Rho1Box.for_box(th1h, lo * th1, hi * th1, B=b["B"]), Rho2Box.for_box(th2h, lo2, hi2)


def j_predict(vehicle: VehicleParams, bounds: dict):
    """The inertia the discrete-time z prediction uses: with box bounds the designer knows a
    lower bound of J, which keeps the prediction contracting for every J in the box
    (:class:`~uuv_mujoco.paper.controller.PaperLawReference`, J_predict); else None (θ̂2[0:3])."""
    return bounds["lower"] * vehicle.J if bounds["kind"] == "box" and bounds["lower"] > 0 else None


def paper_law(vehicle: VehicleParams, scenario, plant: str | None = None, *, form: str | None = None,
              fast: bool = True, robust: bool = True):
    """The paper's law of ``scenario`` for ``vehicle``: M and the estimates only, never the true
    h, g or J. ``form`` (default: the table's, and "continuous" on the analytic ``plant``);
    ``fast``: the compiled :class:`~uuv_mujoco.paper.fast.PaperLaw`, else the numpy reference;
    ``robust=False``: the nominal law (ρ1 = ρ2 = 0, :class:`~uuv_mujoco.laws.nominal.NominalController`)."""
    table = scenario.law.params
    if not isinstance(table, PaperTable):
        raise TypeError(f"scenario {scenario.name!r} runs the {scenario.law.kind!r} law, not the paper's: it has "
                        "no gains, estimates or bounds")
    if form is None:
        form = "continuous" if (plant or scenario.plant.kind) == "analytic" else table.form
    th1h, th2h = estimates(vehicle, scenario.estimate_fraction, scenario.estimate_fractions)
    dt = scenario.plant.control_period if form == "discrete" else None
    jp = j_predict(vehicle, table.bounds)
    if not robust:
        from .nominal import NominalController

        return NominalController(vehicle.M, table.gains, th1h, th2h, scenario.trajectory, dt=dt, J_predict=jp)
    rho1, rho2 = bounding_functions(vehicle, table.bounds, th1h, th2h)
    cls = PaperLaw if fast else PaperLawReference
    return cls(vehicle.M, table.gains, th1h, th2h, rho1, rho2, scenario.trajectory, dt=dt, J_predict=jp)


def parse_paper_table(controller: dict, bounds: dict, fraction: float, source: str, error=ValueError) -> PaperTable:
    """The paper's law from its checked [controller] and [bounds] keys and the [estimates]
    fraction (the box must contain it): a :class:`PaperTable`; ``error`` naming ``source``."""
    c = dict(controller)
    c.pop("kind", None)
    form = c.pop("form")
    try:
        gains = Gains(**c)
    except GainError as exc:
        raise error(f"{source}: [controller] {exc}") from None
    b = dict(bounds)
    if b["kind"] == "published":
        extra = {"lower", "upper"} & set(b)
        if extra:
            raise error(f"{source}: [bounds] {sorted(extra)[0]} is for kind = 'box', not 'published'")
        if "theta_bar" not in b:
            raise error(f"{source}: [bounds] missing key 'theta_bar' (a positive number (θ̄ = theta_bar·θ))")
        b.setdefault("B", PUBLISHED_B)
    else:
        if "theta_bar" in b:
            raise error(f"{source}: [bounds] theta_bar is for kind = 'published', not 'box'")
        for key in ("lower", "upper"):
            if key not in b:
                raise error(f"{source}: [bounds] missing key {key!r} (a fraction of the true values)")
        if not b["lower"] <= 1.0 <= b["upper"]:
            raise error(
                f"{source}: [bounds] lower = {b['lower']}, upper = {b['upper']}: the box must contain the true "
                f"values (lower ≤ 1 ≤ upper), or (14) and (29) cannot hold")
        if not b["lower"] <= fraction <= b["upper"]:
            raise error(
                f"{source}: [estimates] fraction = {fraction}: must lie in the box [{b['lower']}, {b['upper']}]")
        b.setdefault("B", BOX_B)
    return PaperTable(form=form, gains=gains, bounds=b)


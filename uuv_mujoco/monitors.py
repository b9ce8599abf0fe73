"""Theorem 1 along a run of the paper's law: the monitors, their reference, and the verdict.

The monitors (:func:`monitors`) evaluate Theorem 1 at every logged state with the theorem's own
definitions, i.e. the continuous law's r, z, Y1, Y2, ρ1, ρ2 and the true J, θ1, θ2, whatever
form of the paper's law drove the plant. For any other controller Theorem 1 says nothing: the
run has no monitors and its summary says they are not applicable (:data:`NOT_APPLICABLE`,
``null`` verdicts). :func:`verdict` is the summary's section of them
(:class:`~uuv_mujoco.results.Theorem1Verdict`).

:func:`batched_monitors` does every row in one compiled pass (sampling p_d, the continuous law
(7)-(31), V of (35), the margins of (14), (29) and (40):
:func:`~uuv_mujoco.paper.monitor_kernel.monitor_rows`); :func:`monitors_reference` is the same,
row by row in Python (``tests/test_monitor_kernel.py`` compares the two on every row).

=====================  ==============================================  =====================
monitor                margin (holds where ≥ 0)                        source
=====================  ==============================================  =====================
``margin_rho1``        ρ1(‖v‖) − ‖Y1θ̃1‖                                assumption (14)
``margin_rho2``        ρ2 − ‖Y2θ̃2‖                                     assumption (29)
``margin_eq40``        η0 − ‖−M⁻¹δ + (M⁻¹ − I)Rᵀṗ_d‖                   inequality (40)
``margin_eq41``        2αλmin(M⁻¹) − ε3 (one number)                  condition (41)
``margin_bound``       V(0)e^{−ct} + (ε/c)(1 − e^{−ct}) − V(t)        (42), consistent form
=====================  ==============================================  =====================

=========  ======================  =====  ========================================================
symbol     code name               unit   meaning
=========  ======================  =====  ========================================================
t          ``t``                   s      the logged times (n,)
x          ``x``                   mixed  the logged states (n, 13): p (m, inertial), q, v (m/s,
                                          body), ω (rad/s, body)
θ1, θ2     ``th1``, ``th2``        —      the true vehicle's, (3) and (28)
θ̂1, θ̂2     ``theta1_hat``, …       —      the law's estimates
=========  ======================  =====  ========================================================
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from .laws.registry import law_theorem
from .paper.controller import theta2
from .paper.fast import N_OUT, O_EP, O_R, O_RHO1_V, O_RHO2, O_U1, O_U2, O_UBAR1, O_Z
from .paper.kinematics import to_body
from .paper.monitor_kernel import monitor_rows, monitor_rows_sampled
from .paper.theorem import Theorem1Law, lyapunov_bound, lyapunov_V, mismatch_margins, theorem1_constants
from .paper.vehicle import VehicleParams
from .results import Theorem1Verdict
from .scenario import Scenario

__all__ = ["monitors", "monitors_reference", "batched_monitors", "assemble", "monitor_law", "verdict",
           "NOT_APPLICABLE"]

#: what a summary says of Theorem 1 for a controller other than the paper's law
NOT_APPLICABLE = "not applicable: Theorem 1 is about the paper's law (7)-(31), not this controller"


def monitor_law(law, vehicle: VehicleParams, trajectory=None):
    """(what the monitors need, :class:`~uuv_mujoco.paper.theorem.Theorem1Law`; the trajectory)
    of ``law``: a law's own ``theorem1()`` (the run's law, never built again), the result of
    one, or a scenario of the paper's law (its law built once, here); any other law is refused
    (Theorem 1 is about (7)-(31))."""
    if isinstance(law, Scenario):
        trajectory = law.trajectory if trajectory is None else trajectory
        law = law.make_controller(vehicle, "analytic")  # the continuous form
    theorem = law if isinstance(law, Theorem1Law) else law_theorem(law)
    if theorem is None:
        raise TypeError(f"Theorem 1's monitors are for the paper's law, not {type(law).__name__}")
    trajectory = theorem.trajectory if trajectory is None else trajectory
    return theorem, trajectory


def batched_monitors(law, vehicle: VehicleParams, t: np.ndarray, x: np.ndarray,
                     trajectory=None) -> tuple[dict, dict]:
    """Theorem 1 along a run: the margins, V(t) and its bound (42), and the constants.

    The arguments and the result are those of :func:`monitors`: ``law`` is the paper's law that
    drove the run or its ``theorem1()`` (the monitors use the continuous law's definitions
    whatever its form), or a scenario of the paper's law; ``trajectory`` the p_d the run tracked
    (default: the law's, or the scenario's). A trajectory with a packed form (``native()``) is
    sampled inside the kernel; any other is sampled here, row by row, first.
    """
    law, trajectory = monitor_law(law, vehicle, trajectory)
    th1 = vehicle.theta1
    th2 = theta2(vehicle.J, vehicle.g, th1)
    th1_tilde = np.asarray(law.theta1_hat, float) - np.asarray(th1, float)  # (14)
    th2_tilde = np.asarray(th2, float) - np.asarray(law.theta2_hat, float)  # (29)
    M, J = np.asarray(vehicle.M, float), np.ascontiguousarray(vehicle.J, float)
    G = law.gains
    consts = theorem1_constants(G, M, J, trajectory.speed_bound())
    Mi = 1.0 / M
    t = np.ascontiguousarray(t, float)
    x = np.ascontiguousarray(x, float)
    n = len(t)
    V, m1, m2, m40 = (np.zeros(n) for _ in range(4))
    out0 = np.zeros(N_OUT)
    law_args = (law.cfg, law.theta1_hat, law.theta2_hat, law.delta2, J, Mi, float(G.delta1),
                float(consts["eta0"]), th1_tilde, th2_tilde, V, m1, m2, m40, out0)
    native = getattr(trajectory, "native", None)
    if callable(native):
        kind, prm = native()
        monitor_rows(int(kind), np.ascontiguousarray(prm, float), t, x, *law_args)
    else:
        samples = np.zeros((n, 4, 3))
        for k in range(n):
            trajectory.sample(t[k], samples[k])
        monitor_rows_sampled(samples, x, *law_args)
    return assemble(t, V, m1, m2, m40, out0 if n else None, consts, G, Mi), consts


def assemble(t, V, m1, m2, m40, out0, consts: dict, gains, Mi) -> dict:
    """The monitors' dict from the per-row arrays: V (35) and its bound (42), the margins of
    (14), (29), (40), the one number of (41), and what the continuous law asks for at the first
    row (``out0``, its ``out``; None without rows)."""
    o = out0
    start = {"u1_N": float(o[O_U1]), "u2_Nm": float(np.abs(o[O_U2:O_U2 + 3]).max()),
             "demanded_w_radps": float(np.linalg.norm(o[O_UBAR1 + 1:O_UBAR1 + 3]))} if o is not None else {}
    bound = lyapunov_bound(t, V[0], consts["c"], consts["eps"])
    return {
        "V": V,
        "V_bound": bound,
        "margin_bound": bound - V,
        "margin_rho1": m1,
        "margin_rho2": m2,
        "margin_eq40": m40,
        "margin_eq41": float(2.0 * gains.alpha * float(np.min(Mi)) - consts["eps3"]),
        "start": start,
    }


def monitors(law, vehicle: VehicleParams, t: np.ndarray, x: np.ndarray,
             trajectory=None) -> tuple[dict, dict]:
    """Theorem 1 along a run (module docstring): the margins, V(t) and its bound, and the constants.

    ``law`` is the paper's law that drove the run or what its ``theorem1()`` returned (its
    gains, M, estimates and bounding functions are the theorem's; its form does not matter: the
    monitors use the continuous law's definitions), or a scenario of the paper's law.
    ``trajectory`` is the p_d the run tracked (default: the law's, or the scenario's). Every row in one compiled pass
    (:func:`batched_monitors`); :func:`monitors_reference` is the same, row by row in Python
    (``tests/test_monitor_kernel.py`` compares them).
    """
    return batched_monitors(law, vehicle, t, x, trajectory)


def monitors_reference(law, vehicle: VehicleParams, t: np.ndarray, x: np.ndarray,
                       trajectory=None) -> tuple[dict, dict]:
    """:func:`monitors` row by row in Python: the readable reference of the compiled pass.

    ``law`` is the paper's controller that drove the run (its gains, M, estimates and bounding
    functions are the theorem's; its form does not matter: the monitors use the continuous
    law's definitions), or a scenario of the paper's law. ``trajectory`` is the p_d the run
    tracked (default: the law's, or the scenario's).
    """
    law, trajectory = monitor_law(law, vehicle, trajectory)
    mon_ctrl = law.continuous_law(trajectory)  # the reference evaluates the continuous law row by row
    th1 = vehicle.theta1
    th2 = theta2(vehicle.J, vehicle.g, th1)
    M, J = vehicle.M, vehicle.J
    G = law.gains
    consts = theorem1_constants(G, M, J, trajectory.speed_bound())
    n = len(t)
    outs = np.zeros((n, len(mon_ctrl.out)))
    Y1 = np.zeros((n, 3, 6))
    Y2 = np.zeros((n, 3, mon_ctrl.Y2.shape[1]))
    dpd = np.zeros((n, 3))
    sample = np.zeros((4, 3))
    for k in range(n):
        xk = x[k]
        trajectory.sample(t[k], sample)
        mon_ctrl.evaluate(t[k], sample, xk[0:3], xk[3:7], xk[7:10], xk[10:13])
        outs[k] = mon_ctrl.out
        Y1[k] = mon_ctrl.Y1
        Y2[k] = mon_ctrl.Y2
        dpd[k] = sample[1]
    rows = SimpleNamespace(r=outs[:, O_R:O_R + 3], z=outs[:, O_Z:O_Z + 3], ep=outs[:, O_EP:O_EP + 3],
                           rho1_v=outs[:, O_RHO1_V], Y1=Y1, rho2=outs[:, O_RHO2], Y2=Y2)
    V = lyapunov_V(rows, J)  # (35), row by row
    m1, m2 = mismatch_margins(rows, th1, th2, mon_ctrl.theta1_hat, mon_ctrl.theta2_hat)  # (14), (29)
    Mi = 1.0 / M
    delta = np.array([G.delta1, 0.0, 0.0])
    m40 = consts["eta0"] - np.linalg.norm(-Mi * delta + (Mi - 1.0) * to_body(x[:, 3:7], dpd), axis=1)
    return assemble(t, V, m1, m2, m40, outs[0] if n else None, consts, G, Mi), consts


def _min(a):
    return None if a is None or len(a) == 0 else float(np.min(a))


def verdict(mon: dict, constants: dict, completed: bool) -> Theorem1Verdict:
    """The summary's section of Theorem 1 for a run of the paper's law with monitors ``mon`` and
    constants ``constants`` (:func:`monitors`; empty for a run without rows): the bound (42) and
    the assumptions (14), (29), (40), (41) hold only on a completed run where every margin is ≥ 0
    (and (41)'s > 0); the smallest margins, c and the ultimate bound on ‖e_p‖; what the
    continuous law asks for at the first row."""
    start = mon.get("start", {})
    return Theorem1Verdict(
        theorem1="applicable",
        bound_holds=bool(completed and mon and np.all(mon["margin_bound"] >= 0.0)),
        assumptions_hold=bool(completed and mon and mon["margin_eq41"] > 0.0
                              and all(np.all(mon[k] >= 0.0) for k in ("margin_rho1", "margin_rho2", "margin_eq40"))),
        min_margin_rho1=_min(mon.get("margin_rho1")),
        min_margin_rho2=_min(mon.get("margin_rho2")),
        min_margin_eq40=_min(mon.get("margin_eq40")),
        margin_eq41=mon.get("margin_eq41"),
        min_margin_bound=_min(mon.get("margin_bound")),
        ultimate_position_bound_m=constants.get("ultimate_ep_m"),
        c_per_s=constants.get("c"),
        start_u1_N=start.get("u1_N"),
        start_u2_Nm=start.get("u2_Nm"),
        start_demanded_w_radps=start.get("demanded_w_radps"))

"""Closed loops: a controller on the MuJoCo plant or on the analytic model, and the Theorem 1
monitors along the run when the controller is the paper's law.

The controller is the scenario's (the paper's law from its tables, or the ``[controller] kind =
"python"`` object it names) or any object passed as ``run(scenario, controller=obj)`` that
follows the controller protocol of :mod:`uuv_mujoco.control`: ``evaluate(t, ref, p, q, v, w)
-> (u1, u2)``. Everything but the monitors is the same for every controller: limits, noise,
the divergence stops, logging, peaks, summary, recording, studies.

``mujoco``
    :class:`~uuv_mujoco.plant.mujoco_plant.MujocoPlant` at the scenario's fixed timestep; the
    controller (for the paper's law the scenario's form, normally the discrete-time one) writes
    ``ctrl`` every ``control_period`` and the input is held in between. At update k (time
    t_k = k·control_period) the loop reads the state, samples p_d and its derivatives at t_k,
    calls ``evaluate`` and steps ``control_period / timestep`` MuJoCo steps: exactly what a
    hand-written loop on the plant does (``tests/test_public_api.py`` checks it step for step).
``analytic``
    (1)-(5) with the controller evaluated inside a stiff scipy integrator (BDF by default): for
    the paper's law its **continuous** form (7)-(31), the closed loop the paper analyses, and the
    second implementation the MuJoCo runs are compared against.

A MuJoCo run stops at the first control update whose state is non-finite or has exploded
(:func:`~uuv_mujoco.plant.frames.exploded`), whose input is non-finite, or whose step raised
:class:`~uuv_mujoco.plant.mujoco_plant.PlantError`; ``status`` and ``message`` say when and
which quantity, and the rows up to then are kept. Scenario extras: actuator limits (the plant
clamps; the summary reports how often each commanded input was outside), and noise on the
measured p, v, ω (``sensor_noise``, seeded by ``seed``; MuJoCo plant only).

Monitors (:func:`monitors`) evaluate Theorem 1 at every logged state with the theorem's own
definitions, i.e. the continuous law's r, z, Y1, Y2, ρ1, ρ2 and the true J, θ1, θ2, whatever
form of the paper's law drove the plant. For any other controller Theorem 1 says nothing: the
run has no monitors and its summary says they are not applicable (``null`` verdicts).

=====================  ==============================================  =====================
monitor                margin (holds where ≥ 0)                        source
=====================  ==============================================  =====================
``margin_rho1``        ρ1(‖v‖) − ‖Y1θ̃1‖                                assumption (14)
``margin_rho2``        ρ2 − ‖Y2θ̃2‖                                     assumption (29)
``margin_eq40``        η0 − ‖−M⁻¹δ + (M⁻¹ − I)Rᵀṗ_d‖                   inequality (40)
``margin_eq41``        2αλmin(M⁻¹) − ε3 (one number)                  condition (41)
``margin_bound``       V(0)e^{−ct} + (ε/c)(1 − e^{−ct}) − V(t)        (42), consistent form
=====================  ==============================================  =====================
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from .control import ControllerError, check_controller, controller_name
from .laws.registry import law_theorem
from .paper.controller import theta2
from .paper.kinematics import to_body
from .paper.fast import O_EP, O_R, O_RHO1_V, O_RHO2, O_Z, vector_field_kernel
from .paper.native_abi import checked_native, short_buffer_need
from .paper.theorem import lyapunov_V, mismatch_margins, theorem1_constants
from .paper.vehicle import VehicleParams
from .plant.model_file import load_vehicle
from .plant.frames import EXPLODED_POSITION_M, EXPLODED_RATE_RADPS, EXPLODED_SPEED_MPS, exploded
from .plant.mujoco_plant import MujocoFatalError, MujocoPlant, PlantError
from .scenario import Scenario, load_scenario

__all__ = ["run", "RunResult", "RunError", "monitors", "LOOPS"]

#: the control loops of a MuJoCo run (:func:`run`)
LOOPS = ("auto", "native", "python")


class RunError(RuntimeError):
    """A closed loop could not go on; ``result`` holds what was simulated up to then."""

    def __init__(self, message: str, result: RunResult | None = None):
        super().__init__(message)
        self.result = result


@dataclass
class RunResult:
    scenario: Scenario
    plant: str
    vehicle: VehicleParams
    t: np.ndarray  # (N,) s
    x: np.ndarray  # (N, 13): p (m, inertial), q, v (m/s, body), ω (rad/s, body)
    u1: np.ndarray  # (N,) N, commanded at t_k and held to t_k+1 (before any actuator limit)
    u2: np.ndarray  # (N, 3) N m, body, likewise
    pd: np.ndarray  # (N, 3) m, inertial
    status: str = "completed"  # or "diverged", "integration failed", "failed"
    message: str = ""
    wall_time_s: float = 0.0
    mon: dict = field(default_factory=dict)
    constants: dict = field(default_factory=dict)
    peaks: Peaks | None = None
    #: the last simulated time with a valid state (the log may end earlier)
    reached_s: float | None = None
    #: the law that drove the run (a controller of the protocol; built once, for the run)
    law: object = field(default=None, repr=False, compare=False)
    #: the name the law gives itself (:func:`~uuv_mujoco.control.controller_name`): the summary's ``controller``
    law_name: str = ""
    #: what Theorem 1's monitors need, from the law (``law.theorem1()``); None: it carries no theorem
    theorem: object = field(default=None, repr=False, compare=False)

    @property
    def law_label(self) -> str:
        """The summary's ``law``: the form ("discrete" or "continuous") of a law carrying Theorem 1
        (the paper's), the law's name otherwise."""
        return self.law.form if self.theorem is not None else self.law_name

    # -- former fields, kept as read-only aliases ---------------------------------------------
    @property
    def controller(self) -> str:
        """Deprecated alias of :attr:`law_name`."""
        return self.law_name

    @property
    def paper_law(self) -> bool:
        """Deprecated: True when the law carries Theorem 1 (:attr:`theorem` is not None)."""
        return self.theorem is not None

    @property
    def law_obj(self):
        """Deprecated alias of :attr:`law` (the law object)."""
        return self.law

    def columns(self) -> dict[str, np.ndarray]:
        """The run's arrays by column name (:func:`uuv_mujoco.results.run_columns`)."""
        from .results import run_columns

        return run_columns(self)

    def table(self):
        """The run's rows as a ``pyarrow.Table`` (:func:`uuv_mujoco.results.run_table`).

        ``res.table().to_pandas()`` gives a pandas DataFrame, if pandas is installed: it is not a
        dependency of uuv-mujoco (``pip install pandas``)."""
        from .results import run_table

        return run_table(self)

    @property
    def completed(self) -> bool:
        return self.status == "completed"

    @property
    def position_error(self) -> np.ndarray:
        """‖p − p_d‖ = ‖e_p‖ (m)."""
        return np.linalg.norm(self.x[:, 0:3] - self.pd, axis=1)

    def settling(self) -> tuple[float | None, float | None]:
        """(settling time, max ‖e_p‖ after it): the earliest time from which ‖e_p‖ stays within
        the scenario's band to the end of the run; (None, None) if the run ends outside it, or
        did not complete (it did not reach the end, so nothing is known of "from then on")."""
        e = self.position_error
        if not self.completed or len(e) == 0 or e[-1] > self.scenario.settle_band_m:
            return None, None
        outside = np.nonzero(e > self.scenario.settle_band_m)[0]
        k = 0 if len(outside) == 0 else int(outside[-1]) + 1
        return float(self.t[k]), float(e[k:].max())

    @property
    def tracked(self) -> bool:
        """Completed, and both the final ‖e_p‖ and the max ‖e_p‖ after settling within the settle
        band (:func:`uuv_mujoco.results.tracked`)."""
        from .results import tracked

        _, emax = self.settling()
        e = self.position_error
        return tracked(self.completed, float(e[-1]) if len(e) else None, emax, self.scenario.settle_band_m)

    def summary(self) -> dict:
        """The run in numbers (``summary.json``). ``status`` says whether the closed loop could be
        integrated to the end; ``tracked`` (:attr:`tracked`) whether it also tracked p_d. The
        final and settling metrics are those of a completed run, and None for one that stopped
        early, which reports instead ``position_error_at_stop_m``: ‖e_p‖ at its last logged
        state, at ``stopped_at_s``."""
        from .results import tracked

        e = self.position_error
        ts, emax = self.settling()
        done = self.completed and len(e) > 0
        stopped = not self.completed and len(e) > 0
        mon = self.mon
        sc = self.scenario
        final_pd = sc.trajectory.sample(sc.duration)[0]
        pk = self.peaks if self.peaks is not None else Peaks.of(self.u1, self.u2, sc.limits)
        out = {
            "scenario": sc.name,
            "plant": self.plant,
            "vehicle": self.vehicle.name,
            "controller": self.law_name,
            "law": self.law_label,
            "status": self.status,
            "tracked": tracked(self.completed, float(e[-1]) if done else None, emax, sc.settle_band_m),
            "message": self.message,
            "timestep_s": None if self.plant == "analytic" else sc.plant.timestep,
            "control_period_s": None if self.plant == "analytic" else sc.plant.control_period,
            "integrator": sc.plant.method if self.plant == "analytic" else sc.plant.integrator,
            "final_position_error_m": float(e[-1]) if done else None,
            "max_position_error_m": float(e.max()) if done else None,
            "max_position_error_after_settling_m": emax,
            "settling_time_s": ts,
            "settle_band_m": sc.settle_band_m,
            "final_position_m": self.x[-1, 0:3].tolist() if done else None,
            "final_distance_to_target_m": float(np.linalg.norm(self.x[-1, 0:3] - final_pd)) if done else None,
            "position_error_at_stop_m": float(e[-1]) if stopped else None,
            "stopped_at_s": float(self.t[-1]) if stopped else None,
            "theorem1": "applicable" if self.theorem is not None else NOT_APPLICABLE,
            "bound_holds": None if self.theorem is None else bool(
                self.completed and mon and np.all(mon["margin_bound"] >= 0.0)),
            "assumptions_hold": None if self.theorem is None else bool(
                self.completed and mon and mon["margin_eq41"] > 0.0
                and all(np.all(mon[k] >= 0.0) for k in ("margin_rho1", "margin_rho2", "margin_eq40"))
            ),
            "min_margin_rho1": _min(mon.get("margin_rho1")),
            "min_margin_rho2": _min(mon.get("margin_rho2")),
            "min_margin_eq40": _min(mon.get("margin_eq40")),
            "margin_eq41": mon.get("margin_eq41"),
            "min_margin_bound": _min(mon.get("margin_bound")),
            "ultimate_position_bound_m": self.constants.get("ultimate_ep_m"),
            "c_per_s": self.constants.get("c"),
            "peak_u1_N": pk.u1_max_abs if len(e) else None,
            "u1_min_N": pk.u1_min if len(e) else None,
            "peak_u2_Nm": pk.u2_max_abs if len(e) else None,
            "limits": None if sc.limits is None else {"lo": list(sc.limits[0]), "hi": list(sc.limits[1])},
            "saturation_fraction": pk.fractions(),  # u1, u2x, u2y, u2z
            "start_u1_N": mon.get("start", {}).get("u1_N"),
            "start_u2_Nm": mon.get("start", {}).get("u2_Nm"),
            "start_demanded_w_radps": mon.get("start", {}).get("demanded_w_radps"),
            "sim_time_s": self.reached_s if self.reached_s is not None else (float(self.t[-1]) if len(e) else 0.0),
            "wall_time_s": self.wall_time_s,
        }
        out["real_time_factor"] = out["sim_time_s"] / self.wall_time_s if self.wall_time_s > 0 else None
        return out


#: what a summary says of Theorem 1 for a controller other than the paper's law
NOT_APPLICABLE = "not applicable: Theorem 1 is about the paper's law (7)-(31), not this controller"


def _min(a):
    return None if a is None or len(a) == 0 else float(np.min(a))


def run(scenario: Scenario | str, plant: str | None = None, progress=None, sink=None, block_s: float = 10.0, *,
        controller=None, loop: str = "auto", trust_code: bool = False) -> RunResult:
    """Run a scenario (a :class:`Scenario`, a built-in name or a file path) on ``plant``
    (``"mujoco"`` or ``"analytic"``; default the scenario's).

    ``controller``: any object of the controller protocol (:mod:`uuv_mujoco.control`), used in
    place of the scenario's own; its ``reset()``, if it has one, is called before the run. The
    monitors of Theorem 1 run only when the controller is the paper's law.

    A run that diverges or whose integrator gives up is returned with ``status`` saying so and
    ``message`` saying when and why; the rows up to then are kept. ``progress(t)`` is called
    about every 1 % of the run with the simulated time. ``sink.rows(t, x, u1, u2, pd)`` (a
    recorder) receives the logged rows in blocks of ``block_s`` simulated seconds as the run
    goes (the analytic model's in one block at the end).

    ``loop`` (MuJoCo plant): ``"auto"`` runs a controller with a compiled form (``native()``,
    :mod:`uuv_mujoco.paper.native_abi`: the paper's law, the nominal and geometric laws) in the
    native loop (:mod:`uuv_mujoco.plant.native_loop`) and any other in Python; ``"python"`` forces
    the Python loop, ``"native"`` refuses a controller without a compiled form. Both loops give
    the same rows bit for bit.

    ``trust_code``: a scenario file that names Python code runs it only when True
    (:func:`~uuv_mujoco.scenario.load_scenario`). An exception other than an arithmetic one
    raised by a user's ``evaluate`` stops the run as a
    :class:`~uuv_mujoco.control.ControllerError` naming the controller and the time.
    """
    if loop not in LOOPS:
        raise ValueError(f"loop must be one of {LOOPS}, got {loop!r}")
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario, trust_code=trust_code)
    kind = scenario.plant.kind if plant is None else plant
    if kind not in ("mujoco", "analytic"):
        raise ValueError(f"plant must be 'mujoco' or 'analytic', got {kind!r}")
    scenario.check_runnable(kind)  # the scenario checked itself for its own plant; this one may differ
    if controller is not None:
        check_controller(controller)
        if kind == "analytic" and law_theorem(controller) is not None and controller.dt is not None:
            raise ValueError("the analytic model evaluates the law inside its integrator (continuous time): give it "
                             "the paper's law with dt=None, or run the discrete-time law on the MuJoCo plant")
    t0 = time.perf_counter()
    if kind == "mujoco":
        res = _run_mujoco(scenario, progress, sink, block_s, controller, loop)
    else:
        res = _run_analytic(scenario, progress, controller)
        if sink is not None:
            sink.rows(res.t, res.x, res.u1, res.u2, res.pd)
    res.wall_time_s = time.perf_counter() - t0
    if len(res.t) and res.theorem is not None:
        with np.errstate(all="ignore"):  # extreme gains give infinite bounds: reported, not warned about
            res.mon, res.constants = monitors(res.theorem, res.vehicle, res.t, res.x, scenario.trajectory)
    return res


def _prepare(ctrl, res_fields: dict) -> None:
    """The run's law (``about``: the law, its name, its theorem: :func:`_law_fields`), then its reset()."""
    res_fields["law"] = ctrl
    res_fields["controller"] = controller_name(ctrl)  # the name the messages use
    res_fields["theorem"] = law_theorem(ctrl)
    reset = getattr(ctrl, "reset", None)
    if callable(reset):
        try:
            reset()
        except Exception as exc:  # a user's reset(): its error, named
            err = _raised(exc, ctrl, res_fields, 0.0)
            if err is exc:
                raise
            raise ControllerError(f"{err} (in reset())") from exc


def _law_fields(about: dict) -> dict:
    """:class:`RunResult`'s law fields from what :func:`_prepare` found."""
    return {"law": about["law"], "law_name": about["controller"], "theorem": about["theorem"]}


def _raised(exc: Exception, ctrl, about: dict, t: float) -> Exception:
    """What a user's ``evaluate`` raising ``exc`` at ``t`` becomes: a ControllerError naming the
    controller and the time (the user's traceback is its cause); the package's own laws' errors
    are the package's and go on as they are."""
    if type(ctrl).__module__.split(".", 1)[0] == "uuv_mujoco":
        return exc
    return ControllerError(f"controller {about['controller']!r} raised at t = {t:.6g} s: {type(exc).__name__}: "
                           f"{' '.join(str(exc).split())}")


def _run_mujoco(sc: Scenario, progress, sink, block_s, controller=None, loop: str = "auto") -> RunResult:
    spec = sc.plant
    with MujocoPlant(sc.vehicle, variant=spec.variant, current=spec.current, timestep=spec.timestep,
                     integrator=spec.integrator, ctrl_limits=sc.limits) as plant:
        veh = plant.vehicle
        ctrl = sc.make_controller(veh) if controller is None else controller
        about: dict = {}
        _prepare(ctrl, about)
        plant.set_state(sc.initial, 0.0)
        n = int(round(sc.duration / spec.control_period))  # control updates after the first
        rows = n // sc.log_every + 3  # the logged rows, the final state, and one for the state at a failure
        t = np.zeros(rows)
        x = np.zeros((rows, 13))
        u = np.zeros((rows, 4))
        pd = np.zeros((rows, 3))
        noise = np.repeat(np.asarray(sc.sensor_noise, float), 3)  # p, v, ω per axis
        noisy = bool(np.any(noise > 0.0))
        rng = np.random.default_rng(sc.seed)
        peaks = Peaks(sc.limits)
        block = max(1, int(round(block_s / sc.log_period)))
        native = _native_law(ctrl) if loop != "python" else None
        if loop == "native" and native is None:
            raise ValueError(f"controller {about['controller']!r} has no compiled form (native()): "
                             "it runs in the Python loop (loop='python' or 'auto')")
        unsafe = plant.native_unsafe() if native is not None else ""
        if unsafe:  # MuJoCo's fatal errors are caught only in the Python loop (MujocoPlant.native_unsafe)
            if loop == "native":
                raise ValueError(f"loop='native' cannot step this plant: {unsafe}; loop='auto' runs it in Python")
            native = None
        if native is not None:
            status, message, row, tk = _native_loop(plant, sc, native, noise, noisy, rng, t, x, u, pd, peaks,
                                                    progress, sink, block)
        else:
            status, message, row, tk = _python_loop(plant, sc, ctrl, about, noise, noisy, rng, t, x, u, pd, peaks,
                                                    progress, sink, block)
        if status == "completed" and abs(plant.time - sc.duration) > 1e-9 * max(1.0, sc.duration):
            status = "incomplete"  # cannot happen after Scenario.check_runnable; never claim what did not run
            message = f"the plant reached t = {plant.time:.9g} s, not the duration {sc.duration:g} s"
        res = RunResult(sc, "mujoco", veh, t[:row], x[:row], u[:row, 0], u[:row, 1:], pd[:row], status, message,
                        **_law_fields(about))
        res.peaks = peaks
        res.reached_s = tk
        return res


def _native_law(ctrl):
    """The controller's compiled form checked (:func:`~uuv_mujoco.paper.native_abi.checked_native`):
    ``(address, buffer, finish)``, or None (it has none). A bare address, a function of another
    signature or a buffer that would have to be copied raises ``NativeLawError``."""
    get = getattr(ctrl, "native", None)
    if not callable(get):
        return None
    law = get()
    if law is None:
        return None
    return checked_native(law, f"{type(ctrl).__name__}.native()")


#: control updates per call into the native loop when nothing asks for more frequent returns
NATIVE_CHUNK = 1 << 16
#: the fewest updates per call when a progress callback asks for returns (about 1 % of the run):
#: each return costs some 30 µs holding the GIL, which runs on threads of a study share
NATIVE_CHUNK_MIN = 512


def _native_loop(plant, sc, native, noise, noisy, rng, t, x, u, pd, peaks, progress, sink, block):
    """The control updates in the compiled loop, in chunks between which the progress callback
    and the sink are served; the same rows as :func:`_python_loop` (module docstring)."""
    from .plant import native_loop as nl

    address, buf, finish = native
    spec = sc.plant
    n = int(round(sc.duration / spec.control_period))
    h = plant.native_handles()
    traj_kind, traj_prm = sc.trajectory.native()
    limited = sc.limits is not None
    lo = np.array(sc.limits[0] if limited else (-math.inf,) * 4, float)
    hi = np.array(sc.limits[1] if limited else (math.inf,) * 4, float)
    pk = np.array([0.0, math.inf, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    chunk = NATIVE_CHUNK
    if progress is not None:
        chunk = min(chunk, max(NATIVE_CHUNK_MIN, n // 100))
    if sink is not None:
        chunk = min(chunk, block * sc.log_every)
    no_noise = np.zeros((0, 9))
    status, message, row, sent = "completed", "", 0, 0
    k = 0
    tk = 0.0
    while k <= n:
        k1 = min(n + 1, k + chunk)
        z = rng.standard_normal((k1 - k, 9)) if noisy else no_noise
        code, k_end, row, bad = plant.run_native(
            nl.loop_chunk, h["step_fn"], h["m"], h["d"], address, buf, h["qpos"], h["qvel"], h["ctrl"], h["act"],
            h["warnings"], h["pstatus"], h["cb_addr"], h["cb_ours"], traj_kind, traj_prm, k, k1, n,
            spec.control_period, sc.duration, spec.steps_per_control, sc.log_every,
            noise, z, limited, lo, hi, pk, t, x, u, pd, row)
        tk = k_end * spec.control_period if k_end < n else sc.duration
        if code == nl.EXPLODED:
            status, message = "diverged", _exploded_message(bad, tk, x[row - 1])
        elif code == nl.NONFINITE_INPUT:
            need = short_buffer_need(u[row - 1], buf.size)
            if need is None:
                status, message = "diverged", f"the controller's input is not finite at t = {tk:.6g} s"
            else:  # the law refused a short buffer (native_abi.signal_short_buffer): it computed nothing
                u[row - 1] = math.nan
                status, message = "failed", (f"the controller's compiled law needs a buffer of {need} float64, "
                                             f"its native() gave {buf.size}: it computed nothing at t = {tk:.6g} s")
        elif code == nl.STEP_FAULT:
            try:
                plant.raise_fault(tk)
            except PlantError as exc:
                status, message = "diverged", str(exc)
        elif code == nl.CALLBACK_REPLACED:
            try:
                plant.step_checks()
            except PlantError as exc:
                status, message = "diverged", str(exc)
        if code != nl.DONE:
            break
        if k1 == n + 1:
            tk = sc.duration
            break
        k = k1
        if h["cb_addr"] == 0:  # MuJoCo's global could not be read from the loop: check between chunks
            try:
                plant.step_checks()
            except PlantError as exc:
                status, message = "diverged", str(exc)
                break
        if progress is not None:
            progress((k - 1) * spec.control_period)
        if sink is not None and row - sent >= block:
            sink.rows(t[sent:row], x[sent:row], u[sent:row, 0], u[sent:row, 1:], pd[sent:row])
            sent = row
    if sink is not None and row > sent:
        sink.rows(t[sent:row], x[sent:row], u[sent:row, 0], u[sent:row, 1:], pd[sent:row])
    if finish is not None:
        finish(buf)
    peaks.u1_max_abs, peaks.u1_min, peaks.u2_max_abs = float(pk[nl.P_U1_MAX]), float(pk[nl.P_U1_MIN]), float(
        pk[nl.P_U2_MAX])
    peaks.n = int(pk[nl.P_N])
    peaks.saturated = [int(c) for c in pk[nl.P_SAT:nl.P_SAT + 4]]
    return status, message, row, tk


def _python_loop(plant, sc, ctrl, about, noise, noisy, rng, t, x, u, pd, peaks, progress, sink, block):
    """The control updates in Python: any controller of the protocol (module docstring)."""
    spec = sc.plant
    every = spec.steps_per_control
    log_every = sc.log_every
    n = int(round(sc.duration / spec.control_period))
    xk = np.zeros(13)
    xm = np.zeros(13)  # what the controller measures
    sample = np.zeros((4, 3))
    traj = sc.trajectory
    tick = max(1, n // 100)
    sent = 0
    status, message, row = "completed", "", 0
    for k in range(n + 1):
        tk = k * spec.control_period if k < n else sc.duration  # n·Δ is the duration to 1e-9 (checked)
        plant.read_into(xk)
        bad = exploded(xk)
        if bad:
            t[row], x[row], pd[row] = tk, xk, traj.sample(tk, sample)[0]
            row += 1
            status, message = "diverged", _exploded_message(bad, tk, xk)
            break
        try:
            traj.sample(tk, sample)
            if noisy:
                xm[:] = xk
                e = noise * rng.standard_normal(9)
                xm[0:3] += e[0:3]
                xm[7:13] += e[3:9]
                u1, u2 = ctrl.evaluate(tk, sample, xm[0:3], xm[3:7], xm[7:10], xm[10:13])
            else:
                u1, u2 = ctrl.evaluate(tk, sample, xk[0:3], xk[3:7], xk[7:10], xk[10:13])
        except ArithmeticError as exc:  # the law's arithmetic broke down: the run stops here, said so
            t[row], x[row], pd[row] = tk, xk, sample[0]
            row += 1
            status, message = "diverged", f"controller {about['controller']!r} raised at t = {tk:.6g} s: " \
                                          f"{type(exc).__name__}: {exc}"
            break
        except Exception as exc:  # the user's bug: it stops the command, named
            err = _raised(exc, ctrl, about, tk)
            if err is exc:
                raise
            raise err from exc
        u1, u2 = _checked_input(u1, u2, tk, about)
        finite = math.isfinite(u1) and math.isfinite(u2[0]) and math.isfinite(u2[1]) and math.isfinite(u2[2])
        if k % log_every == 0 or k == n or not finite:  # the final state is always logged
            t[row], x[row], pd[row] = tk, xk, sample[0]
            u[row, 0], u[row, 1:] = u1, u2
            row += 1
        if not finite:
            status, message = "diverged", f"the controller's input is not finite at t = {tk:.6g} s"
            break
        peaks.add(u1, u2)
        if k == n:
            break
        try:
            plant.step(u1, u2, nstep=every)
        except PlantError as exc:
            status, message = "failed" if isinstance(exc, MujocoFatalError) else "diverged", str(exc)
            break
        if progress is not None and k % tick == 0:
            progress(tk)
        if sink is not None and row - sent >= block:
            sink.rows(t[sent:row], x[sent:row], u[sent:row, 0], u[sent:row, 1:], pd[sent:row])
            sent = row
    if sink is not None and row > sent:
        sink.rows(t[sent:row], x[sent:row], u[sent:row, 0], u[sent:row, 1:], pd[sent:row])
    return status, message, row, tk


def _checked_input(u1, u2, tk: float, about: dict):
    """(u1, u2) as a float and a 3-vector; a wrongly shaped answer is the controller's error, named."""
    if type(u1) is float and type(u2) is np.ndarray and u2.shape == (3,):
        return u1, u2  # the fast path: the paper's law answers exactly so
    try:
        u1f = float(u1)
        u2a = np.asarray(u2, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ControllerError(f"controller {about['controller']!r} at t = {tk:.6g} s returned ({u1!r}, {u2!r}): "
                        f"u1 must be a number and u2 three numbers ({exc})") from None
    if u2a.shape != (3,):
        raise ControllerError(f"controller {about['controller']!r} at t = {tk:.6g} s returned u2 with {u2a.size} "
                        "entries: it must be three body torques (N m)")
    return u1f, u2a


_EXPLODED = {1: f"|p| beyond {EXPLODED_POSITION_M:g} m", 2: "the quaternion is not a unit quaternion",
             3: f"|v| beyond {EXPLODED_SPEED_MPS:g} m/s", 4: f"|ω| beyond {EXPLODED_RATE_RADPS:g} rad/s"}
_EXPLODED_KEY = {1: "p", 2: "q", 3: "v", 4: "ω"}
_EXPLODED_SLICE = {1: slice(0, 3), 2: slice(3, 7), 3: slice(7, 10), 4: slice(10, 13)}


def _exploded_message(bad: int, tk: float, xk: np.ndarray) -> str:
    """What a run that stops on :func:`~uuv_mujoco.plant.frames.exploded`'s code ``bad`` says."""
    return (f"the state exploded at t = {tk:.6g} s: {_EXPLODED[bad]} "
            f"(max |{_EXPLODED_KEY[bad]}| = {np.abs(xk[_EXPLODED_SLICE[bad]]).max():.3g})")


class Peaks:
    """Input extremes over every control update (the log may keep only some of them), and how
    often each commanded input lay outside the scenario's limits (the plant then clamps it)."""

    def __init__(self, limits=None):
        self.u1_max_abs = 0.0
        self.u1_min = math.inf
        self.u2_max_abs = 0.0
        self.n = 0
        self.saturated = [0, 0, 0, 0]
        self.lo, self.hi = limits if limits is not None else ((-math.inf,) * 4, (math.inf,) * 4)
        self.limited = limits is not None

    def add(self, u1, u2):
        self.n += 1
        if self.limited:
            for k, u in enumerate((u1, u2[0], u2[1], u2[2])):
                if u < self.lo[k] or u > self.hi[k]:
                    self.saturated[k] += 1
        a = abs(u1)
        if a > self.u1_max_abs:
            self.u1_max_abs = a
        if u1 < self.u1_min:
            self.u1_min = u1
        b = max(abs(u2[0]), abs(u2[1]), abs(u2[2]))
        if b > self.u2_max_abs:
            self.u2_max_abs = b

    @classmethod
    def of(cls, u1: np.ndarray, u2: np.ndarray, limits=None) -> Peaks:
        p = cls(limits)
        if len(u1):
            p.u1_max_abs, p.u1_min, p.u2_max_abs = float(np.abs(u1).max()), float(u1.min()), float(np.abs(u2).max())
            p.n = len(u1)
            u = np.c_[u1, u2]
            p.saturated = [int(np.sum((u[:, k] < p.lo[k]) | (u[:, k] > p.hi[k]))) for k in range(4)]
        return p

    def fractions(self) -> list[float] | None:
        """Fraction of control updates with u1, u2x, u2y, u2z outside the limits (None: no limits)."""
        if not self.limited or self.n == 0:
            return None
        return [c / self.n for c in self.saturated]


def _run_analytic(sc: Scenario, progress, controller=None) -> RunResult:
    from scipy.integrate import solve_ivp  # here: a MuJoCo run does not need scipy.integrate (0.3 s to import)

    if any(sc.sensor_noise):
        raise ValueError("sensor noise needs the MuJoCo plant: the analytic model integrates the continuous law "
                         "in an adaptive integrator, where sampled noise has no meaning")
    if sc.plant.variant != "exact" or any(sc.plant.current):
        raise ValueError("the analytic model has no current and no extra hydrodynamics: use plant = 'mujoco'")
    veh = load_vehicle(sc.vehicle)
    ctrl = sc.make_controller(veh, "analytic") if controller is None else controller
    about: dict = {}
    _prepare(ctrl, about)
    M, J, h, g = veh.M, veh.J, veh.h, veh.g
    sample = np.zeros((4, 3))
    lo, hi = (None, None) if sc.limits is None else (np.array(sc.limits[0]), np.array(sc.limits[1]))
    dx = np.zeros(13)
    xq = np.zeros(13)
    traj = sc.trajectory
    last = [0.0]
    reached = [0.0]
    step = sc.duration / 100

    def f(t, x):
        reached[0] = max(reached[0], t)
        xq[:] = x
        xq[3:7] /= math.sqrt(x[3] ** 2 + x[4] ** 2 + x[5] ** 2 + x[6] ** 2)
        traj.sample(t, sample)
        try:
            u1, u2 = ctrl.evaluate(t, sample, xq[0:3], xq[3:7], xq[7:10], xq[10:13])
        except ArithmeticError:
            raise
        except Exception as exc:  # the user's bug: it stops the command, named
            err = _raised(exc, ctrl, about, t)
            if err is exc:
                raise
            raise err from exc
        u1, u2 = _checked_input(u1, u2, t, about)
        if lo is not None:  # the scenario's limits, as MuJoCo's ctrlrange clamps them
            u1 = min(max(u1, lo[0]), hi[0])
            u2 = np.clip(u2, lo[1:], hi[1:])
        vector_field_kernel(x, u1, u2, M, J, h, g, dx)
        if progress is not None and t - last[0] >= step:
            last[0] = t
            progress(t)
        return dx.copy()

    spec = sc.plant
    # the grid ends at the duration whatever the log period: the final state is always logged
    t_eval = np.linspace(0.0, sc.duration, max(1, int(round(sc.duration / sc.log_period))) + 1)
    failed = None
    try:
        with np.errstate(all="ignore"):
            sol = solve_ivp(f, (0.0, sc.duration), sc.initial.to_array(), method=spec.method, t_eval=t_eval,
                            rtol=spec.rtol, atol=spec.atol)
    except ArithmeticError as exc:  # the law's arithmetic broke down inside the integrator
        failed = f"controller {about['controller']!r} raised at t = {reached[0]:.6g} s: {type(exc).__name__}: {exc}"
        sol = SimpleNamespace(success=True, t=np.zeros(0), y=np.zeros((13, 0)), message="")
    status, message = "completed", ""
    xs = sol.y.T.copy()
    if failed is not None:
        status, message = "diverged", failed
    elif not sol.success:
        status = "integration failed"
        message = f"scipy {spec.method} (rtol {spec.rtol:g}) stopped at t = {reached[0]:.6g} s: {sol.message}"
    finite = np.all(np.isfinite(xs), axis=1)
    if not np.all(finite):
        cut = int(np.argmin(finite))
        xs, sol_t = xs[:cut], sol.t[:cut]
        status, message = "diverged", f"non-finite state at t = {sol.t[cut]:.6g} s"
    else:
        sol_t = sol.t
    xs[:, 3:7] /= np.linalg.norm(xs[:, 3:7], axis=1, keepdims=True)
    u = np.zeros((len(sol_t), 4))
    pd = np.zeros((len(sol_t), 3))
    for k, (tk, xk) in enumerate(zip(sol_t, xs)):
        traj.sample(tk, sample)
        pd[k] = sample[0]
        try:
            with np.errstate(all="ignore"):
                u1, u2 = _checked_input(*ctrl.evaluate(tk, sample, xk[0:3], xk[3:7], xk[7:10], xk[10:13]), tk, about)
        except ArithmeticError:
            u1, u2 = math.nan, np.full(3, math.nan)  # what the law asked for there is not a number
        u[k, 0], u[k, 1:] = u1, u2
    res = RunResult(sc, "analytic", veh, np.asarray(sol_t), xs, u[:, 0], u[:, 1:], pd, status, message,
                    **_law_fields(about))
    res.reached_s = float(sol_t[-1]) if status == "completed" else reached[0]
    return res


def monitors(law, vehicle: VehicleParams, t: np.ndarray, x: np.ndarray,
             trajectory=None) -> tuple[dict, dict]:
    """Theorem 1 along a run (module docstring): the margins, V(t) and its bound, and the constants.

    ``law`` is the paper's law that drove the run or what its ``theorem1()`` returned (its
    gains, M, estimates and bounding functions are the theorem's; its form does not matter: the
    monitors use the continuous law's definitions), or a scenario of the paper's law.
    ``trajectory`` is the p_d the run tracked (default: the law's, or the scenario's). Every row in one compiled pass
    (:func:`uuv_mujoco.monitors.batched_monitors`); :func:`monitors_reference` is the same,
    row by row in Python (``tests/test_monitor_kernel.py`` compares them).
    """
    from .monitors import batched_monitors

    return batched_monitors(law, vehicle, t, x, trajectory)


def monitors_reference(law, vehicle: VehicleParams, t: np.ndarray, x: np.ndarray,
                       trajectory=None) -> tuple[dict, dict]:
    """:func:`monitors` row by row in Python: the readable reference of the compiled pass.

    ``law`` is the paper's controller that drove the run (its gains, M, estimates and bounding
    functions are the theorem's; its form does not matter: the monitors use the continuous
    law's definitions), or a scenario of the paper's law. ``trajectory`` is the p_d the run
    tracked (default: the law's, or the scenario's).
    """
    from .monitors import assemble, monitor_law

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

"""Controller cost: one evaluation of (7)-(31) against one bare mj_step of the default model.

All in one process and one run: a bare RK4 ``mj_step`` of the default scene (no callback), the
compiled controller (discrete-time and continuous forms), the numpy reference, and a full
closed-loop step of the ``default`` scenario (read the state, sample p_d, evaluate, write ctrl,
step the plant with its callback). Prints each cost and its ratio to the bare step, and where
one discrete-time evaluation's time goes: the p_d sample (Python), the call into the compiled
kernel, the kernel itself (timed in a compiled loop), and the two scalar solves of the
discrete-time law (the closed-form r⁺ and the Newton z⁺, against the bisections they replaced,
which the same kernel compiled with the bisections also shows). The short timings are taken in
interleaved rounds, best of each, so that a load that varies through the run affects the
bare step and the evaluations alike.

Target (issue "The closed loop at the speed of the physics"): one discrete-time evaluation
(p_d sample + kernel) costs at most 0.25 bare steps.

    python benchmarks/bench_controller.py [--evals N] [--rounds R]
"""

from __future__ import annotations

import argparse
import sys
import time
import types
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from baseline import BareStep  # noqa: E402

from uuv_mujoco.closed_loop import run  # noqa: E402
from uuv_mujoco.paper import controller as ref_module  # noqa: E402
from uuv_mujoco.paper import fast, solvers  # noqa: E402
from uuv_mujoco.plant.model_file import load_vehicle  # noqa: E402
from uuv_mujoco.plant.mujoco_plant import MujocoPlant  # noqa: E402
from uuv_mujoco.scenario import load_scenario  # noqa: E402

TARGET_RATIO = 0.25


def _best_of(fn, repeats=5):
    return min(fn() for _ in range(repeats))


def _kernel_with(r_solver, z_solver):
    """``control_kernel`` compiled again with other r⁺, z⁺ solvers (same signatures)."""
    py = fast.control_kernel.py_func
    glb = dict(py.__globals__, _solve_r_plus=r_solver, _solve_z_plus=z_solver)
    return numba.njit(types.FunctionType(py.__code__, glb, "control_kernel_variant", py.__defaults__))


def _kernel_loop(kernel):
    """A compiled loop of ``reps`` kernel calls over the 64 states: the kernel without the call from Python."""

    @numba.njit
    def loop(reps, samples, P, Q, V, W, cfg, th1, th2h, delta2, out, Y1, phi_b, Y2):
        acc = 0.0
        for k in range(reps):
            j = k & 63
            kernel(samples[j], P[j], Q[j], V[j], W[j], cfg, th1, th2h, delta2, out, Y1, phi_b, Y2)
            acc += out[fast.O_U1]
        return acc

    return loop


@numba.njit
def _r_loop(solver, reps, A):
    acc = 0.0
    for k in range(reps):
        a = A[k % A.shape[0]]
        acc += solver(a[0], a[1], a[2], a[3], a[4], a[5])
    return acc


@numba.njit
def _z_loop(solver, reps, Bz, Dz, Pz, out):
    acc = 0.0
    for k in range(reps):
        j = k % Bz.shape[0]
        solver(Bz[j], Dz[j], Pz[j, 0], Pz[j, 1], Pz[j, 2], out)
        acc += out[0]
    return acc


def _solver_arguments(ctrl, states, times):
    """The arguments of every r⁺ and z⁺ solve the numpy reference makes at these states."""
    r_args, z_args = [], []
    r_orig, z_orig = ref_module._solve_r_plus, ref_module._solve_z_plus

    def r_rec(*a):
        r_args.append(a)
        return r_orig(*a)

    def z_rec(b, D, rho, eps, sigma, out):
        z_args.append((np.array(b, float), np.array(D, float), rho, eps, sigma))
        return z_orig(b, D, rho, eps, sigma, out)

    ref_module._solve_r_plus, ref_module._solve_z_plus = r_rec, z_rec
    try:
        for t, x in zip(times, states):
            ctrl(t, x[0:3], x[3:7], x[7:10], x[10:13])
    finally:
        ref_module._solve_r_plus, ref_module._solve_z_plus = r_orig, z_orig
    return (np.array(r_args, float), np.array([a[0] for a in z_args]), np.array([a[1] for a in z_args]),
            np.array([a[2:] for a in z_args], float))


def measure(evals: int = 20000, rounds: int = 7) -> dict:
    """Seconds per bare step, plant step, controller evaluation (both forms, and the discrete one
    with the bisection solves), its parts, numpy reference evaluation and closed-loop step of
    `default`, all measured now."""
    n = evals
    sc = load_scenario("default")
    bare = BareStep(sc, n)
    model = bare.model

    veh = load_vehicle(sc.vehicle)
    rng = np.random.default_rng(0)
    states = [np.concatenate([rng.uniform(-2, 6, 3), q / np.linalg.norm(q), rng.normal(0, 0.5, 3),
                              rng.normal(0, 0.3, 3)]) for q in rng.normal(size=(64, 4))]
    times = rng.uniform(0, 60, 64)
    xs = [(x[0:3].copy(), x[3:7].copy(), x[7:10].copy(), x[10:13].copy()) for x in states]
    samples = np.array([sc.trajectory.sample(t) for t in times])
    P, Q, V, W = (np.array([x[i] for x in xs]) for i in range(4))

    disc = sc.controller(veh, form="discrete")
    cont = sc.controller(veh, form="continuous")
    bisect_kernel = _kernel_with(solvers.solve_r_plus_bisect, solvers.solve_z_plus_bisect)

    def evaluation(ctrl, kernel=None):
        """p_d sample + kernel, as the closed loop calls them (``kernel``: another compiled kernel)."""
        sample = np.zeros((4, 3))
        if kernel is None:
            call = ctrl.evaluate
        else:
            def call(t, s, p, q, v, w):
                kernel(s, p, q, v, w, ctrl.cfg, ctrl.theta1_hat, ctrl.theta2_hat, ctrl.delta2, ctrl.out, ctrl.Y1,
                       ctrl.phi_b, ctrl.Y2)
        call(1.0, sc.trajectory.sample(1.0, sample), *xs[0])  # compile / warm

        def once():
            t = time.perf_counter()
            for k in range(n):
                j = k & 63
                sc.trajectory.sample(times[j], sample)
                call(times[j], sample, *xs[j])
            return (time.perf_counter() - t) / n

        return once

    def sample_only():
        sample = np.zeros((4, 3))
        t = time.perf_counter()
        for k in range(n):
            sc.trajectory.sample(times[k & 63], sample)
        return (time.perf_counter() - t) / n

    def call_only(ctrl):
        def once():
            t = time.perf_counter()
            for k in range(n):
                j = k & 63
                ctrl.evaluate(times[j], samples[j], *xs[j])
            return (time.perf_counter() - t) / n

        return once

    def in_loop(ctrl, kernel):
        loop = _kernel_loop(kernel)
        args = (samples, P, Q, V, W, ctrl.cfg, ctrl.theta1_hat, ctrl.theta2_hat, ctrl.delta2, ctrl.out, ctrl.Y1,
                ctrl.phi_b, ctrl.Y2)
        loop(64, *args)  # compile

        def once():
            t = time.perf_counter()
            loop(n, *args)
            return (time.perf_counter() - t) / n

        return once

    r_args, z_b, z_D, z_p = _solver_arguments(sc.controller(veh, form="discrete", fast=False), states, times)
    z_out = np.zeros(3)

    def r_solve(solver):
        _r_loop(solver, 64, r_args)

        def once():
            t = time.perf_counter()
            _r_loop(solver, n, r_args)
            return (time.perf_counter() - t) / n

        return once

    def z_solve(solver):
        _z_loop(solver, 64, z_b, z_D, z_p, z_out)

        def once():
            t = time.perf_counter()
            _z_loop(solver, n, z_b, z_D, z_p, z_out)
            return (time.perf_counter() - t) / n

        return once

    timers = {
        "bare": bare,
        "discrete": evaluation(disc),
        "discrete_bisect": evaluation(disc, bisect_kernel),
        "continuous": evaluation(cont),
        "sample": sample_only,
        "call_discrete": call_only(disc),
        "kernel_discrete": in_loop(disc, fast.control_kernel),
        "kernel_discrete_bisect": in_loop(disc, bisect_kernel),
        "kernel_continuous": in_loop(cont, fast.control_kernel),
        "r_closed": r_solve(solvers.solve_r_plus),
        "r_bisect": r_solve(solvers.solve_r_plus_bisect),
        "z_newton": z_solve(solvers.solve_z_plus),
        "z_bisect": z_solve(solvers.solve_z_plus_bisect),
    }
    best = {k: float("inf") for k in timers}
    for _ in range(rounds):  # interleaved: each round times everything once
        for k, fn in timers.items():
            best[k] = min(best[k], fn())

    ref = sc.controller(veh, form="discrete", fast=False)

    def reference():
        reps = max(200, n // 50)
        t = time.perf_counter()
        for k in range(reps):
            x = states[k & 63]
            ref(times[k & 63], x[0:3], x[3:7], x[7:10], x[10:13])
        return (time.perf_counter() - t) / reps

    t_ref = _best_of(reference, 3)
    short = sc.replace(duration=20.0)
    run(short)  # warm: callback build, compiles
    loops = []
    for _ in range(3):
        res = run(short)
        loops.append(res.wall_time_s / (len(res.t) * short.log_every))
    t_loop = min(loops)  # includes the monitors' pass over the logged rows
    with MujocoPlant(sc.vehicle) as plant:
        u2 = np.zeros(3)

        def plant_steps():
            plant.set_state(sc.initial)
            t = time.perf_counter()
            for _ in range(n):
                plant.step(0.0, u2)
            return (time.perf_counter() - t) / n

        t_plant = _best_of(plant_steps)
    return dict(best, plant=t_plant, reference=t_ref, loop=t_loop, timestep=model.opt.timestep,
                solves_per_eval=(len(r_args) / 64.0, len(z_b) / 64.0))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--evals", type=int, default=20000)
    ap.add_argument("--rounds", type=int, default=7)
    args = ap.parse_args(argv)
    c = measure(args.evals, args.rounds)
    t_bare = c["bare"]
    print(f"bare mj_step (default scene, RK4, {c['timestep'] * 1e3:g} ms): {t_bare * 1e6:8.2f} us")
    rows = [
        ("controller, discrete-time form (p_d sample + kernel)", c["discrete"]),
        ("  the same with the bisection solves (the solver before)", c["discrete_bisect"]),
        ("controller, continuous form (p_d sample + kernel)", c["continuous"]),
        ("where a discrete-time evaluation goes:", None),
        ("  p_d sample (Python)", c["sample"]),
        ("  evaluate() from Python, no sample (call + kernel)", c["call_discrete"]),
        ("  kernel alone, in a compiled loop", c["kernel_discrete"]),
        ("  kernel alone, with the bisection solves", c["kernel_discrete_bisect"]),
        ("  kernel alone, continuous form (no solves)", c["kernel_continuous"]),
        ("  r+ solve: closed form + Newton polish", c["r_closed"]),
        ("  r+ solve: bisection (before)", c["r_bisect"]),
        ("  z+ solve: closed-form start + Newton", c["z_newton"]),
        ("  z+ solve: bisection (before)", c["z_bisect"]),
        ("controller, numpy reference (discrete form)", c["reference"]),
        ("closed-loop step of 'default' (plant + controller + log + monitors)", c["loop"]),
    ]
    for name, tt in rows:
        if tt is None:
            print(name)
        else:
            print(f"{name:<70} {tt * 1e6:9.3f} us  = {tt / t_bare:7.3f} bare steps")
    call = c["call_discrete"] - c["kernel_discrete"]
    print(f"{'  => the call from Python (dispatch, argument checks)':<70} {call * 1e6:9.3f} us  = "
          f"{call / t_bare:7.3f} bare steps")
    ratio = c["discrete"] / t_bare
    before = c["discrete_bisect"] / t_bare
    ok = ratio <= TARGET_RATIO
    print(f"one discrete-time evaluation: {ratio:.3f} bare steps (with the bisections: {before:.3f})")
    print(f"target: one evaluation <= {TARGET_RATIO:g} bare steps: {'met' if ok else 'NOT met'} ({ratio:.3f})")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())

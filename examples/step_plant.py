"""Stepping the plant yourself: a hand-written closed loop on ``um.MujocoPlant``, and proof that
``um.run`` does exactly the same.

What it shows: the loop ``um.run`` runs for a MuJoCo scenario, written out with the public API:
at update k (t_k = k · control_period) read the state, sample p_d and its derivatives at t_k,
evaluate the paper's law, and step ``control_period / timestep`` MuJoCo steps with the input
held; keep a row every ``sc.log_every`` updates. Then it runs ``um.run(sc)`` and checks that its
logged states ``res.x`` (and inputs ``res.u1``, ``res.u2``, times ``res.t``) are the loop's,
bit for bit. Run it with::

    python examples/step_plant.py                   # default, its full 60 s
    python examples/step_plant.py --duration 10     # shorter
    python examples/step_plant.py --timestep 0.005 --log-period 0.05   # 2 MuJoCo steps per update,
                                                                        # a row every 5 updates

It prints the largest difference and exits 0 only if the arrays are identical.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np

import uuv_mujoco as um


def hand_loop(sc):
    """The closed loop of ``um.run(sc)`` on the MuJoCo plant, written out: (t, x, u1, u2) rows."""
    spec = sc.plant
    with um.MujocoPlant(sc.vehicle, variant=spec.variant, current=spec.current, timestep=spec.timestep,
                        integrator=spec.integrator, ctrl_limits=sc.limits) as plant:
        law = sc.make_controller(plant.vehicle)  # the scenario's law from its registry factory (a um.PaperLaw)
        if callable(getattr(law, "reset", None)):  # um.run calls reset() when a controller has one;
            law.reset()  # the paper's law is stateless and has none
        plant.set_state(sc.initial, 0.0)
        steps = spec.steps_per_control  # MuJoCo steps per control update
        n = int(round(sc.duration / spec.control_period))  # control updates after the first
        x = np.zeros(13)  # the state buffer, refilled in place (read_into allocates nothing)
        ref = np.zeros((4, 3))  # p_d, ṗ_d, p̈_d, p⃛_d
        rows = []
        for k in range(n + 1):
            t = k * spec.control_period  # computed from k, never accumulated: no drift
            plant.read_into(x)
            sc.trajectory.sample(t, ref)
            u1, u2 = law.evaluate(t, ref, x[0:3], x[3:7], x[7:10], x[10:13])  # u2: a view the next call overwrites
            if k % sc.log_every == 0:
                rows.append((t, x.copy(), float(u1), np.array(u2, float)))
            if k == n:
                break
            plant.step(u1, u2, nstep=steps)  # the input is held over the control period
    t = np.array([r[0] for r in rows])
    return t, np.array([r[1] for r in rows]), np.array([r[2] for r in rows]), np.array([r[3] for r in rows])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the scenario's)")
    ap.add_argument("--scenario", default="default", help="a scenario of the paper's law (default: default)")
    ap.add_argument("--timestep", type=float, default=None,
                    help="MuJoCo timestep (s), a divisor of the control period (default: the scenario's)")
    ap.add_argument("--log-period", type=float, default=None,
                    help="seconds between logged rows, a multiple of the control period (default: the scenario's)")
    args = ap.parse_args(argv)

    sc = um.load_scenario(args.scenario)
    if args.duration is not None:
        sc = sc.replace(duration=args.duration)
    if args.timestep is not None:
        sc = sc.replace(plant=dataclasses.replace(sc.plant, timestep=args.timestep))
    if args.log_period is not None:
        sc = sc.replace(log_period=args.log_period)
    for what, ratio in (("control_period / timestep", sc.plant.control_period / sc.plant.timestep),
                        ("log_period / control_period", sc.log_period / sc.plant.control_period)):
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            print(f"{what} = {ratio:g}: must be a positive whole number")
            return 2
    if sc.plant.kind != "mujoco" or any(sc.sensor_noise):
        print(f"{sc.name}: this example writes out the noise-free MuJoCo loop only")
        return 1
    t, x, u1, u2 = hand_loop(sc)
    res = um.run(sc)
    print(f"{sc.name}: {len(t)} rows over {sc.duration:g} s (a row every {sc.log_every} updates of "
          f"{sc.plant.control_period * 1e3:g} ms, {sc.plant.steps_per_control} MuJoCo steps each)")
    print(f"  hand-written loop: final ‖e_p‖ {np.linalg.norm(x[-1, :3] - sc.trajectory.sample(t[-1])[0]):.6g} m")
    print(f"  um.run:            final ‖e_p‖ {res.summary()['final_position_error_m']:.6g} m ({res.status})")
    same_shape = res.x.shape == x.shape and res.t.shape == t.shape
    if not same_shape:
        print(f"FAILED: um.run logged {res.x.shape[0]} rows, the loop {x.shape[0]}")
        return 1
    diffs = {"t": np.abs(res.t - t).max(), "x": np.abs(res.x - x).max(), "u1": np.abs(res.u1 - u1).max(),
             "u2": np.abs(res.u2 - u2).max()}
    print("  max |um.run − loop|: " + ", ".join(f"{k} {v:.3g}" for k, v in diffs.items()))
    identical = all(np.array_equal(a, b) for a, b in ((res.t, t), (res.x, x), (res.u1, u1), (res.u2, u2)))
    print(("OK: " if identical else "FAILED: ") + "um.run's t, x, u1, u2 are "
          + ("identical to the loop's, bit for bit" if identical else "not identical to the loop's"))
    return 0 if identical else 1


if __name__ == "__main__":
    sys.exit(main())

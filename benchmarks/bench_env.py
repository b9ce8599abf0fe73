"""Env step cost: one ``uuv_mujoco/Tracking-v0`` step against one plant step of the same scene.

Three measurements of the scenario's scene, in this process, each the best over R rounds (each
round measures all of them in turn, N steps after a warm-up of N steps):

- a bare ``mj_step`` (the scene compiled by itself, stepped before any plant installs the
  passive callback: no hydrodynamics), the unit of the comparison;
- ``MujocoPlant.step(u1, u2, nstep=control_period/timestep)``, the plant as ``uuv_mujoco.run``
  and the env build it (callback included);
- one env step, through ``gymnasium.make`` (its OrderEnforcing and PassiveEnvChecker wrappers) and
  on ``env.unwrapped``: the action mapped to the input, the same plant step, the state read, the
  divergence check, p_d sampled, the observation and the reward.

Both the plant and the env are driven with zero input from the same moving initial state. Prints
the difference (env − plant) per step in units of the bare step; the issue's target is at most 3.

    python benchmarks/bench_env.py [--scenario default] [--steps N] [--rounds R]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import uuv_mujoco.envs as envs  # noqa: E402
from baseline import BareStep  # noqa: E402
from uuv_mujoco.compare import default_initial_state  # noqa: E402
from uuv_mujoco.plant.mujoco_plant import MujocoPlant  # noqa: E402
from uuv_mujoco.scenario import load_scenario  # noqa: E402

TARGET_BARE_STEPS = 3.0


def _timed(fn, *args):
    """One warm-up call, then the time per step of one more."""
    fn(*args)
    return fn(*args)


def _plant_steps(plant, sc, n, every):
    plant.set_state(sc.initial, 0.0)
    u2 = np.zeros(3)
    t = time.perf_counter()
    for _ in range(n):
        plant.step(0.0, u2, nstep=every)
    return (time.perf_counter() - t) / n


def _env_steps(env, action, n):
    env.reset()
    step = env.step
    t = time.perf_counter()
    for _ in range(n):
        step(action)
    return (time.perf_counter() - t) / n


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="default")
    ap.add_argument("--steps", type=int, default=2000, help="steps per repeat (at most an episode's)")
    ap.add_argument("--rounds", type=int, default=9, help="rounds of the four measurements; the best of each")
    args = ap.parse_args(argv)
    sc = load_scenario(args.scenario)
    sc = sc.replace(initial=default_initial_state())  # moving, as bench_plant.py's states
    spec = sc.plant
    every = spec.steps_per_control
    n = min(args.steps, int(round(sc.duration / spec.control_period)))

    bare = BareStep(sc, n)  # the same scene, timestep and integrator, no plant open

    # rounds interleave the four, so that a change of machine load hits all of them; the bare step
    # runs with no plant open (the last plant to close uninstalls the callback)
    best = {"bare": np.inf, "plant": np.inf, "env": np.inf, "unwrapped": np.inf}
    for _ in range(args.rounds):
        best["bare"] = min(best["bare"], _timed(bare))
        with MujocoPlant(sc.vehicle, variant=spec.variant, current=spec.current, timestep=spec.timestep,
                         integrator=spec.integrator, ctrl_limits=sc.limits) as plant:
            env = gym.make(envs.ENV_ID, scenario=sc)
            action = env.unwrapped.input_to_action(0.0, np.zeros(3))  # zero input, as the plant's
            best["plant"] = min(best["plant"], _timed(_plant_steps, plant, sc, n, every))
            best["env"] = min(best["env"], _timed(_env_steps, env, action, n))
            best["unwrapped"] = min(best["unwrapped"], _timed(_env_steps, env.unwrapped, action, n))
            env.close()
        assert mujoco.get_mjcb_passive() is None, "the callback outlived the plants: the next bare step is not bare"
    t_bare, t_plant, t_env, t_raw = best["bare"], best["plant"], best["env"], best["unwrapped"]

    def line(name, t):
        return f"  {name:<34}{1 / t:12,.0f} steps/s {t * 1e6:9.2f} us/step"

    print(f"scenario {sc.name}: {sc.vehicle}, {spec.integrator} at {spec.timestep * 1e3:g} ms, "
          f"{every} MuJoCo step(s) per env step, {n} steps, best of {args.rounds} rounds")
    print(line("bare mj_step", t_bare))
    print(line(f"MujocoPlant.step(nstep={every})", t_plant))
    print(line("env.step (gymnasium.make)", t_env))
    print(line("env.unwrapped.step", t_raw))
    d_env = (t_env - t_plant) / t_bare
    d_raw = (t_raw - t_plant) / t_bare
    verdict = "met" if d_env <= TARGET_BARE_STEPS else "NOT met"
    print(f"  env − plant: {(t_env - t_plant) * 1e6:.2f} us = {d_env:.2f} bare steps through gymnasium.make, "
          f"{(t_raw - t_plant) * 1e6:.2f} us = {d_raw:.2f} unwrapped (target <= {TARGET_BARE_STEPS:g}: {verdict})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Plant step cost: MujocoPlant.step (callback included) against a bare mj_step.

Both run the same scene, integrator and timestep in this process; the bare step runs before
any plant is open, with no callback installed. Prints rates and
the ratio; the issue's target is a ratio of at most 3.

    python benchmarks/bench_plant.py [--vehicle V] [--steps N]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from baseline import BareStep  # noqa: E402

from uuv_mujoco.compare import default_initial_state  # noqa: E402
from uuv_mujoco.plant.mujoco_plant import MujocoPlant  # noqa: E402
from uuv_mujoco.scenario import load_scenario  # noqa: E402

TARGET_RATIO = 3.0


def _best_of(fn, repeats=5):
    return min(fn() for _ in range(repeats))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="bluerov2_heavy")
    ap.add_argument("--steps", type=int, default=20000)
    args = ap.parse_args(argv)
    n = args.steps
    bare = BareStep(load_scenario("default").replace(vehicle=args.vehicle), n)
    t_bare = _best_of(bare)
    with MujocoPlant(args.vehicle) as plant:
        u2 = np.zeros(3)

        def plant_steps():
            plant.set_state(default_initial_state())
            t = time.perf_counter()
            for _ in range(n):
                plant.step(0.0, u2)
            return (time.perf_counter() - t) / n

        t_plant = _best_of(plant_steps)
        integrator = plant.integrator
        dt = plant.timestep
    ratio = t_plant / t_bare
    print(f"vehicle {args.vehicle}, {integrator} at {dt * 1e3:g} ms, {n} steps, best of 5")
    print(f"  bare mj_step           {1 / t_bare:12,.0f} steps/s   {t_bare * 1e6:8.2f} us/step")
    print(f"  MujocoPlant.step       {1 / t_plant:12,.0f} steps/s   {t_plant * 1e6:8.2f} us/step")
    verdict = "met" if ratio <= TARGET_RATIO else "NOT met"
    print(f"  ratio plant/bare       {ratio:8.2f}   (target <= {TARGET_RATIO:g}: {verdict})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

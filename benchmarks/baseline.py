"""The baseline every benchmark divides by: a bare RK4 ``mj_step`` of a scenario's scene.

The scene compiled by itself (no plant, so no passive callback installed), at the scenario's
timestep and integrator, stepped from Python ``mujoco.mj_step(model, data)`` from a moving state
with zero input (without the callback's damping a constant thrust would run away).
"""

from __future__ import annotations

import time

import mujoco

from uuv_mujoco.plant.model_file import compile_scene


class BareStep:
    """``BareStep(scenario)()`` → seconds per bare step, measured now over ``n`` steps."""

    def __init__(self, scenario, n: int = 6000):
        spec = scenario.plant
        self.model = compile_scene(scenario.vehicle)
        self.model.opt.timestep = spec.timestep
        self.model.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{spec.integrator.upper()}")
        self.data = mujoco.MjData(self.model)
        self.n = n

    def __call__(self) -> float:
        if mujoco.get_mjcb_passive() is not None:
            raise RuntimeError("a passive callback is installed (a plant is open): the step would not be bare")
        model, data = self.model, self.data
        mujoco.mj_resetData(model, data)
        data.qvel[:] = [0.3, -0.1, 0.2, 0.1, 0.2, -0.3]
        t = time.perf_counter()
        for _ in range(self.n):
            mujoco.mj_step(model, data)
        return (time.perf_counter() - t) / self.n

"""The global passive callback: plants in one process do not disturb each other or others."""

import mujoco
import numpy as np
import pytest

from uuv_mujoco.compare import RichInput, default_initial_state
from uuv_mujoco.plant import passive
from uuv_mujoco.plant.model_file import compile_scene
from uuv_mujoco.plant.mujoco_plant import MujocoPlant, PlantError

N = 300


def _run_alone(vehicle):
    with MujocoPlant(vehicle) as plant:
        return _drive(plant, N)


def _drive(plant, n, steps=None):
    u = RichInput.for_vehicle(plant.vehicle)
    plant.set_state(default_initial_state())
    out = []
    for k in range(n):
        plant.step(*u(k * plant.timestep))
        out.append(np.concatenate([plant.data.qpos, plant.data.qvel]))
    return np.array(out)


def test_two_plants_stepped_alternately_give_exactly_what_each_gives_alone():
    alone = {v: _run_alone(v) for v in ("bluerov2_heavy", "remus100")}
    a = MujocoPlant("bluerov2_heavy")
    b = MujocoPlant("remus100")
    try:
        ua, ub = RichInput.for_vehicle(a.vehicle), RichInput.for_vehicle(b.vehicle)
        a.set_state(default_initial_state())
        b.set_state(default_initial_state())
        xa, xb = [], []
        for k in range(N):
            a.step(*ua(k * a.timestep))
            b.step(*ub(k * b.timestep))
            xa.append(np.concatenate([a.data.qpos, a.data.qvel]))
            xb.append(np.concatenate([b.data.qpos, b.data.qvel]))
    finally:
        a.close()
        b.close()
    for name, got in (("bluerov2_heavy", np.array(xa)), ("remus100", np.array(xb))):
        diff = np.flatnonzero(np.any(got != alone[name], axis=1))
        assert diff.size == 0, f"{name}: alternated run differs from the lone run first at step {diff[0]}"
    # and the two vehicles really are different systems
    assert np.abs(alone["bluerov2_heavy"] - alone["remus100"]).max() > 1e-2


def test_a_foreign_model_is_left_as_mujoco_computes_it():
    """An mjData not created by a plant, stepped while the callback is installed, is untouched."""
    model = compile_scene("bluerov2_heavy")

    def run():
        data = mujoco.MjData(model)
        data.qvel[:] = [0.3, -0.2, 0.1, 0.2, 0.5, -0.4]
        for _ in range(100):
            mujoco.mj_step(model, data)
        return np.concatenate([data.qpos, data.qvel, data.qfrc_passive])

    reference = run()
    with MujocoPlant("remus100"):
        assert passive.installed()
        with_callback = run()
    np.testing.assert_array_equal(with_callback, reference)


def test_models_compile_while_a_plant_is_open_and_closing_the_last_plant_removes_the_callback():
    assert mujoco.get_mjcb_passive() is None
    a = MujocoPlant("bluerov2_heavy")
    b = MujocoPlant("remus100")  # compiles while a's callback is installed
    assert passive.installed()
    a.close()
    assert passive.installed(), "closing one plant must not remove the callback another still needs"
    b.step(1.0, [0, 0, 0])
    b.close()
    b.close()  # idempotent
    assert mujoco.get_mjcb_passive() is None
    with pytest.raises(PlantError, match="closed"):
        b.step(1.0, [0, 0, 0])


def test_another_libraries_callback_is_not_overwritten():
    def theirs(m, d):
        pass

    mujoco.set_mjcb_passive(theirs)
    try:
        with pytest.raises(passive.PassiveCallbackError, match="another passive callback"):
            MujocoPlant()
        assert mujoco.get_mjcb_passive() is theirs
    finally:
        mujoco.set_mjcb_passive(None)


def test_a_non_finite_state_inside_a_step_stops_with_an_error_naming_it():
    with MujocoPlant() as plant:
        plant.set_state(default_initial_state())
        plant.step(1.0, [0, 0, 0])
        plant.data.qvel[4] = np.nan
        with pytest.raises(PlantError, match=r"from t = 0\.01 s.*BADQVEL \(index 4\)"):
            plant.step(1.0, [0, 0, 0])


def test_a_non_finite_input_stops_with_an_error():
    with MujocoPlant() as plant:
        plant.set_state(default_initial_state())
        with pytest.raises(PlantError, match=r"from t = 0 s"):
            plant.step(np.nan, [0, 0, 0])

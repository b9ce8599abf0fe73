"""qpos/qvel <-> (p, q, v, ω): round trips, and agreement with MuJoCo's own kinematics."""

import mujoco
import numpy as np
import pytest

from uuv_mujoco.paper.dynamics import State
from uuv_mujoco.paper.kinematics import quat_from_rotvec, rotation
from uuv_mujoco.plant.frames import mujoco_from_state, state_from_mujoco
from uuv_mujoco.plant.mujoco_plant import MujocoPlant

# Conversions are a few flops on O(1) numbers: agreement to a few ulps.
EXACT = 1e-13

rng = np.random.default_rng(7)
STATES = [
    State(rng.normal(size=3), quat_from_rotvec(rng.normal(size=3)), rng.normal(size=3), rng.normal(size=3))
    for _ in range(10)
]


@pytest.fixture(scope="module")
def plant():
    with MujocoPlant() as p:
        yield p


@pytest.mark.parametrize("state", STATES)
def test_state_round_trips_through_qpos_qvel(state):
    qpos, qvel = mujoco_from_state(state)
    back = state_from_mujoco(qpos, qvel)
    for name in ("p", "q", "v", "w"):
        np.testing.assert_allclose(getattr(back, name), getattr(state, name), atol=EXACT, err_msg=name)


@pytest.mark.parametrize("state", STATES)
def test_conversion_agrees_with_mujoco_xmat_objectvelocity_and_sensors(plant, state):
    plant.set_state(state)
    m, d = plant.model, plant.data
    body = plant.layout.body
    np.testing.assert_allclose(d.xmat[body].reshape(3, 3), rotation(state.q), atol=EXACT, err_msg="xmat vs R(q)")
    res = np.zeros(6)
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, body, res, 1)  # local frame: [ω, v]
    np.testing.assert_allclose(res[3:], state.v, atol=EXACT, err_msg="mj_objectVelocity linear (body) vs v")
    np.testing.assert_allclose(res[:3], state.w, atol=EXACT, err_msg="mj_objectVelocity angular (body) vs ω")
    got = plant.state
    for name in ("p", "q", "v", "w"):
        np.testing.assert_allclose(getattr(got, name), getattr(state, name), atol=EXACT, err_msg=name)

    def sensor(name):
        s = m.sensor(name)
        return d.sensordata[s.adr[0] : s.adr[0] + s.dim[0]]

    np.testing.assert_allclose(sensor("position"), state.p, atol=EXACT, err_msg="framepos sensor")
    np.testing.assert_allclose(sensor("orientation"), state.q, atol=EXACT, err_msg="framequat sensor")
    np.testing.assert_allclose(sensor("linear_velocity"), state.v, atol=EXACT, err_msg="velocimeter sensor")
    np.testing.assert_allclose(sensor("angular_velocity"), state.w, atol=EXACT, err_msg="gyro sensor")


def test_inputs_reach_the_body_axes(plant):
    """ctrl of u1 pushes along body x; u2 are torques about the body axes."""
    q = quat_from_rotvec(np.array([0.4, -0.2, 0.9]))
    plant.set_state(State(np.zeros(3), q, np.zeros(3), np.zeros(3)))
    plant.set_input(2.0, [0.1, -0.2, 0.3])
    mujoco.mj_forward(plant.model, plant.data)
    R = rotation(q)
    np.testing.assert_allclose(plant.data.qfrc_actuator[:3], R @ [2.0, 0, 0], atol=EXACT)
    np.testing.assert_allclose(plant.data.qfrc_actuator[3:], [0.1, -0.2, 0.3], atol=EXACT)
    plant.set_input(0.0, [0.0, 0.0, 0.0])


@pytest.mark.parametrize("state", STATES)
def test_fast_read_equals_the_state_conversion(plant, state):
    plant.set_state(state)
    out = np.zeros(13)
    plant.read_into(out)
    np.testing.assert_allclose(out, plant.state.to_array(), rtol=0, atol=EXACT)


@pytest.mark.parametrize("state", STATES)
def test_fast_read_is_the_state_conversion_to_the_bit(plant, state):
    """Both reads form Rᵀ qvel with the one R(q) of kinematics.rotation_entries."""
    plant.set_state(state)
    out = np.zeros(13)
    plant.read_into(out)
    assert np.array_equal(out, plant.state.to_array())

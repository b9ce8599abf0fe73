"""Desired trajectories: each derivative against central differences of the one below it, the
compiled kernels against numpy references kept here, and the speed bounds Theorem 1 uses."""

import numpy as np
import pytest

from uuv_mujoco.paper.trajectory import Helix, Lawnmower, SoftStart

TRAJS = {
    "soft_start_paper": SoftStart(),
    "soft_start_default": SoftStart((5.0, 5.0, 2.0), 0.002, (0.0, 10.0, 20.0)),
    "helix": Helix(),
    "lawnmower": Lawnmower(),
}


@pytest.mark.parametrize("name", TRAJS)
def test_each_derivative_is_the_derivative_of_the_one_below(name):
    traj = TRAJS[name]
    h = 1e-5
    # avoid the τ_i of (48), where p⃛ jumps and a central difference straddles the jump
    for t in np.linspace(0.37, 79.3, 41):
        lo, mid, hi = traj.sample(t - h), traj.sample(t), traj.sample(t + h)
        fd = (hi[:3] - lo[:3]) / (2 * h)
        # O(h²) truncation times the next derivative, O(1e-16·|p|/h) rounding: 1e-6 of the
        # largest derivative row covers both for every trajectory here
        scale = np.abs(mid[1:]).max(axis=1, keepdims=True) + 1e-9
        err = np.abs(fd - mid[1:]).max(axis=1, keepdims=True)
        assert np.all(err <= 1e-6 * scale + 1e-9), (name, t, err.ravel(), scale.ravel())


def _soft_start_numpy(traj, t):
    """(48)-(49) in numpy, the reference for the compiled kernel (the package samples through it only)."""
    a = np.asarray(traj.amplitude, float)
    k = traj.k
    s = np.maximum(t - np.asarray(traj.tau, float), 0.0)
    on = (t - np.asarray(traj.tau, float)) >= 0.0
    f = np.exp(-k * s**3)
    pd = np.where(on, a * (1.0 - f), 0.0)
    dpd = np.where(on, 3.0 * a * k * s**2 * f, 0.0)
    ddpd = np.where(on, a * f * (6.0 * k * s - 9.0 * k**2 * s**4), 0.0)
    dddpd = np.where(on, a * f * (6.0 * k - 54.0 * k**2 * s**3 + 27.0 * k**3 * s**6), 0.0)
    return np.array([pd, dpd, ddpd, dddpd])


def _helix_numpy(traj, t):
    """The helix in numpy, the reference for its compiled kernel."""
    R, w, c = traj.radius, traj.rate, np.asarray(traj.centre, float)
    ct, st = np.cos(w * t), np.sin(w * t)
    pd = c + np.array([R * ct, R * st, traj.climb * t])
    dpd = np.array([-R * w * st, R * w * ct, traj.climb])
    ddpd = np.array([-R * w**2 * ct, -R * w**2 * st, 0.0])
    dddpd = np.array([R * w**3 * st, -R * w**3 * ct, 0.0])
    return np.array([pd, dpd, ddpd, dddpd])


NUMPY_REFERENCE = {"soft_start_paper": _soft_start_numpy, "soft_start_default": _soft_start_numpy,
                   "helix": _helix_numpy}


@pytest.mark.parametrize("name", NUMPY_REFERENCE)
def test_kernel_matches_the_numpy_reference(name):
    traj = TRAJS[name]
    for t in (0.0, 3.3, 12.5, 47.0):
        np.testing.assert_allclose(traj.sample(t), NUMPY_REFERENCE[name](traj, t), rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("name", TRAJS)
def test_the_call_is_the_sample(name):
    """Calling a trajectory gives its kernel's numbers, bit for bit (one implementation per trajectory)."""
    traj = TRAJS[name]
    for t in (0.0, 3.3, 12.5, 47.0):
        s = traj(t)
        assert np.array_equal(traj.sample(t), np.array([s.pd, s.dpd, s.ddpd, s.dddpd])), (name, t)


@pytest.mark.parametrize("name", TRAJS)
def test_speed_bound_bounds_the_sampled_speed(name):
    traj = TRAJS[name]
    t = np.linspace(0.0, 200.0, 40001)
    speed = np.array([np.linalg.norm(traj.sample(ti)[1]) for ti in t])
    bound = traj.speed_bound()
    assert speed.max() <= bound * (1 + 1e-12)
    # and it is not loose by more than the per-axis peaks not coinciding (≤ √3)
    assert speed.max() >= bound / np.sqrt(3.0) * (1 - 1e-3)


def test_lawnmower_lanes_and_spacing():
    lm = Lawnmower(length=20.0, spacing=4.0, period=40.0)
    # lane ends at t = T/2 + nT reach ±L/2; y advances by d per period
    np.testing.assert_allclose(lm.sample(20.0)[0, 0], 10.0, rtol=1e-12)
    np.testing.assert_allclose(lm.sample(60.0)[0, 0], -10.0, rtol=1e-12)
    np.testing.assert_allclose(lm.sample(80.0)[0, 1] - lm.sample(40.0)[0, 1], 4.0, rtol=1e-12)
    # mid-lane the cross-lane speed is zero
    assert abs(lm.sample(40.0)[1, 1]) < 1e-12

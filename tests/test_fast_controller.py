"""The compiled controller against the numpy reference, signal by signal."""

import dataclasses

import numpy as np
import pytest
from test_controller_identities import CONTROLLERS, STATES

from uuv_mujoco.paper.controller import ControlTerms, Controller
from uuv_mujoco.paper.fast import FastController

FIELDS = [f.name for f in dataclasses.fields(ControlTerms)]


def _fast(c: Controller) -> FastController:
    return FastController(c.M, c.gains, c.theta1_hat, c.theta2_hat, c.rho1, c.rho2, c.trajectory, dt=c.dt,
                          J_predict=c.J_predict)


FAST = {name: _fast(c) for name, c in CONTROLLERS.items()}


@pytest.mark.parametrize("name", CONTROLLERS)
@pytest.mark.parametrize("k", range(len(STATES)))
def test_every_signal_matches_the_reference(name, k):
    t, x = STATES[k]
    args = (t, x[0:3], x[3:7], x[7:10], x[10:13])
    ref, fast = CONTROLLERS[name].terms(*args), FAST[name].terms(*args)
    for field in FIELDS:
        a, b = np.asarray(getattr(ref, field), float), np.asarray(getattr(fast, field), float)
        # same formulas in another order of floating-point operations: agreement to a few ulp of
        # the largest entry; the scalar solves end at rounding level, which is inside that
        scale = max(float(np.max(np.abs(a))), 1e-300)
        err = float(np.max(np.abs(a - b)))
        assert err <= 1e-11 * scale, f"{name}, state {k}: {field} differs by {err:.3g} (scale {scale:.3g})"


def test_evaluate_is_deterministic_and_allocation_free_in_its_outputs():
    c = FAST["box_discrete"]
    t, x = STATES[3]
    s = c.trajectory(t)
    sample = np.array([s.pd, s.dpd, s.ddpd, s.dddpd])
    u1a, u2a = c.evaluate(t, sample, x[0:3], x[3:7], x[7:10], x[10:13])
    u2a = u2a.copy()
    u1b, u2b = c.evaluate(t, sample, x[0:3], x[3:7], x[7:10], x[10:13])
    assert u1a == u1b and np.array_equal(u2a, u2b)
    assert np.shares_memory(u2b, c.out)


def _vector_field_numpy(veh, x, u1, u2):
    """Eqs. (1), (4), (5) in numpy, written independently of the package's compiled terms (the
    package's own numpy vector field calls them): the reference of the test below."""
    q0, qv, v, w = x[3], x[4:7], x[7:10], x[10:13]
    S = np.array([[0.0, -qv[2], qv[1]], [qv[2], 0.0, -qv[0]], [-qv[1], qv[0], 0.0]])
    R = (q0 * q0 - qv @ qv) * np.eye(3) + 2.0 * np.outer(qv, qv) + 2.0 * q0 * S
    M, J = veh.M, veh.J
    hv = (veh.h[0::2] + veh.h[1::2] * np.abs(v)) * v
    gw = (veh.g[0::2] + veh.g[1::2] * np.abs(w)) * w
    dx = np.empty(13)
    dx[0:3] = R @ v
    dx[3] = -0.5 * (qv @ w)
    dx[4:7] = 0.5 * (np.cross(qv, w) + q0 * w)
    dx[7:10] = (-np.cross(w, M * v) - hv + np.array([u1, 0.0, 0.0])) / M
    dx[10:13] = (-np.cross(v, M * v) - np.cross(w, J * w) - gw + u2) / J
    return dx


def test_compiled_vector_field_equals_eqs_1_4_5():
    from test_controller_identities import VEH

    from uuv_mujoco.paper.dynamics import vector_field
    from uuv_mujoco.paper.fast import vector_field_kernel

    rng = np.random.default_rng(5)
    out = np.zeros(13)
    for _t, x in STATES:
        u1, u2 = rng.normal(0, 30), rng.normal(0, 5, 3)
        vector_field_kernel(x, u1, u2, VEH.M, VEH.J, VEH.h, VEH.g, out)
        ref = _vector_field_numpy(VEH, x, u1, u2)
        assert np.max(np.abs(out - ref)) <= 1e-13 * np.max(np.abs(ref)), (out, ref)
        # the package's numpy vector field calls the same compiled terms: the same numbers to the bit
        assert np.array_equal(vector_field(VEH, x, u1, u2), out)

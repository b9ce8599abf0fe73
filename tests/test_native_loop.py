"""The native closed loop gives the Python loop's rows bit for bit, and stops as it does.

Each case runs one scenario twice, ``loop="python"`` and ``loop="native"``, and compares every
logged array with ``np.array_equal`` (the first differing row and quantity are named), the
status, the message, the peaks and the reached time.
"""

from __future__ import annotations

import dataclasses
import math
import threading

import mujoco
import numba
import numpy as np
import pytest

from uuv_mujoco.closed_loop import run
from uuv_mujoco.laws.geometric import make_geometric
from uuv_mujoco.laws.nominal import nominal
from uuv_mujoco.paper.dynamics import State
from uuv_mujoco.paper.native_abi import LAW_SIGNATURE, signal_short_buffer
from uuv_mujoco.paper.trajectory import Helix, Lawnmower
from uuv_mujoco.plant.model_file import load_vehicle
from uuv_mujoco.scenario import load_scenario


@pytest.fixture(scope="module")
def base():
    return load_scenario("default").replace(duration=6.0)


def _same(a, b):
    for name in ("t", "x", "u1", "u2", "pd"):
        A, B = getattr(a, name), getattr(b, name)
        assert A.shape == B.shape, f"{name}: {A.shape} (python) vs {B.shape} (native)"
        if not np.array_equal(A, B):
            d = np.argwhere(~((A == B) | (np.isnan(A) & np.isnan(B))))
            if len(d):
                i = tuple(d[0])
                raise AssertionError(f"{name}{list(i)} at row {i[0]} (t = {a.t[i[0]]:.6g} s): python {A[i]!r}, "
                                     f"native {B[i]!r}")
    assert a.status == b.status, (a.status, b.status)
    assert a.message == b.message, (a.message, b.message)
    assert a.reached_s == b.reached_s
    assert vars(a.peaks) == vars(b.peaks)
    assert a.controller == b.controller


def _both(sc, **kw):
    return run(sc, loop="python", **kw), run(sc, loop="native", **kw)


def test_default_is_identical(base):
    a, b = _both(base)
    assert a.completed and len(a.t) == 601
    _same(a, b)
    assert a.mon.keys() == b.mon.keys()
    for k, v in a.mon.items():
        if isinstance(v, np.ndarray):
            assert np.array_equal(v, b.mon[k]), k


@pytest.mark.parametrize("case", ["noise", "limits", "log_every", "substeps", "helix", "lawnmower", "fluid_current",
                                  "euler"])
def test_variants_are_identical(base, case):
    plant = base.plant
    sc = {
        "noise": lambda: base.replace(sensor_noise=(0.01, 0.005, 0.002), seed=7),
        "limits": lambda: base.replace(limits=((-50.0, -3.0, -3.0, -3.0), (50.0, 3.0, 3.0, 3.0))),
        "log_every": lambda: base.replace(log_period=0.07),
        "substeps": lambda: base.replace(plant=dataclasses.replace(plant, timestep=0.002, control_period=0.01)),
        "helix": lambda: base.replace(trajectory=Helix()),
        "lawnmower": lambda: base.replace(trajectory=Lawnmower()),
        "fluid_current": lambda: base.replace(plant=dataclasses.replace(plant, variant="fluid",
                                                                        current=(0.1, -0.05, 0.0))),
        "euler": lambda: base.replace(plant=dataclasses.replace(plant, integrator="Euler", timestep=0.005)),
    }[case]()
    a, b = _both(sc)
    _same(a, b)
    if case == "limits":
        assert any(a.peaks.saturated)
    if case == "noise":
        clean = run(base, loop="native")
        assert not np.array_equal(clean.x, b.x)  # the noise did act


@pytest.mark.parametrize("law", ["nominal", "geometric"])
def test_other_compiled_laws_are_identical(base, law):
    veh = load_vehicle(base.vehicle)
    make = {"nominal": lambda: nominal(base.make_controller(veh)), "geometric": lambda: make_geometric(veh, base)}[law]
    a = run(base, loop="python", controller=make())
    b = run(base, loop="native", controller=make())
    _same(a, b)


def test_geometric_mode_is_written_back(base):
    veh = load_vehicle(base.vehicle)
    ca, cb = make_geometric(veh, base), make_geometric(veh, base)
    run(base, loop="python", controller=ca)
    run(base, loop="native", controller=cb)
    assert ca.steering == cb.steering
    assert np.array_equal(ca.out, cb.out)


def test_a_step_fault_stops_both_alike(base):
    """A huge initial spin: MuJoCo warns of a bad acceleration in the first step (and resets)."""
    sc = base.replace(initial=State(np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3), np.array([0, 0, 9e6])))
    a, b = _both(sc)
    assert a.status == "diverged" and "MuJoCo warned mjWARN_BADQACC" in a.message, a.message
    assert "Nan, Inf or huge value" in b.message  # MuJoCo's own words reached the plant from the native loop
    _same(a, b)


def test_an_explosion_stops_both_alike(base):
    sc = base.replace(initial=State(np.zeros(3), np.array([1.0, 0, 0, 0]), np.array([5e3, 0, 0]), np.zeros(3)),
                      gains=dataclasses.replace(base.gains, kr=1e12))
    a, b = _both(sc)
    assert a.status == "diverged" and "the state exploded" in a.message, a.message
    _same(a, b)


# A user's compiled law in the C convention of uuv_mujoco.paper.native_abi: a PD law on p_d that
# gives up (NaN) after t = 2 s, and the same law in Python.
@numba.cfunc(LAW_SIGNATURE, nopython=True)
def _pd_native(t, ref, x, buf, n_buffer, u):
    if n_buffer < 2:  # the convention: check the buffer's length before touching it
        signal_short_buffer(numba.carray(u, (4,)), 2)
        return
    r = numba.carray(ref, (4, 3))
    xs = numba.carray(x, (13,))
    k = numba.carray(buf, (2,))
    u[0] = k[0] * (r[0, 0] - xs[0]) - k[1] * xs[7]
    u[1] = 0.0
    u[2] = 0.0
    u[3] = 0.0
    if t > 2.0:
        u[3] = math.nan


class _PD:
    name = "PD (test)"

    def __init__(self, compiled: bool):
        self.compiled = compiled

    def evaluate(self, t, ref, p, q, v, w):
        u2 = np.zeros(3)
        if t > 2.0:
            u2[2] = math.nan
        return 40.0 * (ref[0, 0] - p[0]) - 60.0 * v[0], u2

    def native(self):
        return (_pd_native, np.array([40.0, 60.0]), None) if self.compiled else None


def test_a_users_compiled_law_runs_natively_and_stops_on_a_nonfinite_input(base):
    a = run(base, loop="python", controller=_PD(False))
    b = run(base, loop="native", controller=_PD(True))
    assert a.status == "diverged" and "not finite at t = 2.01 s" in a.message, a.message
    _same(a, b)
    assert b.controller == "PD (test)" and not b.paper_law


def test_chunking_for_progress_and_sink_changes_nothing(base):
    class Sink:
        def __init__(self):
            self.n = 0

        def rows(self, t, x, u1, u2, pd):
            self.n += len(t)

    seen = []
    s1, s2 = Sink(), Sink()
    a = run(base, loop="python", sink=s1, block_s=0.5, progress=seen.append)
    b = run(base, loop="native", sink=s2, block_s=0.5, progress=seen.append)
    _same(a, b)
    assert s1.n == s2.n == len(a.t)
    assert len(seen) > 50


def test_auto_uses_python_for_a_python_controller(base):
    class Hold:
        def evaluate(self, t, ref, p, q, v, w):
            return 1.0, np.zeros(3)

    res = run(base, controller=Hold())
    assert res.completed
    with pytest.raises(ValueError, match="no compiled form"):
        run(base, controller=Hold(), loop="native")
    with pytest.raises(ValueError, match="loop must be"):
        run(base, loop="fast")


def test_a_replaced_callback_is_refused_by_the_native_loop(base):
    """Another library's callback set between two updates (here: from the progress hook)."""
    replaced = []

    def progress(t):
        if t > 1.0 and not replaced:
            mujoco.set_mjcb_passive(lambda m, d: None)
            replaced.append(t)

    try:
        res = run(base, loop="native", progress=progress)
    finally:
        mujoco.set_mjcb_passive(None)
    assert res.status == "diverged"
    assert "passive callback was replaced" in res.message
    # the progress call comes after update k's step: the next update's step is refused, unstepped
    assert replaced and res.t[-1] <= replaced[0] + 2 * base.plant.control_period + 1e-12, (replaced, res.t[-1])
    assert res.t[-1] < base.duration


def test_runs_on_threads_give_the_serial_rows(base):
    serial = [run(base.replace(seed=s, sensor_noise=(0.01, 0.0, 0.0)), loop="native") for s in range(4)]
    out = [None] * 4

    def work(i):
        out[i] = run(base.replace(seed=i, sensor_noise=(0.01, 0.0, 0.0)), loop="native")

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    for a, b in zip(serial, out):
        _same(a, b)

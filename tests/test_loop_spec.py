"""One loop spec and one run log: the rules the Python loop, the native driver, the env and
ControllerPolicy share (uuv_mujoco.loop), and the run summary's typed sections (results.py)."""

import dataclasses
import inspect

import numpy as np
import pytest

import uuv_mujoco as um
from uuv_mujoco import closed_loop, results
from uuv_mujoco.control import ControllerError
from uuv_mujoco.envs import ControllerPolicy, TrackingEnv
from uuv_mujoco.loop import LoopSpec, Peaks, RunLog, explosion
from uuv_mujoco.monitors import NOT_APPLICABLE
from uuv_mujoco.plant import native_loop as nl
from uuv_mujoco.plant.frames import EXPLODED_SPEED_MPS


def test_t_k_is_k_periods_and_the_duration_at_the_last_update():
    sc = um.load_scenario("default").replace(duration=0.3)
    spec = LoopSpec.of(sc)
    assert spec.n == 30 and spec.every == sc.plant.steps_per_control
    assert spec.t_k(0) == 0.0 and spec.t_k(7) == 7 * sc.plant.control_period
    assert spec.t_k(spec.n) == sc.duration


def test_the_packed_spec_holds_the_specs_numbers_where_the_compiled_loop_reads_them():
    lim = ((-5.0, -1.0, -2.0, -3.0), (60.0, 1.0, 2.0, 3.0))
    sc = um.load_scenario("default").replace(duration=2.0, sensor_noise=(0.01, 0.02, 0.03), limits=lim)
    si, sf = LoopSpec.of(sc).packed(traj_kind=2)
    assert si.dtype == np.int64 and sf.dtype == np.float64
    assert (si[nl.S_N], si[nl.S_EVERY], si[nl.S_LOG_EVERY], si[nl.S_TRAJ_KIND], si[nl.S_LIMITED]) == (
        200, sc.plant.steps_per_control, sc.log_every, 2, 1)
    assert (sf[nl.F_PERIOD], sf[nl.F_DURATION]) == (sc.plant.control_period, 2.0)
    assert list(sf[nl.F_LO:nl.F_LO + 4]) == list(lim[0]) and list(sf[nl.F_HI:nl.F_HI + 4]) == list(lim[1])
    assert list(sf[nl.F_NOISE:nl.F_NOISE + 9]) == [0.01] * 3 + [0.02] * 3 + [0.03] * 3
    si, sf = LoopSpec.of(sc.replace(limits=None)).packed(0)
    assert si[nl.S_LIMITED] == 0 and np.all(np.isinf(sf[nl.F_LO:nl.F_HI + 4]))


def test_the_compiled_loop_takes_a_handful_of_arguments():
    assert len(inspect.signature(nl.loop_chunk.py_func).parameters) <= 11


def test_peaks_pack_and_unpack_as_the_compiled_loop_keeps_them():
    p = Peaks(((-1.0,) * 4, (1.0,) * 4))
    for u1, u2 in ((0.5, (2.0, 0.0, -0.1)), (-3.0, (0.0, 0.2, 0.0))):
        p.add(u1, u2)
    q = Peaks(((-1.0,) * 4, (1.0,) * 4))
    q.unpack(p.packed())
    assert (q.u1_max_abs, q.u1_min, q.u2_max_abs, q.n, q.saturated) == (3.0, -3.0, 2.0, 2, [1, 1, 0, 0])
    fresh = Peaks().packed()
    assert fresh[nl.P_U1_MIN] == np.inf and not np.any(np.delete(fresh, nl.P_U1_MIN))


def test_the_log_hands_rows_over_in_blocks_and_the_rest_at_the_end():
    class Sink:
        def __init__(self):
            self.blocks = []

        def rows(self, t, x, u1, u2, pd):
            self.blocks.append(t.copy())

    sc = um.load_scenario("default").replace(duration=1.0)
    sink = Sink()
    log = RunLog(LoopSpec.of(sc), sc.log_period, sink, block_s=3 * sc.log_period)
    for k in range(7):
        log.full(k * 0.01, np.zeros(13), np.zeros(3), 1.0, np.ones(3))
        if log.due:
            log.hand_over()
    log.hand_over()
    assert [len(b) for b in sink.blocks] == [3, 3, 1]
    assert np.array_equal(np.concatenate(sink.blocks), log.columns()[0])


def test_an_explosion_reads_the_same_in_a_run_and_in_the_env():
    x = np.zeros(13)
    x[3] = 1.0
    x[8] = -2.5 * EXPLODED_SPEED_MPS
    assert explosion(3, x) == f"|v| beyond {EXPLODED_SPEED_MPS:g} m/s (max |v| = {2.5 * EXPLODED_SPEED_MPS:.3g})"
    env = TrackingEnv("default", action_mode="raw")
    try:
        env.reset()
        for _ in range(5):
            *_, term, _, info = env.step([0.0, 1e9, 1e9, 1e9])
            if term:
                break
    finally:
        env.close()
    assert info["termination"].startswith("exploded at t = 0.01 s: |ω| beyond"), info
    assert "(max |ω| = " in info["termination"]


class _TwoTorques:
    def evaluate(self, t, ref, p, q, v, w):
        return 1.0, np.zeros(2)


def test_controller_policy_checks_an_answer_as_run_does():
    sc = um.load_scenario("default").replace(duration=0.2)
    with pytest.raises(ControllerError) as in_run:
        um.run(sc, controller=_TwoTorques())
    env = TrackingEnv(sc, action_mode="raw")
    try:
        env.reset()
        with pytest.raises(ControllerError) as in_env:
            ControllerPolicy(env, _TwoTorques())()
    finally:
        env.close()
    assert str(in_env.value) == str(in_run.value), (str(in_env.value), str(in_run.value))


def test_the_summary_is_its_typed_sections_flattened():
    sc = um.load_scenario("default").replace(duration=1.0)
    res = um.run(sc)
    sec = res.sections()
    assert isinstance(sec.theorem1, results.Theorem1Verdict) and sec.theorem1.theorem1 == "applicable"
    s = res.summary()
    assert tuple(s) == results.SUMMARY_KEYS
    for part in (sec.run, sec.tracking, sec.inputs, sec.theorem1, sec.timing):
        for f in dataclasses.fields(part):
            assert s[f.name] == getattr(part, f.name), f.name
    assert closed_loop.RunResult is results.RunResult is um.RunResult


def test_a_controller_other_than_the_papers_law_has_no_theorem_section():
    from uuv_mujoco.laws.nominal import make_nominal
    from uuv_mujoco.plant.model_file import load_vehicle

    sc = um.load_scenario("default").replace(duration=1.0)
    res = um.run(sc, controller=make_nominal(load_vehicle(sc.vehicle), sc))
    assert res.sections().theorem1 is None
    s = res.summary()
    assert s["theorem1"] == NOT_APPLICABLE
    assert all(s[f.name] is None for f in dataclasses.fields(results.Theorem1Verdict) if f.name != "theorem1")

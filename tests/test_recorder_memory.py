"""The recorder keeps no memory of its own across recorded runs in one process.

Two checks: a deterministic one (nothing of a finished recording survives it: weak references
to the recording, rerun's stream and its sinks die, and one recording worker serves every run
made one after another), and resident memory (RSS): the growth per run is at most rerun's bare
share (a RecordingStream with the same sinks, blueprint and columns on one long-lived thread,
measured the same way in the same process) plus a margin, and within the issue's budget. The
measurement is benchmarks/bench_recorder_memory.py's."""

from __future__ import annotations

import gc
import importlib.util
import os
import weakref
from pathlib import Path

import numpy as np
import pytest

#: recordings of each kind: enough to average the allocator's steps out, few enough to take
#: about five seconds
RUNS = 12
#: MB a run the recorder may keep beyond rerun's bare share. Measured (12 runs, default, 5 s):
#: ours 0.38 MB, rerun's bare share 0.30-0.32 MB (the gap: the entities ours logs beyond the bare
#: stream's, the arrows, the paths, the properties), repeat to repeat within 0.02 MB. A recorder
#: keeping 0.22 MB a run (the deliberate leak an earlier, looser margin let through) exceeds it.
OURS_MARGIN_MB = 0.15


def _bench():
    path = Path(__file__).parent.parent / "benchmarks" / "bench_recorder_memory.py"
    spec = importlib.util.spec_from_file_location("bench_recorder_memory", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def five_seconds():
    from uuv_mujoco.closed_loop import run
    from uuv_mujoco.scenario import load_scenario

    return run(load_scenario("default").replace(duration=5.0))


def test_nothing_of_a_finished_recording_survives_it_and_one_worker_serves_them_all(tmp_path, five_seconds):
    """Three recordings one after another: once each finish has returned, weak references to the
    recording, its rerun stream and its two sinks are dead, and all three ran on the same worker,
    which holds none of them."""
    from uuv_mujoco_viz import recording

    res = five_seconds
    sc = res.scenario
    kept, workers = [], []
    for i in range(3):
        rec = recording.RunRecorder(tmp_path / f"r{i}.rrd", sc, "mujoco", (1.0, 0.5, 0.5), np.zeros((2, 3)))
        tasks = rec._thread
        rec._thread.submit(lambda: None).result(timeout=60)  # opened: its stream and sinks exist
        kept += [weakref.ref(o) for o in (tasks, tasks._rec, tasks._inc, tasks._full)]
        workers.append(tasks.worker)
        rec.rows(res.t, res.x, res.u1, res.u2, res.pd)
        assert rec.finish(res) == tmp_path / f"r{i}.rrd"
        del rec, tasks
    gc.collect()
    alive = [r() for r in kept if r() is not None]
    assert not alive, f"{len(alive)} of {len(kept)} objects of finished recordings survive: {alive}"
    assert workers[0] is workers[1] is workers[2] and workers[0].thread.is_alive()
    assert not workers[0].recordings


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="RSS from /proc (Linux)")
def test_the_recorder_keeps_no_more_memory_per_run_than_rerun_itself(tmp_path, five_seconds):
    bench = _bench()
    mine = bench.growth_per_run(bench.ours(five_seconds, tmp_path), RUNS)
    alone = bench.bare(five_seconds)
    rerun_share = bench.growth_per_run(alone, RUNS)
    alone.stop()
    assert mine <= rerun_share + OURS_MARGIN_MB, (mine, rerun_share)
    assert mine * bench.TARGET_RUNS <= bench.TARGET_MB, (mine, rerun_share)

"""The recorder keeps no memory of its own: over recorded runs in one process, the growth of
resident memory per run is at most rerun's own (a bare RecordingStream with the same sinks,
blueprint and columns, on a new thread: measured the same way, in the same process) plus a small
margin. The measurement is benchmarks/bench_recorder_memory.py's."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="RSS from /proc (Linux)")

#: recordings of each kind: enough to average the allocator's steps out (a few MB each), few
#: enough to take about ten seconds
RUNS = 12
#: MB a run the recorder may keep beyond rerun's bare share: its Python objects (a recorder, a
#: thread, a few arrays) are freed; 0.25 MB is above the run-to-run noise measured (±0.15 MB)
#: and well below what a kept recorder costs (each holds the run's rows and rerun's sinks)
OURS_MARGIN_MB = 0.25


def _bench():
    path = Path(__file__).parent.parent / "benchmarks" / "bench_recorder_memory.py"
    spec = importlib.util.spec_from_file_location("bench_recorder_memory", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_recorder_keeps_no_more_memory_per_run_than_rerun_itself(tmp_path):
    from uuv_mujoco.closed_loop import run
    from uuv_mujoco.scenario import load_scenario

    bench = _bench()
    res = run(load_scenario("default").replace(duration=5.0))
    mine = bench.growth_per_run(bench.ours(res, tmp_path), RUNS)
    rerun_share = bench.growth_per_run(bench.bare(res), RUNS)
    assert mine <= rerun_share + OURS_MARGIN_MB, (mine, rerun_share)


def test_a_finished_recorder_lets_rerun_s_stream_and_sinks_go(tmp_path, monkeypatch):
    """What is ours to release: once finish returns, nothing of the package holds the run's
    rerun stream, its two sinks or the recorder's thread (weak references die)."""
    import gc
    import weakref

    import numpy as np
    from uuv_mujoco_viz import recording

    from uuv_mujoco.closed_loop import run
    from uuv_mujoco.scenario import load_scenario

    seen = []
    release = recording._Thread._release

    def watched(self):
        seen.extend(weakref.ref(o) for o in (self._rec, self._full, self._thread) if o is not None)
        release(self)

    monkeypatch.setattr(recording._Thread, "_release", watched)
    sc = load_scenario("default").replace(duration=1.0)
    res = run(sc)
    rec = recording.RunRecorder(tmp_path / "r.rrd", sc, "mujoco", (1.0, 0.5, 0.5), np.zeros((2, 3)))
    rec.rows(res.t, res.x, res.u1, res.u2, res.pd)
    rec.finish(res)
    thread = seen[-1]()
    if thread is not None:
        thread.join(5.0)
    del thread
    gc.collect()
    assert len(seen) == 3 and all(r() is None for r in seen), [r() for r in seen]

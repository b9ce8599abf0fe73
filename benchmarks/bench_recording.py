"""Recording overhead: the `default` run with its .rrd recording against the same run without.

Both in one process, alternating, after a warm-up run of each (callback build, compiles, and
rerun's import by the first recording thread). The recorded run's time runs from creating the
recorder to ``finish`` returning with ``run.rrd`` written, fsynced and renamed. Printed for
each case:

- best of the repeats of each (the estimate least hurt by this machine's noise: single runs
  vary by ±10 %), which the target is checked on;
- the median over the repeats of (recorded − bare) of neighbouring runs;
- the time the run itself spent in the recorder's calls, and of it: creating the recorder,
  ``rows()`` per logged row (copying the rows and handing them to the recording thread) and
  ``finish`` (waiting while the thread sends the last rows and the monitors, writes the whole
  stream with rerun's footer and renames the file).

The scenario runs at its own duration and at 10× it, which separates the fixed cost of a
recording from the per-row cost. The issue's target, checked on these: recording adds at most
10 % to a run's wall time.

Last, for information, the whole command: ``uuv-mujoco run default`` against ``uuv-mujoco
run default --no-record`` (imports, plant, run, figures, summary; best of ``--cli-repeats``
each; 0 skips it). The recorded command also imports rerun (about 0.5 s of CPU, in the
recording thread, beside the run); how much of that shows in the wall time depends on how
well the machine's two cores run two threads at once.

    python benchmarks/bench_recording.py [--repeats N] [--scenario NAME] [--cli-repeats N]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from uuv_mujoco_viz.recording import RunRecorder

from uuv_mujoco.closed_loop import run
from uuv_mujoco.plant.model_file import hull_semi_axes
from uuv_mujoco.scenario import load_scenario

TARGET = 0.10


class _Timed(RunRecorder):
    """The recorder, with the wall time spent inside its calls added up: ``opening`` (creating
    it), ``in_rows`` (all its :meth:`rows` calls, ``n_rows`` rows), ``closing`` (``finish``)."""

    opening = in_rows = closing = 0.0
    n_rows = 0

    def __init__(self, *a, **k):
        t0 = time.perf_counter()
        super().__init__(*a, **k)
        self.opening = time.perf_counter() - t0

    def rows(self, t, *a):
        t0 = time.perf_counter()
        super().rows(t, *a)
        self.in_rows += time.perf_counter() - t0
        self.n_rows += len(t)

    def finish(self, result):
        t0 = time.perf_counter()
        out = super().finish(result)
        self.closing = time.perf_counter() - t0
        return out

    @property
    def inside(self) -> float:
        return self.opening + self.in_rows + self.closing


def _measure(sc, repeats, tmp):
    hull = hull_semi_axes(sc.vehicle)
    desired = np.array([sc.trajectory.sample(t)[0] for t in np.linspace(0, sc.duration, 2001)])
    bare, recorded, parts = [], [], []
    for k in range(repeats):
        t0 = time.perf_counter()
        run(sc)
        bare.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        rec = _Timed(Path(tmp) / f"run{k}.rrd", sc, "mujoco", hull, desired)
        written = rec.finish(run(sc, sink=rec))
        recorded.append(time.perf_counter() - t0)
        parts.append((rec.inside, rec.opening, rec.in_rows / max(rec.n_rows, 1), rec.closing))
        assert written.name == f"run{k}.rrd" and written.exists()
    return np.array(bare), np.array(recorded), np.array(parts)


def _cli(repeats: int, scenario: str) -> tuple[float, float]:
    """Best wall time of the whole command with and without its recording."""
    exe = shutil.which("uuv-mujoco") or sys.executable
    cmd = [exe] if exe.endswith("uuv-mujoco") else [exe, "-m", "uuv_mujoco.cli"]
    walls: dict[bool, list[float]] = {True: [], False: []}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(repeats):
            for record in (False, True):
                extra = [] if record else ["--no-record"]
                t0 = time.perf_counter()
                subprocess.run([*cmd, "run", scenario, "--out", f"{tmp}/{k}{record}", *extra], check=True,
                               stdout=subprocess.DEVNULL)
                walls[record].append(time.perf_counter() - t0)
    return min(walls[False]), min(walls[True])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=25)
    ap.add_argument("--scenario", default="default")
    ap.add_argument("--cli-repeats", type=int, default=3)
    args = ap.parse_args(argv)
    base = load_scenario(args.scenario)
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        _measure(base.replace(duration=5.0), 2, tmp)  # warm: callback build, compiles, rerun's import
        for factor, repeats in ((1, args.repeats), (10, max(3, args.repeats // 5))):
            sc = base.replace(duration=base.duration * factor)
            bare, rec, parts = _measure(sc, repeats, tmp)
            inside, opening, per_row, closing = parts.T
            b, r = bare.min(), rec.min()
            over = r / b - 1.0
            ok &= over <= TARGET
            print(f"{sc.name}, {sc.duration:g} s simulated, {repeats} repeats: without recording {b:.3f} s, with "
                  f"the .rrd written and renamed {r:.3f} s (best of each): overhead {1e3 * (r - b):.1f} ms = "
                  f"{100 * over:.1f} % (target <= {100 * TARGET:.0f} %: {'met' if over <= TARGET else 'NOT met'}); "
                  f"median of neighbouring pairs {1e3 * np.median(rec - bare):+.1f} ms = "
                  f"{100 * np.median(rec / bare - 1):+.1f} %; in the recorder's calls "
                  f"{1e3 * inside.min():.1f} ms best, {1e3 * np.median(inside):.1f} ms median")
            print(f"    of which (best / median): opening {1e3 * opening.min():.1f} / "
                  f"{1e3 * np.median(opening):.1f} ms; "
                  f"rows() {1e6 * per_row.min():.2f} / {1e6 * np.median(per_row):.2f} us per logged row; "
                  f"finish {1e3 * closing.min():.1f} / {1e3 * np.median(closing):.1f} ms")
    if args.cli_repeats > 0:
        b, r = _cli(args.cli_repeats, args.scenario)
        print(f"for information, uuv-mujoco run {args.scenario} (the whole command, best of {args.cli_repeats}): "
              f"--no-record {b:.2f} s, recorded {r:.2f} s: {1e3 * (r - b):+.0f} ms = {100 * (r / b - 1):+.1f} % "
              "(with importing rerun, in the recording thread)")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())

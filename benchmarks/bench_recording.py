"""Recording overhead: the `default` run with its .rrd recording against the same run without.

Both in one process, alternating, after a warm-up run of each (callback build, compiles, and
the recording writer process, which the command line starts before it builds the plant). The
recorded run's time runs from creating the recorder to ``finish`` returning with ``run.rrd``
closed and renamed. Printed for each case:

- best of the repeats of each (the estimate least hurt by this machine's noise: single runs
  vary by ±10 %), which the target is checked on;
- the median over the repeats of (recorded − bare) of neighbouring runs;
- the time the run itself spent in the recorder's calls (handing rows to the writer, and
  waiting at ``finish`` for it to write the last of them and close the file).

The scenario runs at its own duration and at 10× it, which separates the fixed cost of a
recording from the per-row cost. The issue's target, checked on these: recording adds at most
10 % to a run's wall time.

Last, for information, the whole command: ``uuv-mujoco run default`` against ``uuv-mujoco
run default --no-record`` (imports, plant, run, figures, summary; best of ``--cli-repeats``
each; 0 skips it). The recorded command also starts the writer process, whose imports (rerun,
about 0.7 s of CPU) run beside the command's own; how much of that shows in the wall time
depends on how well the machine's two cores run two processes at once.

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
    """The recorder, with the wall time spent inside its calls added up in ``inside``."""

    inside = 0.0

    def __init__(self, *a, **k):
        t0 = time.perf_counter()
        super().__init__(*a, **k)
        self.inside = time.perf_counter() - t0

    def rows(self, *a):
        t0 = time.perf_counter()
        super().rows(*a)
        self.inside += time.perf_counter() - t0

    def finish(self, result):
        t0 = time.perf_counter()
        out = super().finish(result)
        self.inside += time.perf_counter() - t0
        return out


def _measure(sc, repeats, tmp):
    hull = hull_semi_axes(sc.vehicle)
    desired = np.array([sc.trajectory.sample(t)[0] for t in np.linspace(0, sc.duration, 2001)])
    bare, recorded, inside = [], [], []
    for k in range(repeats):
        t0 = time.perf_counter()
        run(sc)
        bare.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        rec = _Timed(Path(tmp) / f"run{k}.rrd", sc, "mujoco", hull, desired)
        written = rec.finish(run(sc, sink=rec))
        recorded.append(time.perf_counter() - t0)
        inside.append(rec.inside)
        assert written.name == f"run{k}.rrd" and written.exists()
    return np.array(bare), np.array(recorded), np.array(inside)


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
        _measure(base.replace(duration=5.0), 2, tmp)  # warm: callback build, compiles, the writer process
        for factor, repeats in ((1, args.repeats), (10, max(3, args.repeats // 5))):
            sc = base.replace(duration=base.duration * factor)
            bare, rec, inside = _measure(sc, repeats, tmp)
            b, r = bare.min(), rec.min()
            over = r / b - 1.0
            ok &= over <= TARGET
            print(f"{sc.name}, {sc.duration:g} s simulated, {repeats} repeats: without recording {b:.3f} s, with "
                  f"the .rrd written and renamed {r:.3f} s (best of each): overhead {1e3 * (r - b):.1f} ms = "
                  f"{100 * over:.1f} % (target <= {100 * TARGET:.0f} %: {'met' if over <= TARGET else 'NOT met'}); "
                  f"median of neighbouring pairs {1e3 * np.median(rec - bare):+.1f} ms = "
                  f"{100 * np.median(rec / bare - 1):+.1f} %; in the recorder's calls "
                  f"{1e3 * inside.min():.1f} ms best, {1e3 * np.median(inside):.1f} ms median")
    if args.cli_repeats > 0:
        b, r = _cli(args.cli_repeats, args.scenario)
        print(f"for information, uuv-mujoco run {args.scenario} (the whole command, best of {args.cli_repeats}): "
              f"--no-record {b:.2f} s, recorded {r:.2f} s: {1e3 * (r - b):+.0f} ms = {100 * (r / b - 1):+.1f} % "
              "(with starting the writer process, which imports rerun)")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())

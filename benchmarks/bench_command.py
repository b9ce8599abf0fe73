"""The whole command against a bare interpreter (issue 12).

Measures the wall time of ``uuv-mujoco run default`` (with its recording and figures, into
its default output folder) and of a bare interpreter that only imports what the command
needs::

    python -c "import numpy, scipy.integrate, mujoco, numba, rerun, matplotlib.pyplot"

Warm: one throw-away run of each first (numba's on-disk cache, the OS file cache, matplotlib's
font cache). Then ``--pairs`` alternating pairs (command, bare), and prints the median of each
and the ratio of the medians. The target: ratio ≤ 1.3.

    python benchmarks/bench_command.py [--pairs 5] [--scenario default] [--cwd DIR]

The command runs in ``--cwd`` (default: a temporary folder, so its ``out/`` does not land in
the checkout): the ``uuv-mujoco`` entry point next to this script's interpreter (run this with
``.venv/bin/python``), or that interpreter calling ``uuv_mujoco.cli.main`` where there is none.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET = 1.3
BARE = "import numpy, scipy.integrate, mujoco, numba, rerun, matplotlib.pyplot"


def _timed(cmd: list[str], cwd: str) -> float:
    t0 = time.perf_counter()
    p = subprocess.run(cmd, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    dt = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed (exit {p.returncode}):\n{p.stderr}")
    return dt


def measure(pairs: int = 5, scenario: str = "default", cwd: str | None = None, echo=print) -> tuple[float, float]:
    """(median of the command, median of the bare interpreter), seconds, over ``pairs``
    alternating pairs after one throw-away run of each."""
    script = Path(sys.executable).with_name("uuv-mujoco")
    if script.is_file():  # the installed entry point, as a user runs it
        command = [str(script), "run", scenario]
    else:
        command = [sys.executable, "-c", "import sys; from uuv_mujoco.cli import main; sys.exit(main())",
                   "run", scenario]
    bare = [sys.executable, "-c", BARE]
    with tempfile.TemporaryDirectory(prefix="bench_command_") as tmp:
        where = cwd or tmp
        _timed(command, where)  # warm-up, thrown away
        _timed(bare, where)
        tc, tb = [], []
        for i in range(pairs):
            tc.append(_timed(command, where))
            tb.append(_timed(bare, where))
            if echo is not None:
                echo(f"  pair {i + 1}: command {tc[-1]:.3f} s, bare {tb[-1]:.3f} s, ratio {tc[-1] / tb[-1]:.2f}")
    return statistics.median(tc), statistics.median(tb)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--scenario", default="default")
    ap.add_argument("--cwd", default=None, help="working folder of the command (default: a temporary one)")
    args = ap.parse_args(argv)
    mc, mb = measure(args.pairs, args.scenario, args.cwd, echo=lambda s: print(s, flush=True))
    ratio = mc / mb
    print(f"uuv-mujoco run {args.scenario}: median {mc:.3f} s; bare interpreter: median {mb:.3f} s; "
          f"ratio {ratio:.2f} (target ≤ {TARGET}: {'met' if ratio <= TARGET else 'not met'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

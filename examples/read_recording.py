"""A run recorded to a rerun file, and the file read back as a table.

What it shows: ``um.run(sc, sink=recorder)`` with a ``RunRecorder`` writes the run into
``DIR/run.rrd`` as it goes (what ``uuv-mujoco run SCENARIO --out DIR`` does, without the
figures); ``recording_table(path)`` reads the file back as a ``pyarrow.Table`` with exactly the columns
of ``res.table()`` (``time_s``, ``position_m/x``, ``e_p_body_m/norm``, ``v_body_mps/x``,
``u1_N``, …); the recording's metadata (scenario, controller, gains) is the table's schema
metadata (as str: ``table_metadata(table)``).
The script checks that the table's last ``e_p_body_m/norm`` is the run's final position error
and that the table holds the run's rows. Run it with::

    python examples/read_recording.py                        # default, 60 s, into a temporary folder
    python examples/read_recording.py --duration 5 --out DIR  # shorter, kept in DIR

It exits 0 only if the recording was written and those checks hold.

``recording_table(path).to_pandas()`` gives a pandas DataFrame if pandas is installed (it is not
a dependency of uuv_mujoco, so this example sticks to pyarrow).
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import numpy as np
from uuv_mujoco_viz.recording import RunRecorder, recording_table

import uuv_mujoco as um
from uuv_mujoco.plant.model_file import hull_semi_axes  # not in the top-level um namespace
from uuv_mujoco.results import table_metadata


def record(sc, path: Path):
    """``um.run(sc)`` recorded into ``path`` (a .rrd file): the run's result."""
    grid = np.linspace(0.0, sc.duration, 2001)
    desired = np.array([sc.trajectory.sample(t)[0] for t in grid])  # p_d drawn as a static path
    law = sc.make_controller(um.load_vehicle(sc.vehicle))  # built once: recording and run name the same law
    recorder = RunRecorder(path, sc, sc.plant.kind, hull_semi_axes(sc.vehicle), desired, controller=law)
    try:
        res = um.run(sc, sink=recorder, controller=law)
    except BaseException:
        recorder.abort()  # what was recorded stays in the .partial.rrd file
        raise
    written = recorder.finish(res)  # adds Theorem 1's monitors, closes and renames the file
    return res, written


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the scenario's)")
    ap.add_argument("--scenario", default="default", help="a built-in scenario or a .toml file (default: default)")
    ap.add_argument("--out", default=None, help="folder for run.rrd (default: a temporary folder, removed after)")
    args = ap.parse_args(argv)

    sc = um.load_scenario(args.scenario)
    if args.duration is not None:
        sc = sc.replace(duration=args.duration)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out) if args.out else Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        res, path = record(sc, out / "run.rrd")
        table = recording_table(path)
        size = path.stat().st_size
    s = res.summary()
    print(f"{sc.name}: {s['status']}, {s['sim_time_s']:g} s; recording {path} ({size / 1e6:.2f} MB)"
          + ("" if args.out else ", in a temporary folder, now removed"))
    print(f"  {table.num_rows} rows × {table.num_columns} columns:")
    names = table.column_names
    for i in range(0, len(names), 6):
        print("    " + ", ".join(names[i:i + 6]))
    meta = table_metadata(table)
    print("  metadata: " + ", ".join(f"{k} = {meta[k]!r}" for k in ("scenario", "plant", "controller") if k in meta))
    shown = ["time_s", "position_m/x", "position_m/y", "position_m/z", "e_p_body_m/norm", "u1_N", "u2_Nm/z"]
    print("  first rows (pyarrow; .to_pandas() with pandas installed):")
    print("    " + "  ".join(f"{c:>15}" for c in shown))
    first = table.select(shown).slice(0, 5).to_pydict()
    for k in range(min(5, table.num_rows)):
        print("    " + "  ".join(f"{first[c][k]:>15.6g}" for c in shown))

    final_table = table.column("e_p_body_m/norm")[-1].as_py()
    final_run = s["final_position_error_m"]
    same = math.isclose(final_table, final_run, rel_tol=1e-12, abs_tol=1e-15)
    print(f"  final e_p_body_m/norm in the file: {final_table!r}; the run's final_position_error_m: {final_run!r}")
    # times are stored as whole nanoseconds, so they match res.t to ~1e-15 s, not bit for bit
    rows_ok = table.num_rows == len(res.t) and np.allclose(table.column("time_s").to_numpy(), res.t, rtol=0, atol=1e-9)
    in_run = res.table().column_names
    missing = [c for c in in_run if c not in names]
    subset = names == in_run
    print(f"  columns of res.table() that the recording does not hold: {missing or 'none'}")
    ok = same and rows_ok and subset and s["status"] == "completed"
    print(("OK: " if ok else "FAILED: ") + ("" if same else "NOT ") + "the file's final ‖e_p‖ is the run's (to 1e-12); "
          + ("" if rows_ok else "NOT ") + f"the file holds the run's {len(res.t)} rows at its times; "
          + ("" if subset else "NOT ") + "the file's columns are those of res.table(), in its order")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

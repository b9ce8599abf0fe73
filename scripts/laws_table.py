"""Markdown tables of a comparison study (README, "Which law to fly"), from its study.parquet:

    uuv-mujoco study laws --out out/study-laws
    python scripts/laws_table.py out/study-laws

By worst estimate mismatch and by current, with and without the vehicle's limits: completion
rate and tracking rate (``tracked``: within the settle band at the end and after settling), each
with its 95 % Wilson interval (:func:`uuv_mujoco.stats.wilson_interval`), median final ‖e_p‖ and
median max ‖e_p‖ after settling of the completed runs, median peak |u1| and |u2| (every run),
and the median fraction of updates with u2 saturated (limited runs).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from uuv_mujoco.stats import wilson_interval

MISMATCH = ((0.0, 0.25), (0.25, 0.5), (0.5, 1.0), (1.0, 2.0), (2.0, 4.0))
CURRENT = ((0.0, 0.1), (0.1, 0.2), (0.2, 0.35), (0.35, 0.5))


def _median(values, fmt):
    v = [x for x in values if x is not None]
    return fmt.format(float(np.median(v))) if v else "—"


def _rate(k: int, n: int) -> str:
    lo, hi = wilson_interval(k, n)
    return f"{100 * k / n:.0f} % [{100 * lo:.0f}-{100 * hi:.0f} %]"


def table(rows: list[dict], key: str, bins, label: str) -> str:
    laws = list(dict.fromkeys(r["controller"] for r in rows))
    limits = list(dict.fromkeys(r["limits"] for r in rows))
    out = [f"| {label} | law | limits | runs | completed | tracked | final ‖e_p‖ | max ‖e_p‖ after settling | "
           "peak \\|u1\\| | peak \\|u2\\| | u2 saturated |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for lo, hi in bins:
        for law in laws:
            for lim in limits:
                sel = [r for r in rows if r["controller"] == law and r["limits"] == lim and r[key] is not None
                       and lo <= r[key] < hi + (1e-12 if hi == bins[-1][1] else 0.0)]
                if not sel:
                    continue
                done = [r for r in sel if r["status"] == "completed"]
                out.append(
                    f"| {lo:g}-{hi:g} | {law} | {lim} | {len(sel)} | {_rate(len(done), len(sel))} | "
                    f"{_rate(sum(bool(r['tracked']) for r in sel), len(sel))} | "
                    f"{_median([r['final_position_error_m'] for r in done], '{:.3g} m')} | "
                    f"{_median([r['max_position_error_after_settling_m'] for r in done], '{:.3g} m')} | "
                    f"{_median([r['peak_u1_N'] for r in sel], '{:.3g} N')} | "
                    f"{_median([r['peak_u2_Nm'] for r in sel], '{:.3g} N m')} | "
                    f"{_median([r['saturation_u2'] for r in sel], '{:.0%}')} |")
    return "\n".join(out)


def main(folder: str) -> int:
    rows = pq.read_table(Path(folder) / "study.parquet").to_pylist()
    print(table(rows, "mismatch_max", MISMATCH, "worst mismatch"))
    print()
    print(table([r for r in rows if r["mismatch_max"] is not None and r["mismatch_max"] < 0.5], "current_mps",
                CURRENT, "current (m/s), mismatch < 0.5"))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "out/study-laws"))

"""A run's rows as named columns, and as a table (pyarrow; ``.to_pandas()`` for pandas).

Column names are those of the recording's entities (:mod:`uuv_mujoco_viz.recording`): the
time series ``/timeseries/<entity>`` with several scalars become ``<entity>/<series>``, one
with a single scalar is ``<entity>`` alone, in the order of :data:`SERIES` after ``time_s``.
The Theorem 1 columns (``lyapunov/…``, ``margins/…``) are there only for runs of the paper's
law. A recording reads back into the same columns, in the same order
(:func:`uuv_mujoco_viz.recording.recording_table`).

===========================  ======================  =========  ===========================
column                       paper symbol            unit       frame
===========================  ======================  =========  ===========================
``time_s``                   t                       s
``position_m/x…z``           p                       m          world
``position_m/x_desired…``    p_d                     m          world
``e_p_body_m/x…z``, ``norm``  e_p of (7), ‖e_p‖       m          body
``quaternion/w…z``           q (scalar first)        —          body → world
``v_body_mps/x…z``           v                       m/s        body
``w_body_radps/x…z``         ω                       rad/s      body
``u1_N``                     u1 (commanded)          N          body x
``u2_Nm/x…z``                u2 (commanded)          N m        body
``lyapunov/V``, ``bound``    V of (35), (42)'s bound  —
``margins/…``                monitor margins          N, N m, 1/s (see closed_loop)
===========================  ======================  =========  ===========================
"""

from __future__ import annotations

import numpy as np

from .paper.kinematics import to_body

__all__ = ["SERIES", "MONITOR_SERIES", "run_columns", "run_table", "columns_table", "table_metadata", "tracked"]

#: the recording's time-series entities and the names of their scalars, in the table's column order
SERIES = {
    "position_m": ("x", "y", "z", "x_desired", "y_desired", "z_desired"),
    "e_p_body_m": ("x", "y", "z", "norm"),
    "quaternion": ("w", "x", "y", "z"),
    "v_body_mps": ("x", "y", "z"),
    "w_body_radps": ("x", "y", "z"),
    "u1_N": ("u1",),
    "u2_Nm": ("x", "y", "z"),
    "lyapunov": ("V", "bound"),
    "margins": ("rho1_N", "rho2_Nm", "eq40_per_s", "bound"),
}
#: the entities of :data:`SERIES` that only a run of the paper's law has (Theorem 1's monitors)
MONITOR_SERIES = ("lyapunov", "margins")


def tracked(completed: bool, final_error_m: float | None, max_after_settling_m: float | None,
            settle_band_m: float) -> bool:
    """Whether a run tracked p_d: it **completed** (simulated its whole duration) and both its
    final ‖e_p‖ and its max ‖e_p‖ after settling are within the scenario's settle band (m).

    This is the verdict of the run summary's ``tracked``, the study table's ``tracked`` column
    and the counts the command line prints; ``status`` says only whether the closed loop could
    be integrated. A run that never settled (no settling time: its max after settling is None),
    ended outside the band, or stopped early did not track, whatever its error where it stopped.
    """
    return bool(completed and final_error_m is not None and max_after_settling_m is not None
                and final_error_m <= settle_band_m and max_after_settling_m <= settle_band_m)


def series_columns(entity: str, values: np.ndarray) -> dict[str, np.ndarray]:
    """``values`` (N, k) of a time-series entity as named columns."""
    names = SERIES[entity]
    values = np.asarray(values, float).reshape(len(values), -1)
    if values.shape[1] != len(names):
        raise ValueError(f"{entity} has {len(names)} series {names}, got {values.shape[1]} columns")
    if len(names) == 1:
        return {entity: values[:, 0]}
    return {f"{entity}/{n}": values[:, i] for i, n in enumerate(names)}


def state_series(t, x, u1, u2, pd) -> dict[str, np.ndarray]:
    """The values (N, k) of each entity of :data:`SERIES` but the monitors, from a run's rows
    (t (N,) s, x (N, 13), u1 (N,), u2 (N, 3), p_d (N, 3)): what the recorder logs and
    :func:`run_columns` names."""
    x = np.asarray(x, float)
    p, q, pd = x[:, 0:3], x[:, 3:7], np.asarray(pd, float)
    ep = to_body(q, p - pd)  # e_p of (7)
    return {"position_m": np.c_[p, pd], "e_p_body_m": np.c_[ep, np.linalg.norm(ep, axis=1)], "quaternion": q,
            "v_body_mps": x[:, 7:10], "w_body_radps": x[:, 10:13], "u1_N": np.asarray(u1, float),
            "u2_Nm": np.asarray(u2, float)}


def monitor_series(mon: dict) -> dict[str, np.ndarray]:
    """The values of the monitor entities (:data:`MONITOR_SERIES`) from a run's monitors."""
    return {"lyapunov": np.c_[mon["V"], mon["V_bound"]],
            "margins": np.c_[mon["margin_rho1"], mon["margin_rho2"], mon["margin_eq40"], mon["margin_bound"]]}


def run_columns(res) -> dict[str, np.ndarray]:
    """A :class:`~uuv_mujoco.closed_loop.RunResult`'s logged rows by column (module docstring)."""
    values = state_series(res.t, res.x, res.u1, res.u2, res.pd)
    if res.mon:
        values |= monitor_series(res.mon)
    cols = {"time_s": np.asarray(res.t, float)}
    for entity in SERIES:
        if entity in values:
            cols |= series_columns(entity, values[entity])
    return cols


def columns_table(cols: dict[str, np.ndarray], metadata: dict | None = None):
    """Named columns as a ``pyarrow.Table`` (float64 columns; ``metadata`` on the schema)."""
    import pyarrow as pa

    table = pa.table({k: pa.array(np.asarray(v, float)) for k, v in cols.items()})
    if metadata:
        table = table.replace_schema_metadata({k: str(v) for k, v in metadata.items()})
    return table


def table_metadata(table) -> dict[str, str]:
    """A table's schema metadata as ``str`` keys and values (pyarrow stores them as bytes):
    the scenario, plant, controller... of :func:`run_table` and of a recording's table."""
    return {k.decode(): v.decode() for k, v in (table.schema.metadata or {}).items()}


def run_table(res):
    """A run as a ``pyarrow.Table``: :func:`run_columns`, with the scenario, plant, controller
    and status in the schema's metadata."""
    meta = {"scenario": res.scenario.name, "plant": res.plant, "controller": res.controller,
            "status": res.status, "vehicle": res.vehicle.name}
    return columns_table(run_columns(res), meta)

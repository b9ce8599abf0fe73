"""The same guards everywhere: ``compare``'s duration goes through ``run``'s checks; an extreme
``[metrics] log_period`` is refused when the file is read; a row log is checked line by line,
key by key, before any row is computed; ``--dask`` without Dask, and a study of a paper-law base
under another law, are the user's matters: one line, exit 2, or a table, never "internal error".
"""

from __future__ import annotations

import contextlib
import io
import json
import sys

import pytest

from uuv_mujoco import study as study_module
from uuv_mujoco.cli import main
from uuv_mujoco.compare import compare
from uuv_mujoco.scenario import ScenarioError, builtin_scenarios, load_scenario
from uuv_mujoco.study import StudyError, load_study, run_study


def _cli(argv) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    return rc, out.getvalue(), err.getvalue()


def _one_line(rc: int, err: str, *words: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("uuv-mujoco: error: "), (rc, err)
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


# -- compare's duration: the checks of run's ----------------------------------------------------

@pytest.mark.parametrize("duration, words", [
    ("1e9", ["compare", "MuJoCo steps", "at most 1e+08"]),  # was a MemoryError: "internal error"
    ("0.001", ["compare", "timestep 0.01 s is longer than the duration 0.001 s"]),  # was 0 s simulated, exit 0
    ("0.015", ["compare", "not a whole number of timesteps"]),
    ("0", ["compare", "duration = 0.0"]),
    ("nan", ["compare", "duration = nan"]),
    ("inf", ["compare", "duration = inf"]),
])
def test_compare_refuses_the_durations_run_refuses(duration, words):
    rc, out, err = _cli(["compare", "--duration", duration, "--json"])
    _one_line(rc, err, *words)
    assert out == ""


def test_compare_simulates_exactly_its_duration():
    res = compare(duration=0.05)  # the scene's timestep, 10 ms: 5 steps
    assert res.timestep_s == 0.01 and res.duration_s == pytest.approx(0.05, rel=1e-12) and len(res.t) == 6


def test_compare_refuses_a_comparison_larger_than_memory(monkeypatch):
    import uuv_mujoco.scenario as scenario

    monkeypatch.setattr(scenario, "_memory_bytes", lambda: 1e6)  # a 1 MB machine: 1000 steps of 512 B fit
    with pytest.raises(ScenarioError, match=r"compare: .* steps .* more than half this machine's memory"):
        compare(duration=10.0)


# -- [metrics] log_period at its extremes ------------------------------------------------------

def _scenario_with(tmp_path, line: str):
    text = builtin_scenarios()["default"].read_text()
    assert "[metrics]" in text
    path = tmp_path / "s.toml"
    path.write_text(text.replace("[metrics]", f"[metrics]\n{line}", 1))
    return path


@pytest.mark.parametrize("value", ["1e300", "1.7e308", "1e9"])
def test_a_log_period_of_more_control_periods_than_a_run_may_take_is_refused_when_read(tmp_path, value):
    path = _scenario_with(tmp_path, f"log_period = {value}")
    with pytest.raises(ScenarioError, match=r"\[metrics\] log_period = .*at most 1e\+08 control periods") as err:
        load_scenario(path)
    assert str(path) in str(err.value)
    rc, _, err = _cli(["run", str(path), "--no-record", "--json", "--out", str(tmp_path / "o")])
    _one_line(rc, err, str(path), "log_period")  # was a numba TypingError: "internal error"


def test_a_log_period_set_through_replace_is_checked_too():
    with pytest.raises(ScenarioError, match="log_period = 1e"):
        load_scenario("default").replace(log_period=1e300)


# -- the row log, checked key by key before anything is computed -------------------------------

def _tiny(tmp_path, extra: str = "", runs: int = 2):
    path = tmp_path / "tiny.toml"
    path.write_text(f'name = "tiny"\nbase = "default"\nruns = {runs}\nseed = 1\nduration = 0.1\n{extra}')
    return path


@pytest.mark.parametrize("key, value, kind", [
    ("final_position_error_m", "abc", "a number or null"),
    ("status", 3, "a string"),
    ("bound_holds", "yes", "true or false or null"),
    ("draw", 0.5, "an integer"),
    ("peak_u2_Nm", True, "a number or null"),
    ("seed", None, "an integer"),
])
def test_a_malformed_value_in_the_row_log_is_named_before_any_row_is_computed(tmp_path, monkeypatch, key, value,
                                                                               kind):
    st = _tiny(tmp_path)
    out = tmp_path / "o"
    run_study(load_study(st), out, workers=1)
    log = out / "rows.jsonl"
    lines = log.read_text().splitlines()
    row = json.loads(lines[1])
    row[key] = value
    log.write_text("\n".join([lines[0], json.dumps(row), lines[2]]) + "\n")

    def never(*a, **k):
        raise AssertionError("a row was computed before the row log was checked")

    monkeypatch.setattr(study_module, "run_row", never)
    with pytest.raises(StudyError) as caught:
        run_study(load_study(_tiny(tmp_path, runs=3)), out, workers=1)  # one row to do: never started
    msg = str(caught.value)
    assert f"{log}, line 2" in msg and repr(key) in msg and kind in msg and "\n" not in msg, msg


# -- --dask without Dask; a paper-law base under another law ------------------------------------

def test_dask_without_the_extra_is_one_line_naming_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "dask", None)  # as if it were not installed
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    rc, _, err = _cli(["study", str(_tiny(tmp_path)), "--dask", "local", "--out", str(tmp_path / "o")])
    _one_line(rc, err, "--dask local", "pip install 'uuv-mujoco[study]'")
    assert not (tmp_path / "o").exists()  # refused before the folder was made


def test_a_paper_law_base_under_one_other_law_reports_its_table(tmp_path):
    st = _tiny(tmp_path, 'controllers = ["nominal"]\n')
    rc, out, err = _cli(["study", str(st), "--workers", "1", "--out", str(tmp_path / "o")])
    assert rc == 0, err  # was: a TypeError summing None assumptions_hold, after the outputs were written
    assert "Theorem 1 not applicable (nominal" in out, out
    rows = [json.loads(x) for x in (tmp_path / "o" / "rows.jsonl").read_text().splitlines()[1:]]
    assert {r["controller"] for r in rows} == {"nominal"} and all(r["assumptions_hold"] is None for r in rows)

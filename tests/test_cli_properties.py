"""The command line under random input: generated scenario and study files, valid and invalid,
extreme magnitudes included, run through the real command (``uuv_mujoco.cli.main``, in this
process, and a few through a fresh interpreter). The invariants:

- exit 0 only with ``status`` "completed", ``sim_time_s`` equal to the duration, and every
  promised output present and readable (strict JSON, the figures, the recording);
- exit 1 only for a run that did not complete (its summary says so) or an output that failed;
- otherwise exit 2 with one line ``uuv-mujoco: error: ...``; never 3 (an internal error) and never
  a traceback;
- no file written outside the output folder.

CI runs a bounded number of examples; the long form is
``UUV_MUJOCO_PROPERTY_EXAMPLES=500 bash scripts/test.sh tests/test_cli_properties.py``.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uuv_mujoco.cli import main
from uuv_mujoco.outputs import LOCK_NAME
from uuv_mujoco.scenario import builtin_scenarios

EXAMPLES = int(os.environ.get("UUV_MUJOCO_PROPERTY_EXAMPLES", "15"))
BASE = tomllib.loads(builtin_scenarios()["default"].read_text())

# numbers a user might write: ordinary ones, then the edges
ORDINARY = st.sampled_from([0.01, 0.02, 0.05, 0.1, 0.5, 1.0, 2.0, 5.0, 10.0, 50.0])
EXTREME = st.sampled_from([0.0, -1.0, 1e-320, 5e-324, 1e-300, 1e-12, 1e12, 1e300, 1.7e308, math.inf, -math.inf,
                           math.nan, 0.007, 0.015, 3.0001])
WRONG = st.sampled_from(["fast", True, [1.0], {"x": 1}, "", -3])
NUMBER = st.one_of(ORDINARY, ORDINARY, EXTREME)
VALUE = st.one_of(NUMBER, NUMBER, NUMBER, WRONG, st.lists(NUMBER, min_size=0, max_size=5))

# (table or None, key): the keys worth mutating
KEYS = [(None, "duration"), (None, "name"), (None, "vehicle"), ("plant", "timestep"), ("plant", "control_period"),
        ("plant", "kind"), ("plant", "current"), ("controller", "kr"), ("controller", "alpha"),
        ("controller", "delta1"), ("controller", "eps1"), ("controller", "sigma"), ("estimates", "fraction"),
        ("bounds", "lower"), ("bounds", "upper"), ("trajectory", "k"), ("trajectory", "amplitude"),
        ("trajectory", "tau"), ("initial", "position"), ("initial", "velocity"), ("metrics", "log_period"),
        ("metrics", "settle_band_m"), ("limits", "u1_N"), ("limits", "u2_Nm"), ("plant", "nonsense")]
NAMES = st.sampled_from(["ok", "../../escape", "/tmp/abs", "a b/c", "..", "", "x" * 300, "ünï"])


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def _toml(doc: dict) -> str:
    lines = [f"{k} = {_toml_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for table, body in doc.items():
        if isinstance(body, dict):
            lines.append(f"\n[{table}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in body.items()]
    return "\n".join(lines) + "\n"


@st.composite
def scenario_docs(draw):
    doc = json.loads(json.dumps(BASE))  # a deep copy
    doc["duration"] = draw(st.sampled_from([0.05, 0.1, 0.3, 1.0, 2.0]))  # short runs unless mutated
    for table, key in draw(st.lists(st.sampled_from(KEYS), max_size=4, unique=True)):
        value = draw(NAMES) if key == "name" else draw(VALUE)
        if table is None:
            doc[key] = value
        else:
            doc.setdefault(table, {})[key] = value
    if draw(st.booleans()):
        doc.setdefault("metrics", {})["log_period"] = draw(st.sampled_from([0.01, 0.03, 0.3, 5.0]))
    return doc


def _snapshot(root: Path, out: Path) -> set[str]:
    return {str(p) for p in root.rglob("*") if out not in p.parents and p != out}


def _run(argv, cwd: Path):
    stdout, stderr = io.StringIO(), io.StringIO()
    old = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
            rc = main(argv)
    finally:
        os.chdir(old)
    return rc, stdout.getvalue(), stderr.getvalue()


def _strict(text: str):
    return json.loads(text, parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}: {text[:300]}"))


def _check_run_outcome(rc: int, out: str, err: str, folder: Path, doc: dict, record: bool, cwd: Path) -> None:
    assert rc in (0, 1, 2), (rc, err)
    assert "Traceback" not in err and "internal error" not in err, err
    if rc == 2:
        lines = [line for line in err.splitlines() if line.strip()]
        assert len(lines) == 1 and lines[0].startswith("uuv-mujoco: error: "), err
        return
    s = _strict(out)
    summary = _strict((folder / "summary.json").read_text())
    assert summary["status"] == s["status"] and summary["scenario"] == s["scenario"]
    if rc == 0:
        assert s["status"] == "completed", s
        assert s["sim_time_s"] == float(doc["duration"]), (s["sim_time_s"], doc["duration"])
        for f in s["outputs"].get("figures", []):
            assert (cwd / f).is_file() and (cwd / f).stat().st_size > 0, f
        assert len(s["outputs"]["figures"]) >= 3, s["outputs"]
        if record:
            from uuv_mujoco_viz.recording import read_recording

            rec = read_recording(cwd / s["outputs"]["recording"])
            assert rec["complete"] and Path(s["outputs"]["recording"]).name == "run.rrd"
    else:  # 1: the run did not complete, or an output failed; said so
        assert s["status"] != "completed" or "recording_error" in s["outputs"] or "figures_error" in s["outputs"], s
        assert not (folder / "run.rrd").exists() or s["status"] == "completed"


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                         HealthCheck.function_scoped_fixture])
@given(doc=scenario_docs(), record=st.booleans(), use_out=st.booleans())
def test_run_under_random_scenario_files(tmp_path_factory, doc, record, use_out):
    root = tmp_path_factory.mktemp("prop")
    work = root / "work"
    work.mkdir()
    path = work / "scenario.toml"
    path.write_text(_toml(doc))
    folder = work / "chosen" if use_out else None
    argv = ["run", str(path), "--json"] + ([] if record else ["--no-record"]) + (["--out", str(folder)] if use_out
                                                                                  else [])
    before = _snapshot(root, work / "out")
    rc, out, err = _run(argv, work)
    if folder is None:  # the default folder is inside ./out, whatever the name says
        made = [p for p in (work / "out").iterdir()] if (work / "out").exists() else []
        assert len(made) <= 1, made
        folder = made[0] if made else work / "out" / "none"
        assert folder.resolve().parent == (work / "out").resolve(), folder
    after = _snapshot(root, folder)
    extra = sorted(after - before - {str(work / "out")})
    assert not extra, f"files outside the output folder: {extra}\n{err}"
    _check_run_outcome(rc, out, err, folder, doc, record, work)
    leftovers = [p.name for p in folder.iterdir()] if folder.exists() else []
    assert all(not n.endswith(".tmp") for n in leftovers), leftovers
    assert set(leftovers) <= {LOCK_NAME, "run.rrd", "run.partial.rrd", "summary.json", "trajectory.png",
                              "position_error.png", "inputs.png", "lyapunov.png"}, leftovers


@st.composite
def study_docs(draw):
    doc = {"name": draw(NAMES), "base": "default", "runs": draw(st.sampled_from([1, 2, 3])),
           "seed": draw(st.sampled_from([0, 1, 2**63 - 1, 2**63, -1])),
           "duration": draw(st.sampled_from([0.1, 0.2, 1e300, -1.0, 0.015])),
           "timestep": draw(st.sampled_from([0.01, 0.02, 1e-300, 0.0]))}
    draw_table = {}
    for key in draw(st.lists(st.sampled_from(["estimate_fraction", "current_mps", "initial_offset_m",
                                              "u1_limit_N", "noise_p_m", "bogus"]), max_size=3, unique=True)):
        draw_table[key] = draw(st.one_of(st.lists(NUMBER, min_size=2, max_size=2), WRONG))
    if draw_table:
        doc["draw"] = draw_table
    if draw(st.integers(0, 4)) == 0:
        doc["base"] = draw(WRONG)
    return doc


@settings(max_examples=max(4, EXAMPLES // 3), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=study_docs())
def test_study_under_random_study_files(tmp_path_factory, doc):
    root = tmp_path_factory.mktemp("sprop")
    work = root / "work"
    work.mkdir()
    path = work / "study.toml"
    path.write_text(_toml(doc))
    folder = work / "o"
    before = _snapshot(root, folder)
    rc, out, err = _run(["study", str(path), "--workers", "1", "--out", str(folder)], work)
    assert rc in (0, 2), (rc, err)
    assert "Traceback" not in err and "internal error" not in err, err
    if rc == 2:
        lines = [line for line in err.splitlines() if line.strip()]
        assert len(lines) == 1 and lines[0].startswith("uuv-mujoco: error: "), err
    else:
        import csv

        with open(folder / "study.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        assert len(rows) == doc["runs"], rows
        for line in (folder / "rows.jsonl").read_text().splitlines():
            _strict(line)
    extra = sorted(_snapshot(root, folder) - before)
    assert not extra, f"files outside the output folder: {extra}"


@pytest.mark.parametrize("edits, code", [
    ({"duration": 0.2}, 0),
    ({"duration": 1e300}, 2),
    ({"name": "../../x", "duration": 0.1}, 0),
    ({"controller": {"eps1": 1e-320}}, 2),
])
def test_the_real_command_in_a_fresh_interpreter(tmp_path, edits, code):
    doc = json.loads(json.dumps(BASE))
    for k, v in edits.items():
        if isinstance(v, dict):
            doc[k].update(v)
        else:
            doc[k] = v
    path = tmp_path / "s.toml"
    path.write_text(_toml(doc))
    proc = subprocess.run([sys.executable, "-m", "uuv_mujoco.cli", "run", str(path), "--json", "--no-record"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == code, proc.stderr
    assert "Traceback" not in proc.stderr
    if code == 0:
        s = _strict(proc.stdout)
        summary = (tmp_path / s["outputs"]["summary"]).resolve()
        assert s["sim_time_s"] == doc["duration"] and summary.is_relative_to((tmp_path / "out").resolve()), summary
    else:
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


#: user modules of every kind a scenario or study may name; each leaves a marker when imported
USER_CODE = {
    "factory": "class Law:\n    def __init__(self, vehicle, scenario, gain=1.0):\n        self.gain = gain\n"
               "    def evaluate(self, t, ref, p, q, v, w):\n        return 0.0, [0.0, 0.0, -self.gain * w[2]]\n",
    "instance": "class _L:\n    def evaluate(self, t, ref, p, q, v, w):\n        return 0.0, [0.0, 0.0, 0.0]\n"
                "Law = _L()\n",
    "factory_raises": "def Law(vehicle, scenario, **kw):\n    return len(3)\n",
    "class_not_a_factory": "class Law:\n    def __init__(self, gain):\n        pass\n"
                           "    def evaluate(self, t, ref, p, q, v, w):\n        return 0.0, [0.0, 0.0, 0.0]\n",
    "evaluate_raises": "class Law:\n    def __init__(self, vehicle, scenario, **kw):\n        pass\n"
                       "    def evaluate(self, t, ref, p, q, v, w):\n        raise LookupError('my bug')\n",
    "import_raises": "raise ImportError('this module cannot be imported')\n",
}
#: the kinds that run to completion when trusted
RUNS = {"factory", "instance"}


@st.composite
def code_cases(draw):
    kind = draw(st.sampled_from(sorted(USER_CODE)))
    module = draw(st.sampled_from(["my_laws", "control", "numpy_like", "law2"]))
    command = draw(st.sampled_from(["run", "view", "study_base", "study_controllers"]))
    params = draw(st.booleans()) and kind != "import_raises"
    invalid = draw(st.sampled_from([None, None, "no_trajectory", "bad_duration"]))
    return kind, module, command, params, invalid, draw(st.booleans())


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=code_cases())
def test_files_naming_code_run_it_only_when_trusted(tmp_path_factory, case):
    """A file that names Python code: refused with exit 2 and nothing imported unless trusted; an
    invalid one, or ``view`` without a display, imports nothing even when trusted; trusted and
    valid, it runs, and the code's own errors are exit 2 naming the file or the controller."""
    kind, module, command, params, invalid, trust = case
    work = tmp_path_factory.mktemp("code") / "work"
    work.mkdir()
    marker = work / "imported.marker"
    (work / f"{module}.py").write_text("from pathlib import Path\nPath(__file__).with_name('imported.marker')"
                                       ".write_text('x')\n" + USER_CODE[kind])
    ref = f"{module}:Law"
    doc = json.loads(json.dumps(BASE))
    doc["duration"] = 0.1
    if command != "study_controllers":
        for table in ("estimates", "bounds"):
            doc.pop(table)
        doc["controller"] = {"kind": "python", "object": ref}
        if params:
            doc["controller"]["params"] = {"gain": 2.0}
    if invalid == "no_trajectory":
        doc.pop("trajectory")
    elif invalid == "bad_duration":
        doc["duration"] = -1.0
    (work / "scenario.toml").write_text(_toml(doc))
    flag = ["--trust-code"] if trust else []
    if command == "run":
        argv = ["run", "scenario.toml", "--no-record", "--json", "--out", "o"] + flag
    elif command == "view":
        argv = ["view", "scenario.toml"] + flag
    else:
        study = {"name": "c", "base": "scenario.toml", "runs": 1, "seed": 1}
        if command == "study_controllers":
            study["controllers"] = ["paper", ref]
        (work / "study.toml").write_text(_toml(study))
        argv = ["study", "study.toml", "--workers", "1", "--out", "o"] + flag
    saved = {k: os.environ.pop(k) for k in ("DISPLAY", "WAYLAND_DISPLAY", "UUV_MUJOCO_TRACEBACK") if k in os.environ}
    try:
        rc, out, err = _run(argv, work)
    finally:
        os.environ.update(saved)
    assert rc in (0, 1, 2), (rc, err)
    assert "Traceback" not in err and "internal error" not in err, err
    if rc == 2:
        lines = [line for line in err.splitlines() if line.strip()]
        assert len(lines) == 1 and lines[0].startswith("uuv-mujoco: error: "), err
    if invalid is not None:
        assert rc == 2 and not marker.exists(), (rc, err)
        return
    if not trust:
        assert rc == 2 and f"names Python code '{ref}'" in err and "--trust-code" in err, err
        assert not marker.exists()
        return
    if command == "view":  # no display here: nothing runs, nothing is imported
        assert rc == 1 and "no display" in err and not marker.exists(), (rc, err)
        return
    assert marker.exists(), (rc, err)  # it ran, so it was imported
    given_params = params and command != "study_controllers"  # a study's controllers list has no params table
    if kind in RUNS and not (kind == "instance" and given_params):
        assert rc == 0, err
    else:
        assert rc == 2, (rc, out, err)
        where = "controllers" if command == "study_controllers" else "[controller] object"
        assert (f"{where} '{ref}'" in err or f"{where} = '{ref}'" in err
                or "raised at t = " in err), err


# -- generated cases for the hardened classes (issue 17): few examples, each fast ------------------

#: examples for each class below (each refused before anything is simulated, so a few seconds at most)
FEW = max(2, EXAMPLES // 5)


def _one_error_line(rc: int, err: str) -> str:
    assert rc == 2, (rc, err)
    assert "Traceback" not in err and "internal error" not in err, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("uuv-mujoco: error: "), err
    return lines[0]


@settings(max_examples=FEW, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                    HealthCheck.function_scoped_fixture])
@given(which=st.sampled_from(["run", "study"]), pick=st.integers(0, 99), precious=st.binary(min_size=0, max_size=64))
def test_a_link_at_an_output_name_is_refused_and_the_file_outside_kept(tmp_path_factory, which, pick, precious):
    """An output name (or the lock) planted as a symlink to a file outside the folder: exit 2,
    one line naming it; the file outside is unchanged and nothing is written in the folder."""
    from uuv_mujoco.outputs import RUN_OUTPUTS, STUDY_OUTPUTS

    root = tmp_path_factory.mktemp("links")
    names = [*(RUN_OUTPUTS if which == "run" else STUDY_OUTPUTS), LOCK_NAME]
    name = names[pick % len(names)]
    folder, outside = root / "o", root / "elsewhere.dat"
    folder.mkdir()
    outside.write_bytes(precious)
    (folder / name).symlink_to(outside)
    if which == "run":
        doc = json.loads(json.dumps(BASE))
        doc["duration"] = 0.1
        path = root / "scenario.toml"
        path.write_text(_toml(doc))
        argv = ["run", str(path), "--json", "--out", str(folder)]
    else:
        path = root / "tiny.toml"
        path.write_text('name = "tiny"\nbase = "default"\nruns = 1\nseed = 1\nduration = 0.1\n')
        argv = ["study", str(path), "--workers", "1", "--out", str(folder)]
    line = _one_error_line(*_run(argv, root)[::2])
    assert str(folder / name) in line, line
    assert outside.read_bytes() == precious
    assert sorted(p.name for p in folder.iterdir()) == [name]


@settings(max_examples=FEW, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                    HealthCheck.function_scoped_fixture])
@given(duration=st.sampled_from(["0.001", "1e9", "nan", "-1", "-0.0", "inf", "1e-300", "0", "1e300"]))
def test_compare_refuses_an_extreme_duration_in_one_line(tmp_path_factory, duration):
    root = tmp_path_factory.mktemp("compare")
    rc, _, err = _run(["compare", "--duration", duration, "--out", str(root / "o")], root)
    line = _one_error_line(rc, err)
    assert "duration" in line, line


@settings(max_examples=FEW, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                    HealthCheck.function_scoped_fixture])
@given(log_period=st.sampled_from([1e300, 1e-300, 5e-324, 0.0, -1.0, -math.inf, math.nan, math.inf, 1e9]))
def test_an_extreme_log_period_is_one_line_naming_it(tmp_path_factory, log_period):
    """``[metrics] log_period`` at the edges (a 0.1 s run): refused in one line naming the key
    (never a numba TypingError), before anything is simulated."""
    root = tmp_path_factory.mktemp("logp")
    doc = json.loads(json.dumps(BASE))
    doc["duration"] = 0.1
    doc.setdefault("metrics", {})["log_period"] = log_period
    path = root / "scenario.toml"
    path.write_text(_toml(doc))
    line = _one_error_line(*_run(["run", str(path), "--json", "--no-record", "--out", str(root / "o")], root)[::2])
    assert "log_period" in line, line


#: values wrong for a row log's key, by the key's kind
_ROW_WRONG = {"number": ["abc", [1.0], {"x": 1}, True], "string": [3, [1], {"x": 1}],
              "flag": ["yes", 2, [1]], "integer": ["abc", 0.5, [1]]}
_ROW_KEYS = {"final_position_error_m": "number", "peak_u1_N": "number", "sim_time_s": "number",
             "status": "string", "controller": "string", "bound_holds": "flag", "assumptions_hold": "flag",
             "run": "integer", "draw": "integer", "seed": "integer"}


@pytest.fixture(scope="module")
def two_rows(tmp_path_factory):
    """A tiny study's folder with its two rows done."""
    root = tmp_path_factory.mktemp("rows")
    (root / "tiny.toml").write_text('name = "tiny"\nbase = "default"\nruns = 2\nseed = 1\nduration = 0.1\n')
    assert _run(["study", str(root / "tiny.toml"), "--workers", "1", "--out", str(root / "o")], root)[0] == 0
    return root


@settings(max_examples=FEW, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                    HealthCheck.function_scoped_fixture])
@given(key=st.sampled_from(sorted(_ROW_KEYS)), pick=st.integers(0, 9))
def test_a_damaged_row_log_value_is_named_before_anything_is_computed(tmp_path_factory, two_rows, monkeypatch, key,
                                                                      pick):
    """A wrong value at a key of the row log's second line, then the study resumed with one more
    row to do: exit 2, one line naming the file, the line and the key; no row computed."""
    import shutil

    import uuv_mujoco.study as study_module

    root = tmp_path_factory.mktemp("damaged")
    shutil.copytree(two_rows / "o", root / "o")
    (root / "tiny.toml").write_text('name = "tiny"\nbase = "default"\nruns = 3\nseed = 1\nduration = 0.1\n')
    log = root / "o" / "rows.jsonl"
    lines = log.read_text().splitlines()
    row = json.loads(lines[1])
    wrong = _ROW_WRONG[_ROW_KEYS[key]]
    row[key] = wrong[pick % len(wrong)]
    log.write_text("\n".join([lines[0], json.dumps(row), *lines[2:]]) + "\n")

    def never(*a, **k):
        raise AssertionError("a row was computed before the row log was checked")

    monkeypatch.setattr(study_module, "run_row", never)
    line = _one_error_line(*_run(["study", str(root / "tiny.toml"), "--workers", "1", "--out", str(root / "o")],
                                 root)[::2])
    assert f"{log}, line 2" in line and repr(key) in line, line

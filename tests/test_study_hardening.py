"""Studies that cannot mix or lose rows: the resume check covers every input, the row log survives
a crash, a write error stops the study at once, workers and submissions are bounded, a killed
study's workers die with it, and bad study files get one line naming the file and the key."""

import dataclasses
import hashlib
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as hst

import uuv_mujoco
from uuv_mujoco import study as study_mod
from uuv_mujoco.cli import main
from uuv_mujoco.plant import model_file
from uuv_mujoco.scenario import builtin_scenarios
from uuv_mujoco.study import StudyError, load_study, run_study

CI_STUDY = "uuv_mujoco/studies/robustness_ci.toml"
DEFAULT_TEXT = builtin_scenarios()["default"].read_text()

#: a python controller that notes each run it is built for (pid a line) and may be slow
LAW = """
    import os
    import time

    import numpy as np


    class Law:
        name = "tally test law"

        def __init__(self, vehicle, scenario, tally="", delay=0.0):
            if tally:
                with open(tally, "a") as f:
                    f.write(f"{os.getpid()}\\n")
            self.m = float(vehicle.M[0])
            self.delay = delay

        def evaluate(self, t, ref, p, q, v, w):
            if self.delay:
                time.sleep(self.delay)
            return -self.m * v[0], -np.asarray(w)
"""


def _write(folder: Path, name: str, text: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(textwrap.dedent(text))
    return path


def _scenario(folder: Path, name="base.toml", duration=0.5, vehicle=None, controller=None) -> Path:
    """default.toml shortened; optionally another vehicle, or a python controller instead of the paper's law."""
    text = DEFAULT_TEXT.replace("duration = 60.0", f"duration = {duration}")
    if vehicle is not None:
        text = text.replace('vehicle = "bluerov2_heavy"', f'vehicle = "{vehicle}"')
    if controller is not None:
        head, rest = text.split("[controller]", 1)
        text = head + controller + "\n[trajectory]" + rest.split("[trajectory]", 1)[1]
    return _write(folder, name, text)


def _python_base(folder: Path, module: str, tally: Path | None = None, delay=0.0, duration=0.5) -> Path:
    _write(folder, f"{module}.py", LAW)
    params = f'tally = "{tally.as_posix()}"\ndelay = {delay}\n' if tally is not None else ""
    controller = f'[controller]\nkind = "python"\nobject = "{module}:Law"\n[controller.params]\n{params}'
    return _scenario(folder, duration=duration, controller=controller)


def _study(folder: Path, runs=2, base="base.toml", extra="", name="s.toml", draw="initial_offset_m = [0.0, 0.1]"):
    return _write(folder, name, f'name = "t"\nbase = "{base}"\nruns = {runs}\nseed = 7\n{extra}\n[draw]\n{draw}\n')


def _small(runs=3, duration=0.5):
    st = load_study(CI_STUDY, runs=runs)
    return dataclasses.replace(st, base=st.base.replace(duration=duration))


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines()


# ---------------------------------------------------------------- 1. the resume check covers every input


def test_the_row_log_header_keeps_its_keys_and_records_the_parts(tmp_path):
    run_study(_small(runs=1), tmp_path, workers=1)
    head = json.loads(_lines(tmp_path / "rows.jsonl")[0])
    assert {"fingerprint", "study", "source", "parts"} <= set(head)
    assert head["parts"]["version"] == uuv_mujoco.__version__
    assert {"study", "base", "model", "settings"} <= set(head["parts"])


def test_a_row_log_of_rows_of_another_form_is_named_as_such_not_as_damaged(tmp_path, monkeypatch):
    """A log written when the rows had other columns (before ``tracked`` existed, say) is refused
    at its header, saying the columns changed, before any of its rows is read as damaged."""
    from uuv_mujoco import study as study_module

    st = _small(runs=1)
    run_study(st, tmp_path, workers=1)
    older = tuple(c for c in study_module.COLUMNS if c != "tracked")
    monkeypatch.setattr(study_module, "COLUMNS", older)  # the same study, as an older package saw it
    with pytest.raises(StudyError) as err:
        run_study(st, tmp_path, workers=1)
    msg = str(err.value)
    assert "the row log's columns changed" in msg and "damaged" not in msg, msg
    assert len(_lines(tmp_path / "rows.jsonl")) == 2  # nothing was added or cut


def test_an_edited_base_scenario_file_is_not_resumed(tmp_path):
    _scenario(tmp_path)
    st = _study(tmp_path)
    run_study(load_study(st), tmp_path / "out", workers=1)
    run_study(load_study(st), tmp_path / "out", workers=1)  # unchanged: resumes, nothing to run
    base = tmp_path / "base.toml"
    base.write_text(base.read_text().replace("fraction = 0.8", "fraction = 0.7"))
    with pytest.raises(StudyError) as err:
        run_study(load_study(st), tmp_path / "out", workers=1)
    msg = str(err.value)
    assert "the base scenario base.toml changed" in msg and "--out" in msg and "rows.jsonl" in msg, msg
    assert len(_lines(tmp_path / "out" / "rows.jsonl")) == 3  # nothing was added


def test_edited_model_files_of_a_preset_are_not_resumed(tmp_path, monkeypatch):
    import shutil

    models = tmp_path / "models"
    shutil.copytree(model_file.MODELS_DIR / "bluerov2_heavy", models / "bluerov2_heavy")
    monkeypatch.setattr(model_file, "MODELS_DIR", models)
    st = _small(runs=1)
    run_study(st, tmp_path / "out", workers=1)
    included = models / "bluerov2_heavy" / "bluerov2_heavy.xml"  # the file scene.xml includes
    text = included.read_text()
    assert 'mass="' in text
    included.write_text(text.replace('mass="', 'mass="1', 1))
    with pytest.raises(StudyError, match="the model files of bluerov2_heavy changed"):
        run_study(st, tmp_path / "out", workers=1)


def test_edited_model_files_of_a_scene_path_are_not_resumed(tmp_path, edited_model):
    scene = edited_model("remus100", ('mass="', 'mass="1'))
    _scenario(tmp_path, vehicle=scene.as_posix())
    st = _study(tmp_path, runs=1)
    run_study(load_study(st), tmp_path / "out", workers=1)
    included = scene.parent / "remus100.xml"
    included.write_text(included.read_text().replace('mass="1', 'mass="2', 1))
    with pytest.raises(StudyError) as err:
        run_study(load_study(st), tmp_path / "out", workers=1)
    assert "the model files of" in str(err.value) and "scene.xml changed" in str(err.value), str(err.value)


def test_an_edited_python_controller_module_is_not_resumed(tmp_path):
    _python_base(tmp_path, "hardening_law_edit")
    st = _study(tmp_path, runs=1)
    run_study(load_study(st, trust_code=True), tmp_path / "out", workers=1)
    module = tmp_path / "hardening_law_edit.py"
    module.write_text(module.read_text().replace("-self.m * v[0]", "-2.0 * self.m * v[0]"))
    with pytest.raises(StudyError, match=r"the python controller hardening_law_edit:Law changed .*"
                                         r"hardening_law_edit\.py"):
        run_study(load_study(st, trust_code=True), tmp_path / "out", workers=1)


def test_another_package_version_is_not_resumed(tmp_path, monkeypatch):
    st = _small(runs=1)
    run_study(st, tmp_path, workers=1)
    monkeypatch.setattr(uuv_mujoco, "__version__", "99.0")
    with pytest.raises(StudyError) as err:
        run_study(st, tmp_path, workers=1)
    assert f"the package version changed from {uuv_mujoco.__version__}" not in str(err.value)  # (patched)
    assert "the package version changed from" in str(err.value) and "to 99.0" in str(err.value), str(err.value)


def test_an_edited_study_file_is_not_resumed_but_more_runs_are(tmp_path):
    _scenario(tmp_path)
    st = _study(tmp_path, runs=1)
    run_study(load_study(st), tmp_path / "out", workers=1)
    st.write_text(st.read_text().replace("runs = 1", "runs = 2"))  # more rows of the same study: resumes
    rows = run_study(load_study(st), tmp_path / "out", workers=1)
    assert [r["run"] for r in rows] == [0, 1]
    st.write_text(st.read_text().replace('name = "t"', 'name = "u"'))
    with pytest.raises(StudyError, match="the study file s.toml changed"):
        run_study(load_study(st), tmp_path / "out", workers=1)


def test_a_row_log_without_parts_is_refused(tmp_path):
    """A log written before the parts were recorded: its fingerprint matches the old formula."""
    st = _small(runs=1)
    doc = {"base": st.base.source, "seed": st.seed, "draw": st.draw, "duration": st.base.duration,
           "timestep": st.base.plant.timestep}
    old = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]
    log = tmp_path / "rows.jsonl"
    log.write_text(json.dumps({"fingerprint": old, "study": st.name, "source": st.source}) + "\n")
    with pytest.raises(StudyError) as err:
        run_study(st, tmp_path, workers=1)
    assert str(log) in str(err.value) and "older" in str(err.value) and "--out" in str(err.value), str(err.value)


# ---------------------------------------------------------------- 2. the row log survives a crash


def test_a_torn_last_line_is_cut_away_never_glued(tmp_path):
    st = _small(runs=3)
    run_study(st, tmp_path, workers=1)
    log = tmp_path / "rows.jsonl"
    data = log.read_bytes()
    log.write_bytes(data[:-200])  # a crash in the middle of the last row: no newline
    rows = run_study(st, tmp_path, workers=1)
    lines = _lines(log)
    parsed = [json.loads(x) for x in lines]  # every line is whole JSON: nothing glued
    assert sorted(r["run"] for r in parsed[1:]) == [0, 1, 2] and len(lines) == 4
    assert log.read_bytes().endswith(b"\n")
    assert rows == run_study(st, tmp_path, workers=1)


def test_a_torn_header_starts_the_log_afresh(tmp_path):
    st = _small(runs=1)
    log = tmp_path / "rows.jsonl"
    log.write_text('{"fingerpr')
    rows = run_study(st, tmp_path, workers=1)
    assert len(rows) == 1 and len(_lines(log)) == 2 and "fingerprint" in json.loads(_lines(log)[0])


def test_fewer_runs_than_the_log_holds_give_the_first_rows_and_keep_the_others(tmp_path):
    st = _small(runs=3)
    rows = run_study(st, tmp_path, workers=1)
    assert run_study(dataclasses.replace(st, runs=2), tmp_path, workers=1) == rows[:2]
    assert len(_lines(tmp_path / "rows.jsonl")) == 4  # row 2 is still in the log
    assert run_study(st, tmp_path, workers=1) == rows


@pytest.mark.parametrize("bad, words", [
    ('{"run": 0, "stat', "not valid JSON"),
    ("[1, 2]", "not a JSON object"),
    ('{"run": "one"}', "no integer 'run'"),
    ('{"run": 1.5}', "no integer 'run'"),
    ('{"run": -1}', "run -1"),
])
def test_a_corrupt_line_before_the_last_is_one_error_naming_the_file_and_line(tmp_path, capsys, bad, words):
    st = _small(runs=3)
    run_study(st, tmp_path, workers=1)
    log = tmp_path / "rows.jsonl"
    lines = _lines(log)
    log.write_text("\n".join([lines[0], lines[1], bad, lines[3]]) + "\n")
    with pytest.raises(StudyError) as err:
        run_study(st, tmp_path, workers=1)
    msg = str(err.value)
    assert f"{log}, line 3" in msg and words in msg and "\n" not in msg, msg


def test_a_corrupt_line_on_the_command_line_is_one_line(tmp_path, capsys):
    study = tmp_path / "s.toml"
    study.write_text(Path(CI_STUDY).read_text().replace("duration = 40.0", "duration = 0.5")
                     .replace("runs = 200", "runs = 2").replace('base = "default"', f'base = "{_scenario(tmp_path)}"'))
    out = tmp_path / "out"
    assert main(["study", str(study), "--workers", "1", "--out", str(out)]) == 0
    log = out / "rows.jsonl"
    lines = _lines(log)
    log.write_text("\n".join([lines[0], "[]", lines[2]]) + "\n")
    capsys.readouterr()
    assert main(["study", str(study), "--workers", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{log}, line 2" in err and "Traceback" not in err, err


# ---------------------------------------------------------------- 3. a write error stops the study at once


def _failing_fsync(monkeypatch, log: Path, rows_before_failure: int):
    """os.fsync fails (ENOSPC) once ``rows_before_failure`` rows are in the log."""
    real = os.fsync

    def fsync(fd):
        if log.exists() and len(log.read_bytes().splitlines()) > rows_before_failure:
            raise OSError(28, "No space left on device")
        return real(fd)

    monkeypatch.setattr(os, "fsync", fsync)


@pytest.mark.parametrize("workers", [1, 2])
def test_a_write_error_stops_the_study_at_once_naming_the_file(tmp_path, monkeypatch, workers):
    tally = tmp_path / "tally.txt"
    _python_base(tmp_path, f"hardening_law_write{workers}", tally=tally, duration=1.0)
    st = load_study(_study(tmp_path, runs=20), trust_code=True)
    log = tmp_path / "out" / "rows.jsonl"
    _failing_fsync(monkeypatch, log, rows_before_failure=2)  # header + the first row, then the second fails
    t0 = time.perf_counter()
    with pytest.raises(StudyError) as err:
        run_study(st, tmp_path / "out", workers=workers)
    wall = time.perf_counter() - t0
    msg = str(err.value)
    assert str(log) in msg and "cannot write a row" in msg and "No space left on device" in msg, msg
    started = len(_lines(tally))
    assert started <= 8, f"{started} of 20 runs were computed before the error was reported"
    monkeypatch.undo()
    time.sleep(0.5)
    assert len(_lines(tally)) == started  # nothing ran on after the error
    # the rows written so far are kept, and the study resumes from them
    rows = run_study(st, tmp_path / "out", workers=1)
    assert [r["run"] for r in rows] == list(range(20)) and wall < 60


# ---------------------------------------------------------------- 4, 5. bounded workers and submissions


@pytest.fixture
def recording_pool(monkeypatch):
    """ProcessPoolExecutor in study.py records the workers asked for (and starts at most 2) and
    the most futures in flight at once."""
    record = {"max_workers": [], "peak": 0}

    class Recording(ProcessPoolExecutor):
        def __init__(self, max_workers=None, **kwargs):
            record["max_workers"].append(max_workers)
            super().__init__(max_workers=min(max_workers or 2, 2), **kwargs)
            self._submitted = []

        def submit(self, fn, /, *args, **kwargs):
            live = sum(not f.done() for f in self._submitted) + 1
            record["peak"] = max(record["peak"], live)
            fut = super().submit(fn, *args, **kwargs)
            self._submitted.append(fut)
            return fut

    monkeypatch.setattr(study_mod, "ProcessPoolExecutor", Recording)
    return record


def _cores():
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()


@pytest.mark.parametrize("workers", ["0", "-3"])
def test_workers_zero_or_negative_is_one_line(tmp_path, capsys, workers):
    assert main(["study", CI_STUDY, "--runs", "1", "--workers", workers, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--workers {workers}" in err and "positive" in err, err
    assert not (tmp_path / "rows.jsonl").exists()


def test_workers_are_capped_by_the_cores_and_the_runs_to_do(tmp_path, capsys, recording_pool):
    study = tmp_path / "s.toml"
    study.write_text(Path(CI_STUDY).read_text().replace("duration = 40.0", "duration = 0.5")
                     .replace("runs = 200", "runs = 3"))
    assert main(["study", str(study), "--workers", "1000", "--executor", "processes", "--out",
                 str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    expected = min(_cores(), 3)
    assert recording_pool["max_workers"] == ([] if expected == 1 else [expected]), recording_pool
    assert "1000 workers requested" in out and f"using {expected}" in out, out


def test_local_submissions_are_a_bounded_window(tmp_path, recording_pool):
    if _cores() < 2:
        pytest.skip("needs 2 cores for a pool of 2")
    rows = run_study(_small(runs=12, duration=0.3), tmp_path, workers=2, executor="processes")
    assert [r["run"] for r in rows] == list(range(12))
    assert 2 <= recording_pool["peak"] <= 4, recording_pool


def test_dask_submissions_are_a_bounded_window(tmp_path, monkeypatch):
    if _cores() < 2:
        pytest.skip("needs 2 cores for a cluster of 2")
    import distributed

    record = {"futures": [], "peak": 0}
    submit, map_ = distributed.Client.submit, distributed.Client.map

    def live(extra):
        return sum(not f.done() for f in record["futures"]) + extra

    def rec_submit(self, *args, **kwargs):
        record["peak"] = max(record["peak"], live(1))
        fut = submit(self, *args, **kwargs)
        record["futures"].append(fut)
        return fut

    def rec_map(self, func, *iterables, **kwargs):
        futs = map_(self, func, *iterables, **kwargs)
        record["futures"].extend(futs)
        record["peak"] = max(record["peak"], live(0))
        return futs

    monkeypatch.setattr(distributed.Client, "submit", rec_submit)
    monkeypatch.setattr(distributed.Client, "map", rec_map)
    st = _small(runs=12, duration=0.3)
    rows = run_study(st, tmp_path / "dask", workers=2, dask_address="local")
    assert [r["run"] for r in rows] == list(range(12))
    assert 2 <= record["peak"] <= 4, record["peak"]
    monkeypatch.undo()
    assert rows == run_study(st, tmp_path / "local", workers=2)


# ---------------------------------------------------------------- 6. a killed study's workers die with it


def _state(pid: int) -> str | None:
    """The process's state letter from /proc (Z: a zombie), or None if it is gone."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat.rsplit(")", 1)[1].split()[0]


def _ppid(pid: int) -> int | None:
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
    except (OSError, ValueError, IndexError):
        return None


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="finds the workers through /proc (Linux)")
def test_a_killed_studys_workers_die_with_it(tmp_path):
    tally = tmp_path / "tally.txt"
    _python_base(tmp_path, "hardening_law_kill", tally=tally, delay=0.05, duration=20.0)  # ~100 s a run
    study = _study(tmp_path, runs=4)
    proc = subprocess.Popen([sys.executable, "-m", "uuv_mujoco.cli", "study", str(study), "--workers", "2",
                             "--executor", "processes", "--trust-code", "--out", str(tmp_path / "out")], cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    workers: set[int] = set()
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if tally.exists():
                workers = {int(x) for x in _lines(tally) if x.strip()}
                if len(workers) >= 2:
                    break
            time.sleep(0.2)
        assert proc.poll() is None, proc.stderr.read().decode()
        assert len(workers) >= 2, "the workers did not start their runs"
        assert all(_ppid(pid) == proc.pid for pid in workers), "the runs are not in the study's own workers"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        deadline = time.monotonic() + 6
        while time.monotonic() < deadline and any(_state(p) not in (None, "Z") for p in workers):
            time.sleep(0.1)
        alive = [p for p in workers if _state(p) not in (None, "Z")]
        assert not alive, f"workers {alive} outlived the killed study"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
        for pid in workers:  # this test's own workers, by pid
            if _state(pid) not in (None, "Z"):
                os.kill(pid, signal.SIGKILL)


# ---------------------------------------------------------------- 7. bad study files: one line naming the file and key


@pytest.mark.parametrize("lines, words", [
    ("base = 3", "base = 3"),
    ("base = ['default']", 'base = ["default"]'),
    ("seed = 9223372036854775808", "seed = 9223372036854775808"),
    ("runs = 1000000000000", "runs = 1000000000000"),
    ("runs = true", "runs = true"),
    ("name = 3", "name = 3"),
    ("duration = inf", "duration = inf"),
    ("duration = nan", "duration = nan"),
    ("duration = true", "duration = true"),
    ("timestep = true", "timestep = true"),
    ("timestep = inf", "timestep = inf"),
    ("[draw]\ncurrent_mps = true", "current_mps = true"),
    ("[draw]\ncurrent_mps = [false, 1.0]", "current_mps = [false, 1.0]"),
])
def test_a_bad_study_value_is_one_line_naming_the_file_and_the_key(tmp_path, capsys, lines, words):
    keys = {"name": 'name = "x"', "base": 'base = "default"', "runs": "runs = 2", "seed": "seed = 1"}
    given_key = lines.split("=")[0].strip()
    head = [v for k, v in keys.items() if k != given_key]
    path = _write(tmp_path, "s.toml", "\n".join(head) + "\n" + lines + "\n")
    with pytest.raises(StudyError) as err:
        load_study(path)
    msg = str(err.value)
    assert msg.startswith(f"{path}: ") and words in msg and "\n" not in msg, msg
    assert main(["study", str(path), "--out", str(tmp_path / "out")]) == 2
    err_text = capsys.readouterr().err
    assert err_text.startswith("uuv-mujoco: error: ") and err_text.count("\n") == 1, err_text


def test_the_largest_seed_and_the_runs_cap_are_accepted(tmp_path):
    path = _write(tmp_path, "s.toml", f'name = "x"\nbase = "default"\nruns = {study_mod.MAX_RUNS}\n'
                                      f"seed = {2**63 - 1}\n")
    st = load_study(path)
    assert st.seed == 2**63 - 1 and st.runs == study_mod.MAX_RUNS
    row = study_mod.run_row(dataclasses.replace(st, base=st.base.replace(duration=0.05)), 0)
    assert row["seed"] == 2**63 - 1
    study_mod.write_table([row], tmp_path)  # fits the table's int64 column


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float) and not math.isfinite(v):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    return "[" + ", ".join(_toml_value(x) for x in v) + "]"


def _toml(doc: dict) -> str:
    """A TOML document of the values below (top-level keys, then tables)."""
    keys = [f"{k} = {_toml_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    tables = [f"[{k}]\n" + "".join(f"{kk} = {_toml_value(vv)}\n" for kk, vv in v.items())
              for k, v in doc.items() if isinstance(v, dict)]
    return "\n".join(keys) + "\n" + "".join(tables)


STUDY_VALUES = hst.one_of(
    hst.none(), hst.booleans(), hst.integers(-2**70, 2**70), hst.floats(allow_nan=True, allow_infinity=True),
    hst.sampled_from(["default", "paper", "x.toml", "", "nonesuch"]),
    hst.lists(hst.floats(allow_nan=True, allow_infinity=True), max_size=3),
    hst.dictionaries(hst.sampled_from(["current_mps", "noise_p_m", "estimate_fraction"]),
                     hst.lists(hst.floats(-1, 10), min_size=0, max_size=3), max_size=2),
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(changes=hst.lists(hst.tuples(hst.sampled_from(["name", "base", "runs", "seed", "duration", "timestep",
                                                       "draw"]), STUDY_VALUES), min_size=1, max_size=3))
def test_any_study_document_either_loads_or_names_its_problem(tmp_path, changes):
    doc = {"name": "x", "base": "default", "runs": 2, "seed": 1, "duration": 1.0}
    for key, value in changes:
        if value is None:
            doc.pop(key, None)
        else:
            doc[key] = value
    path = tmp_path / "h.toml"
    path.write_text(_toml(doc))
    try:
        st = load_study(path)
    except StudyError as exc:
        assert str(exc).startswith(f"{path}: ") and "\n" not in str(exc), str(exc)
    else:
        assert isinstance(st.name, str) and 1 <= st.runs <= study_mod.MAX_RUNS and 0 <= st.seed < 2**63
        assert math.isfinite(st.base.duration) and st.base.duration > 0


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(names=hst.lists(hst.sampled_from(["paper", "nominal", "geometric", "uuv_mujoco.laws.nominal:make_nominal",
                                         "marked_study_law:make", "marked_study_law:Other", "no_colon", "a:b:c",
                                         ""]), max_size=4),
       trust=hst.booleans())
def test_a_studys_controllers_are_read_without_importing_and_code_needs_trust(tmp_path, names, trust):
    marker = tmp_path / "imported.marker"
    _write(tmp_path, "marked_study_law.py", f"open({str(marker)!r}, 'w').write('x')\n")
    path = _write(tmp_path, "c.toml", f'name = "c"\nbase = "default"\nruns = 1\nseed = 1\n'
                                      f"controllers = {json.dumps(names)}\n")
    try:
        st = load_study(path, trust_code=trust)
    except StudyError as exc:
        msg = str(exc)
        assert msg.startswith(f"{path}: ") and "\n" not in msg, msg
        user = [n for n in names if n.startswith("marked_study_law:")]
        if not trust and user and "names Python code" in msg:
            assert f"names Python code '{user[0]}'" in msg and "--trust-code" in msg, msg
    else:
        assert st.controllers == tuple(names)
        assert trust or not any(n.startswith("marked_study_law:") for n in names)
    assert not marker.exists()  # reading a study imports nothing, trusted or not

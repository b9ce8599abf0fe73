"""Recordings hold what was simulated, are written atomically, and survive a killed run;
figures and the command line's outputs."""

import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path
import tomllib

import numpy as np
import pytest
from uuv_mujoco_viz.figures import run_figures
from uuv_mujoco_viz.recording import RecordingError, RunRecorder, partial_path, read_recording

from uuv_mujoco.cli import main
from uuv_mujoco.closed_loop import run
from uuv_mujoco.outputs import LOCK_NAME
from uuv_mujoco.plant.model_file import hull_semi_axes
from uuv_mujoco.scenario import builtin_scenarios, load_scenario

DEFAULT = load_scenario("default")


def _recorded(sc, path, **kw):
    desired = np.array([sc.trajectory.sample(t)[0] for t in np.linspace(0.0, sc.duration, 101)])
    rec = RunRecorder(path, sc, "mujoco", hull_semi_axes(sc.vehicle), desired, **kw)
    res = run(sc, sink=rec, block_s=2.0)
    return res, rec.finish(res)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "run.rrd"
    # flush_every_s = 0: every block of rows goes out as its own chunks, so the read-back
    # also checks that blocks are stitched in order
    res, written = _recorded(DEFAULT.replace(duration=12.0), path, flush_every_s=0.0)
    return res, written, read_recording(written)


def test_recording_rows_and_values_match_the_run(recorded):
    res, written, rec = recorded
    assert written.name == "run.rrd" and not partial_path(written).exists() and rec["complete"]
    n = len(res.t)
    s = rec["series"]
    for ent in ("/world/vehicle", "/timeseries/u1_N", "/timeseries/e_p_body_m", "/timeseries/lyapunov",
                "/timeseries/margins", "/world/vehicle/thrust_1cm_per_N"):
        assert len(s[ent]["time"]) == n, ent
    # times are stored as int64 nanoseconds: exact to 0.5 ns
    np.testing.assert_allclose(s["/timeseries/u1_N"]["time"], res.t, rtol=0, atol=1e-9)
    # scalars are float64: identical
    assert np.array_equal(s["/timeseries/u1_N"]["Scalars:scalars"], res.u1)
    assert np.array_equal(s["/timeseries/u2_Nm"]["Scalars:scalars"], res.u2)
    assert np.array_equal(s["/timeseries/lyapunov"]["Scalars:scalars"][:, 0], res.mon["V"])
    np.testing.assert_allclose(s["/timeseries/e_p_body_m"]["Scalars:scalars"][:, 3], res.position_error,
                               rtol=1e-12, atol=1e-15)
    # positions and quaternions are rerun float32 components: 2⁻²⁴ relative rounding
    p = s["/world/vehicle"]["Transform3D:translation"]
    np.testing.assert_allclose(p, res.x[:, 0:3], rtol=0, atol=1e-7 * np.abs(res.x[:, 0:3]).max() + 1e-30)
    qxyzw = s["/world/vehicle"]["Transform3D:quaternion"]
    np.testing.assert_allclose(qxyzw, res.x[:, [4, 5, 6, 3]], rtol=0, atol=1e-7)
    thrust = s["/world/vehicle/thrust_1cm_per_N"]["Arrows3D:vectors"][:, 0]
    np.testing.assert_allclose(thrust, 0.01 * res.u1, rtol=1e-6, atol=1e-9)


def test_recording_holds_static_geometry_metadata_and_blueprint(recorded):
    res, _, rec = recorded
    hull = rec["static"]["/world/vehicle/hull"]["Ellipsoids3D:half_sizes"][0][0]
    np.testing.assert_allclose(hull, hull_semi_axes(DEFAULT.vehicle), rtol=1e-6)
    path = np.array(rec["static"]["/world/actual_path_m"]["LineStrips3D:strips"][0][0])
    assert path.shape == (len(res.t), 3)
    run_props = rec["properties"]["run"]
    assert run_props["scenario"] == "default" and run_props["plant"] == "mujoco"
    # rerun's own recording properties: the name, and the start time (ns since the epoch)
    assert rec["properties"]["recording"]["RecordingInfo:name"] == "default on mujoco"
    assert abs(rec["properties"]["recording"]["RecordingInfo:start_time"] * 1e-9 - time.time()) < 3600
    import uuv_mujoco

    assert run_props["package_version"] == uuv_mujoco.__version__
    assert '"alpha": 50.0' in run_props["gains"]
    origins = {(v["class"], v["origin"]) for v in rec["blueprint"]}
    assert ("3D", "/world") in origins and ("TimeSeries", "/timeseries/lyapunov") in origins
    assert len(rec["blueprint"]) == 7


#: rerun stores times in integer nanoseconds: a recorded time is round(t · 1e9) / 1e9, within half a
#: nanosecond of the run's (plus one rounding of the division)
TIME_ROUNDING_S = 0.5e-9 + 1e-15


def test_a_recording_reads_back_as_exactly_the_runs_table(recorded):
    """recording_table gives res.table()'s columns (names, order), its float64 values bit for bit
    but the times (to the nanosecond), and the metadata as str."""
    from uuv_mujoco_viz.recording import recording_table

    from uuv_mujoco.results import table_metadata

    res, written, _ = recorded
    mine, back = res.table(), recording_table(written)
    assert back.column_names == mine.column_names
    assert any(c.startswith("v_body_mps/") for c in back.column_names)
    assert any(c.startswith("w_body_radps/") for c in back.column_names)
    assert back.num_rows == mine.num_rows == len(res.t)
    for name in mine.column_names:
        a, b = mine[name].to_numpy(), back[name].to_numpy()
        assert back.schema.field(name).type == mine.schema.field(name).type, name
        if name == "time_s":
            np.testing.assert_allclose(b, a, rtol=0, atol=TIME_ROUNDING_S)
            assert np.array_equal(b, np.rint(a * 1e9) / 1e9)
        else:
            assert np.array_equal(a, b), f"{name}: the recording differs from the run"
    meta = table_metadata(back)
    assert all(isinstance(k, str) and isinstance(v, str) for k, v in meta.items())
    assert meta["scenario"] == "default" and meta["plant"] == "mujoco" and meta["theorem1"] == "applicable"
    assert meta["package_version"] == __import__("uuv_mujoco").__version__ and '"alpha": 50.0' in meta["gains"]
    assert meta["duration_s"] == "12.0" and meta["vehicle"] == DEFAULT.vehicle


def test_a_failed_run_is_kept_under_a_partial_name(tmp_path):
    sc = load_scenario("paper").replace(duration=1.0)
    res, written = _recorded(sc, tmp_path / "paper.rrd")
    assert res.status == "diverged"
    assert written == tmp_path / "paper.partial.rrd" and not (tmp_path / "paper.rrd").exists()
    back = read_recording(written)
    assert len(back["series"]["/timeseries/u1_N"]["time"]) == len(res.t) >= 1


def test_a_killed_run_leaves_no_final_file_and_a_readable_partial(tmp_path):
    doc = tomllib.loads(builtin_scenarios()["default"].read_text())
    long = tmp_path / "long.toml"
    long.write_text(builtin_scenarios()["default"].read_text().replace("duration = 60.0", "duration = 6000.0"))
    assert tomllib.loads(long.read_text())["duration"] == 6000.0 and doc["duration"] == 60.0
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "uuv_mujoco.cli", "run", str(long), "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    partial = out / "run.partial.rrd"
    rows = 0
    deadline = time.time() + 120
    try:
        while time.time() < deadline and rows == 0:
            time.sleep(0.5)
            assert proc.poll() is None, "the long run ended before it could be killed"
            if partial.exists():
                try:
                    rows = len(read_recording(partial)["series"].get("/timeseries/u1_N", {}).get("time", []))
                except Exception:  # noqa: BLE001 - the file is being written
                    rows = 0
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert rows > 0, "no rows reached the partial file within 120 s"
    # nothing outlives the killed process: the partial file holds the blocks written up to the
    # kill, without rerun's footer (read by a full scan), under the partial name
    back = read_recording(partial)
    assert back["complete"] is False
    assert not (out / "run.rrd").exists()
    assert len(back["series"]["/timeseries/u1_N"]["time"]) >= rows
    assert back["properties"]["run"]["scenario"] == "default" and len(back["blueprint"]) == 7


def _drained(rec):
    """Wait until the recording thread has done what it was given so far (a task run after them)."""
    rec._thread.submit(lambda: None).result(timeout=60)


def test_each_hand_over_is_appended_to_the_partial_file_as_it_comes(tmp_path):
    """What a run killed mid-way leaves: after each hand-over the partial file holds the rows
    handed over so far, in order, and reads back (without rerun's footer, until the end)."""
    sc = DEFAULT.replace(duration=12.0)
    rec = RunRecorder(tmp_path / "run.rrd", sc, "mujoco", hull_semi_axes(sc.vehicle), np.zeros((2, 3)),
                      flush_every_s=0.0)
    res = run(sc)
    seen = []
    for lo in range(0, 800, 200):  # four blocks of 2 s, before the run's last row
        rec.rows(res.t[lo:lo + 200], res.x[lo:lo + 200], res.u1[lo:lo + 200], res.u2[lo:lo + 200],
                 res.pd[lo:lo + 200])
        _drained(rec)
        back = read_recording(rec.partial)
        assert back["complete"] is False and back["properties"]["run"]["scenario"] == "default"
        u1 = back["series"]["/timeseries/u1_N"]
        np.testing.assert_array_equal(u1["Scalars:scalars"], res.u1[:lo + 200])
        np.testing.assert_allclose(u1["time"], res.t[:lo + 200], rtol=0, atol=1e-9)
        seen.append(len(back["static"]["/world/actual_path_m"]["LineStrips3D:strips"][0][0]))
    assert seen == [200, 400, 600, 800]
    kept = rec.abort()
    back = read_recording(kept)
    assert back["complete"] and len(back["series"]["/timeseries/u1_N"]["time"]) == 800 == rec.rows_written
    assert len(back["blueprint"]) == 7


def test_a_partial_file_cut_inside_a_message_reads_back_up_to_its_last_whole_one(tmp_path):
    """A run killed while a block was being appended (or a disk that filled then) leaves part
    of a message at the end, which rerun's reader refuses; read_recording reads what is whole."""
    from rerun.chunk import RrdReader

    sc = DEFAULT.replace(duration=12.0)
    rec = RunRecorder(tmp_path / "run.rrd", sc, "mujoco", hull_semi_axes(sc.vehicle), np.zeros((2, 3)),
                      flush_every_s=0.0)
    res = run(sc)
    sizes = []
    for lo in (0, 200, 400):
        rec.rows(res.t[lo:lo + 200], res.x[lo:lo + 200], res.u1[lo:lo + 200], res.u2[lo:lo + 200],
                 res.pd[lo:lo + 200])
        _drained(rec)
        sizes.append(rec.partial.stat().st_size)
    data = rec.partial.read_bytes()
    torn = tmp_path / "torn.rrd"
    torn.write_bytes(data[:(sizes[1] + sizes[2]) // 2])  # the third block cut in its middle
    with warnings.catch_warnings(), pytest.raises(RuntimeError, match="exceeds file size"):
        warnings.simplefilter("ignore")  # rerun's "no footer"
        list(RrdReader(str(torn)).stream())
    back = read_recording(torn)
    assert back["complete"] is False and back["properties"]["run"]["scenario"] == "default"
    assert 400 <= len(back["series"]["/timeseries/u1_N"]["time"]) < 600
    np.testing.assert_array_equal(back["series"]["/timeseries/u1_N"]["Scalars:scalars"][:400], res.u1[:400])
    assert torn.read_bytes() == data[:(sizes[1] + sizes[2]) // 2]  # read, not repaired in place
    rec.abort()


def test_a_failure_in_the_recording_thread_is_reported_at_finish_and_what_was_sent_is_kept(tmp_path, monkeypatch):
    """Not a write: rerun's side fails (here: the third block's conversion). The run goes on
    unrecorded, ``finish`` says why, and the two blocks sent are written whole, partial."""
    import uuv_mujoco_viz.recording as recording

    real, calls = recording.state_series, []

    def fails_on_the_third_block(t, *rows):
        calls.append(len(t))
        if len(calls) == 3:
            raise RuntimeError("conversion failed")
        return real(t, *rows)

    monkeypatch.setattr(recording, "state_series", fails_on_the_third_block)
    sc = DEFAULT.replace(duration=12.0)
    path = tmp_path / "run.rrd"
    rec = RunRecorder(path, sc, "mujoco", hull_semi_axes(sc.vehicle), np.zeros((2, 3)), flush_every_s=0.0)
    res = run(sc, sink=rec, block_s=2.0)
    assert res.completed and len(res.t) == 1201  # the run itself was not stopped
    with pytest.raises(RecordingError, match="run.partial.rrd failed: RuntimeError: conversion failed"):
        rec.finish(res)
    assert not path.exists()
    back = read_recording(rec.partial)
    assert back["complete"] and len(back["series"]["/timeseries/u1_N"]["time"]) == 400
    assert "/timeseries/lyapunov" not in back["series"]  # the monitors come after the failure


def test_a_recording_lost_before_the_run_leaves_the_run_and_its_outputs(tmp_path, monkeypatch, capsys):
    """The recording fails before anything is written (here: rerun cannot be imported): the run
    still completes; ``finish`` says why there is no recording; the command still writes the
    figures and the summary, exit 1."""
    import uuv_mujoco_viz.recording as recording

    def no_rerun():
        raise ImportError("No module named 'rerun'")

    short = tmp_path / "short.toml"
    short.write_text(builtin_scenarios()["default"].read_text().replace("duration = 60.0", "duration = 3.0"))
    monkeypatch.setattr(recording, "_rerun", no_rerun)
    assert main(["run", str(short), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert "the recording failed: the recording" in err and "ImportError: No module named 'rerun'" in err
    assert "no file was written" in err
    names = sorted(p.name for p in (tmp_path / "o").iterdir() if p.name != LOCK_NAME)
    assert names == ["inputs.png", "lyapunov.png", "position_error.png", "summary.json", "trajectory.png"]
    import json

    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["status"] == "completed" and "ImportError" in summary["outputs"]["recording_error"]


def test_an_aborted_run_keeps_its_rows_in_a_complete_partial_file(tmp_path):
    sc = DEFAULT.replace(duration=12.0)
    rec = RunRecorder(tmp_path / "run.rrd", sc, "mujoco", hull_semi_axes(sc.vehicle), np.zeros((2, 3)))

    class Interrupted(Exception):
        pass

    class StopAfterTwoBlocks:
        n = 0

        def rows(self, *a):
            rec.rows(*a)
            self.n += 1
            if self.n == 2:
                raise Interrupted

    with pytest.raises(Interrupted):
        run(sc, sink=StopAfterTwoBlocks(), block_s=2.0)
    kept = rec.abort()
    assert kept == tmp_path / "run.partial.rrd" and not (tmp_path / "run.rrd").exists()
    back = read_recording(kept)
    assert back["complete"] and len(back["series"]["/timeseries/u1_N"]["time"]) == rec.rows_written == 400
    with pytest.raises(RecordingError, match="already closed"):
        rec.abort()


def test_a_rename_that_fails_is_reported_at_finish_naming_the_file(tmp_path):
    sc = DEFAULT.replace(duration=2.0)
    folder = tmp_path / "gone"
    folder.mkdir()
    rec = RunRecorder(folder / "run.rrd", sc, "mujoco", hull_semi_axes(sc.vehicle), np.zeros((2, 3)))
    res = run(sc, sink=rec)
    _drained(rec)
    for f in folder.iterdir():
        f.unlink()
    folder.rmdir()  # the rename to run.rrd cannot happen now
    with pytest.raises(RecordingError, match=r"cannot write the recording .*gone/run.partial.rrd: No such file "
                                             r"or directory \(ENOENT\)"):
        rec.finish(res)


def test_recordings_open_at_once_are_independent(tmp_path):
    """Two recorders open at the same time in one process (each its own thread and rerun
    stream): each file holds its own run, whole, under a recording id of its own (one id
    would make the two files one recording in the viewer)."""
    from rerun.chunk import RrdReader

    hull = hull_semi_axes(DEFAULT.vehicle)
    scs = {"a": DEFAULT.replace(duration=1.0), "b": DEFAULT.replace(name="other", duration=0.5)}
    recs = {k: RunRecorder(tmp_path / f"{k}.rrd", sc, "mujoco", hull, np.zeros((2, 3)), flush_every_s=0.0)
            for k, sc in scs.items()}
    results = {k: run(sc, sink=recs[k], block_s=0.2) for k, sc in scs.items()}
    for k in ("b", "a"):
        assert recs[k].finish(results[k]) == tmp_path / f"{k}.rrd"
    for k, sc in scs.items():
        back = read_recording(tmp_path / f"{k}.rrd")
        assert back["complete"] and back["properties"]["run"]["scenario"] == sc.name
        np.testing.assert_array_equal(back["series"]["/timeseries/u1_N"]["Scalars:scalars"], results[k].u1)
    ids = [[r.recording_id for r in RrdReader(str(tmp_path / f"{k}.rrd")).recordings()] for k in scs]
    assert len(ids[0]) == len(ids[1]) == 1 and ids[0] != ids[1]


def test_an_unfinished_recorder_is_closed_as_partial_when_the_interpreter_exits(tmp_path):
    """A script that records and then dies of an exception nobody catches: at exit the file
    is written whole, under the partial name."""
    script = tmp_path / "dies.py"
    script.write_text(
        "import numpy as np\n"
        "from uuv_mujoco.closed_loop import run\n"
        "from uuv_mujoco.plant.model_file import hull_semi_axes\n"
        "from uuv_mujoco.scenario import load_scenario\n"
        "from uuv_mujoco_viz.recording import RunRecorder\n"
        "sc = load_scenario('default').replace(duration=12.0)\n"
        f"rec = RunRecorder({str(tmp_path / 'run.rrd')!r}, sc, 'mujoco', hull_semi_axes(sc.vehicle),\n"
        "                  np.zeros((2, 3)))\n"
        "res = run(sc, sink=rec)\n"
        "raise RuntimeError('the script fails before finish')\n")
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 1 and "before finish" in done.stderr, done.stderr
    assert not (tmp_path / "run.rrd").exists()
    back = read_recording(tmp_path / "run.partial.rrd")
    assert back["complete"] and len(back["series"]["/timeseries/u1_N"]["time"]) == 1201
    assert "/timeseries/lyapunov" not in back["series"]


def test_unwritable_output_is_refused_before_anything_runs(tmp_path, capsys):
    with pytest.raises(RecordingError, match="does not exist"):
        RunRecorder(tmp_path / "nope" / "run.rrd", DEFAULT, "mujoco", (0.1, 0.1, 0.1), np.zeros((2, 3)))
    with pytest.raises(RecordingError, match="must end in .rrd"):
        RunRecorder(tmp_path / "run.txt", DEFAULT, "mujoco", (0.1, 0.1, 0.1), np.zeros((2, 3)))
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert main(["run", "default", "--out", str(blocker / "out")]) == 2
    assert "cannot create the output folder" in capsys.readouterr().err
    assert blocker.read_text() == "not a folder"


def test_figures_are_written_atomically(recorded, tmp_path):
    res, _, _ = recorded
    files = run_figures(res, tmp_path)
    assert [f.name for f in files] == ["trajectory.png", "position_error.png", "inputs.png", "lyapunov.png"]
    for f in files:
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f.name for f in files)  # no temporary left


def test_run_command_writes_recording_figures_and_summary(tmp_path, capsys):
    short = tmp_path / "short.toml"
    short.write_text(builtin_scenarios()["default"].read_text().replace("duration = 60.0", "duration = 8.0"))
    assert main(["run", str(short), "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "recording:" in out and "final position error" in out
    names = sorted(p.name for p in (tmp_path / "o").iterdir() if p.name != LOCK_NAME)
    assert names == ["inputs.png", "lyapunov.png", "position_error.png", "run.rrd", "summary.json", "trajectory.png"]


def test_show_says_plainly_when_there_is_no_display(tmp_path, monkeypatch, capsys):
    f = tmp_path / "x.rrd"
    f.write_bytes(b"")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["show", str(f)]) == 1
    assert "no display" in capsys.readouterr().err
    assert main(["show", str(tmp_path / "missing.rrd")]) == 2
    assert os.path.exists(f)


def test_compare_writes_its_figure(tmp_path, capsys):
    assert main(["compare", "--duration", "2", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "comparison.png").read_bytes()[:4] == b"\x89PNG"
    import json

    s = json.loads((tmp_path / "comparison.json").read_text())
    assert s["max_position_error_m"] < 1e-6


def test_progress_bar_shows_on_a_terminal_after_a_second_only():
    import io

    from uuv_mujoco.cli import _Progress

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    quick = Terminal()
    bar = _Progress(60.0, "default on mujoco", stream=quick)
    bar(30.0)  # within the first second: nothing
    bar.close()
    assert quick.getvalue() == ""
    slow = Terminal()
    bar = _Progress(60.0, "default on mujoco", stream=slow)
    bar.t0 -= 2.0  # as if the run had taken two seconds so far
    bar(30.0)
    bar.close()
    assert "50.0 %" in slow.getvalue() and "t =   30.00 s" in slow.getvalue() and slow.getvalue().endswith("\n")
    log = io.StringIO()  # not a terminal (CI logs): silent
    bar = _Progress(60.0, "x", stream=log)
    bar.t0 -= 2.0
    bar(30.0)
    assert log.getvalue() == ""


def test_a_relative_recording_path_is_the_callers_when_the_recorder_is_made(tmp_path, monkeypatch):
    """Found by tests/test_cli_properties.py (then with a writer process started elsewhere): a
    relative path is the caller's working directory when the recorder is made, even if the
    working directory changes before the recording thread opens or renames the file."""
    (tmp_path / "here").mkdir()
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "here")
    sc = DEFAULT.replace(duration=0.5)
    desired = np.array([sc.trajectory.sample(t)[0] for t in np.linspace(0, 0.5, 11)])
    rec = RunRecorder("run.rrd", sc, "mujoco", hull_semi_axes(sc.vehicle), desired)
    monkeypatch.chdir(tmp_path / "elsewhere")
    written = rec.finish(run(sc, sink=rec))
    assert (tmp_path / "here" / "run.rrd").is_file() and Path(written) == tmp_path / "here" / "run.rrd"
    assert list((tmp_path / "elsewhere").iterdir()) == []


@pytest.mark.parametrize("content", [
    b"not a recording at all, just some text that is long enough\n" * 4,  # read through a temporary copy
    b"RRF2" + b"\0" * 8 + b"\x01\0\0\0\0\0\0\0" + b"\x40\0\0\0\0\0\0\0" + b"\xff" * 64,  # one garbage message
])
def test_a_file_that_is_not_a_recording_is_one_error_naming_the_users_file(tmp_path, content):
    import tempfile

    path = tmp_path / "mine.rrd"
    path.write_bytes(content)
    with pytest.raises(RecordingError) as caught:
        read_recording(path)
    msg = str(caught.value)
    assert msg.startswith(f"{path}: cannot read this recording") and "\n" not in msg, msg
    assert tempfile.gettempdir() + os.sep + "mine." not in msg, msg  # not the copy read in its place
    assert path.read_bytes() == content

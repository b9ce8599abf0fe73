"""A full disk: the recording fails within seconds, naming its file and the OS error, and
keeps its partial name; a figure that cannot be written says which, and which were written;
an atomic write leaves neither its temporary file nor a half-written target.

The disk is a real one, full: a 2 MB tmpfs mounted for the test (root only; skipped where
mounting is not allowed) and filled to a few pages, or, where no mount is needed,
``/dev/full`` (every write fails with ENOSPC) behind the recording's partial name.
"""

import contextlib
import errno
import os
import shutil
import subprocess
import sys
import threading
import time
from concurrent.futures import Future

import numpy as np
import pytest
from uuv_mujoco_viz.figures import run_figures
from uuv_mujoco_viz.recording import RecordingError, RunRecorder, partial_path, read_recording

from uuv_mujoco.atomic import atomic_path
from uuv_mujoco.closed_loop import run
from uuv_mujoco.plant.model_file import hull_semi_axes
from uuv_mujoco.scenario import load_scenario

DEFAULT = load_scenario("default")
PAGE = 4096
#: the longest a failed recording may take to say so (its thread first imports rerun: about a second)
PROMPT_S = 15.0
#: beyond this the test gives up: the recording hangs
HANG_S = 60.0


class Disk:
    """A mounted tmpfs of ``size`` bytes at ``root``, filled on request."""

    def __init__(self, root):
        self.root = root

    def free(self) -> int:
        st = os.statvfs(self.root)
        return st.f_bavail * st.f_frsize

    def fill(self, leave: int = 0) -> None:
        """Fill the disk up (a write fails with ENOSPC), then give back ``leave`` bytes (whole pages)."""
        filler = self.root / "filler"
        fd = os.open(filler, os.O_WRONLY | os.O_CREAT, 0o600)
        try:
            with pytest.raises(OSError) as full:
                while True:
                    os.write(fd, b"\0" * (16 * PAGE))
            assert full.value.errno == errno.ENOSPC
            while True:  # the last pages, one at a time
                try:
                    os.write(fd, b"\0" * PAGE)
                except OSError:
                    break
            os.ftruncate(fd, max(0, os.fstat(fd).st_size - leave))
        finally:
            os.close(fd)
        assert abs(self.free() - leave) <= PAGE, (self.free(), leave)


@contextlib.contextmanager
def _tmpfs(root, options: str):
    """A tmpfs mounted at ``root`` (made) for the block, unmounted after it whatever happens;
    skips the test where mounting is not allowed."""
    if not sys.platform.startswith("linux") or os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a small tmpfs needs root on Linux (mount(8))")
    root.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(root)], capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip() or done.returncode}")
    try:
        yield root
    finally:
        if subprocess.run(["umount", str(root)], capture_output=True).returncode != 0:
            subprocess.run(["umount", "-l", str(root)], capture_output=True)  # still busy: detach it


@pytest.fixture
def disk(tmp_path):
    with _tmpfs(tmp_path / "disk", "size=2m,mode=0755") as root:
        yield Disk(root)


def _desired(sc):
    return np.array([sc.trajectory.sample(t)[0] for t in np.linspace(0.0, sc.duration, 101)])


def _record(path, sc, block_s=10.0, **kw):
    """Record ``sc`` into ``path`` as the command line does (``abort`` if the run raised).

    Returns a dict: ``error`` (what ``run``, ``finish`` or ``abort`` raised, if anything),
    ``where`` (``"rows"`` if the run itself raised, else ``"finish"``), ``abort`` (what
    ``abort`` raised then), ``written`` (``finish``'s path), ``elapsed_s`` (from the recorder's
    start), ``recording`` (the recorder's tasks) and ``worker`` (the recording thread running them). Fails the
    test if nothing came back within
    ``HANG_S``."""
    t0 = time.monotonic()
    rec = RunRecorder(path, sc, "mujoco", hull_semi_axes(sc.vehicle), _desired(sc), **kw)
    out = {"recording": rec._thread, "worker": rec._thread.worker}

    def go():
        try:
            try:
                res = run(sc, sink=rec, block_s=block_s)
            except RecordingError:
                out["where"] = "rows"
                try:
                    rec.abort()
                except RecordingError as exc:
                    out["abort"] = exc
                raise
            out["where"] = "finish"
            out["written"] = rec.finish(res)
        except Exception as exc:  # noqa: BLE001 - looked at by the test
            out["error"] = exc
        out["elapsed_s"] = time.monotonic() - t0

    worker = threading.Thread(target=go, daemon=True)
    worker.start()
    worker.join(HANG_S)
    if worker.is_alive():
        pytest.fail(f"the recording into a full disk hung: no answer within {HANG_S:g} s (so far: {out})")
    return out


class _Probe:
    """A task for a recording worker that is not a recording's: it runs and answers."""

    def run(self, fn, args, done):
        done.set_result(fn(*args))


def _check_failed_on_enospc(out, path):
    partial = partial_path(path)
    exc = out.get("error")
    assert exc is not None, f"the recording into a full disk did not fail: {out}"
    assert isinstance(exc, RecordingError), repr(exc)
    assert out["elapsed_s"] < PROMPT_S, f"it took {out['elapsed_s']:.1f} s to say so"
    msg = str(exc)
    assert str(partial) in msg and "No space left on device" in msg, msg
    assert exc.errno == errno.ENOSPC and exc.filename == str(partial), (exc.errno, exc.filename)
    assert not path.exists(), "a failed recording must not get its final name"
    assert os.path.lexists(partial), "what it wrote keeps its partial name"
    # the recording does not outlive its failure (a writer process once hung in rerun for ever):
    # it has let go of rerun's stream, of the file and of its worker, which is free and answers at once
    recording, worker = out["recording"], out["worker"]
    assert recording.closed and recording.worker is None, "the failed recording still holds its worker"
    assert recording._rec is None and recording._file is None, "the failed recording still holds rerun's stream"
    assert recording not in worker.recordings
    answer = Future()
    worker.tasks.put((_Probe(), lambda: threading.current_thread(), (), answer))
    assert answer.result(timeout=10.0) is worker.thread


@pytest.mark.parametrize("free", [0, PAGE])
def test_a_recording_into_a_full_disk_fails_within_seconds_naming_the_file(disk, free):
    """No room for the file's first write (the header, the blueprint and the static geometry,
    about 20 KB: ``free`` = 4 KB) or for anything at all (0). (With rerun's own file sink, a
    writer once waited there for ever, the run for ``ANSWER_TIMEOUT_S``.)"""
    disk.fill(leave=free)
    path = disk.root / "run.rrd"
    out = _record(path, DEFAULT.replace(duration=5.0))
    _check_failed_on_enospc(out, path)
    if out["where"] == "rows":
        assert str(out["abort"]) == str(out["error"])  # abort says it again


def test_a_disk_that_fills_during_the_run_stops_it_at_the_next_hand_over(disk):
    """Room for a few seconds of rows: the hand-over after the failed write raises (the run
    stops there), and ``abort`` says the same; the file keeps its partial name. Every block
    is handed over at once (``flush_every_s`` = 0): the 300 s run takes less than a second of
    wall time, the recorder's default hand-over interval."""
    disk.fill(leave=16 * PAGE)
    path = disk.root / "run.rrd"
    out = _record(path, DEFAULT.replace(duration=300.0), block_s=1.0, flush_every_s=0.0)
    _check_failed_on_enospc(out, path)
    assert out["where"] == "rows", "the run went on to its end after the recording had failed"
    assert str(out["abort"]) == str(out["error"])


def test_a_disk_that_fills_at_finish_leaves_a_partial_file_that_reads_back(disk):
    """Room for the first write but not for the whole stream at ``finish`` (a short run: all
    its rows come with the last block): ``finish`` fails naming the partial file, which keeps
    what fitted (the blueprint, the properties, the first rows) and reads back."""
    # 32 pages: the first write (blueprint, properties) and some rows fit, the whole stream
    # written again at finish does not; since the recording carries q, v and ω too (issue 18)
    # 16 pages held no row of the time series (24 and 48 pass as well)
    disk.fill(leave=32 * PAGE)
    path = disk.root / "run.rrd"
    out = _record(path, DEFAULT.replace(duration=5.0))
    _check_failed_on_enospc(out, path)
    assert out["where"] == "finish"
    back = read_recording(partial_path(path))
    assert back["complete"] is False and back["properties"]["run"]["scenario"] == "default"
    assert len(back["blueprint"]) == 7 and back["series"]


def test_a_recording_whose_file_is_dev_full_fails_within_seconds_naming_the_file(tmp_path, monkeypatch):
    """No mount needed: the partial name is opened as /dev/full, where every write fails with ENOSPC
    (not through a link at that name: the recorder refuses to write through one)."""
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full here")
    from uuv_mujoco_viz import recording

    path = tmp_path / "run.rrd"
    partial_path(path).touch()
    real_open = recording.open_output
    monkeypatch.setattr(recording, "open_output", lambda p, mode, *a: real_open(
        "/dev/full" if p == partial_path(path) else p, mode, *a))
    out = _record(path, DEFAULT.replace(duration=5.0))
    _check_failed_on_enospc(out, path)


@pytest.fixture(scope="module")
def short_run():
    return run(DEFAULT.replace(duration=2.0))


def test_a_figure_that_cannot_be_written_is_named_with_those_written_before_it(disk, short_run, tmp_path):
    sizes = [f.stat().st_size for f in run_figures(short_run, tmp_path)]
    assert sizes[2] > 2 * PAGE
    pages = sum(-(-s // PAGE) for s in sizes[:2])
    disk.fill(leave=(pages + 1) * PAGE)  # room for the first two figures and a page of the third
    with pytest.raises(OSError) as caught:
        run_figures(short_run, disk.root)
    exc = caught.value
    target = disk.root / "inputs.png"
    assert str(target) in str(exc) and "No space left on device" in str(exc), str(exc)
    assert exc.errno == errno.ENOSPC and exc.filename == str(target)
    assert type(exc).__name__ == "FigureError"
    assert exc.written == [disk.root / "trajectory.png", disk.root / "position_error.png"]
    # no temporary file, no half-written inputs.png; the figures written are whole
    assert sorted(p.name for p in disk.root.iterdir()) == ["filler", "position_error.png", "trajectory.png"]
    for f in exc.written:
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f.stat().st_size in sizes[:2]


def test_atomic_path_on_a_full_disk_leaves_no_temporary_and_the_old_target(disk):
    keep = disk.root / "summary.json"
    keep.write_text('{"old": true}\n')
    disk.fill(leave=2 * PAGE)
    for target in (keep, disk.root / "new.json"):
        with pytest.raises(OSError) as caught:
            with atomic_path(target) as tmp:
                with open(tmp, "wb") as f:
                    f.write(b"x" * (8 * PAGE))
        exc = caught.value
        # the write's own error names no file: it is said again naming the target, not the temporary file
        assert exc.errno == errno.ENOSPC and exc.filename == str(target), (exc.errno, exc.filename)
        assert str(target) in str(exc) and "No space left on device" in str(exc)
    assert sorted(p.name for p in disk.root.iterdir()) == ["filler", "summary.json"]
    assert keep.read_text() == '{"old": true}\n'
    assert disk.free() >= 2 * PAGE  # the temporary files' pages were given back


def test_atomic_path_without_an_inode_left_names_the_target(tmp_path):
    """No room for even an empty temporary file: the error names the target."""
    with _tmpfs(tmp_path / "inodes", "size=1m,nr_inodes=4") as root:
        n = 0
        with pytest.raises(OSError) as full:
            while True:
                (root / f"f{n}").touch()
                n += 1
        assert full.value.errno == errno.ENOSPC and n >= 1
        target = root / "summary.json"
        with pytest.raises(OSError) as caught:
            with atomic_path(target) as tmp:
                tmp.write_text("{}")
        assert caught.value.errno == errno.ENOSPC and caught.value.filename == str(target)
        assert sorted(p.name for p in root.iterdir()) == [f"f{i}" for i in range(n)]


@pytest.mark.parametrize("record", [True, False])
def test_the_command_on_a_full_disk_fails_within_seconds_naming_the_file(disk, tmp_path, record):
    """`uuv-mujoco run` into a full disk: a non-zero exit within seconds, one line naming the file
    that could not be written, no run.rrd, nothing half-written under a final name."""
    disk.fill(leave=PAGE)
    out = disk.root / "o"
    cmd = [sys.executable, "-m", "uuv_mujoco.cli", "run", "default", "--out", str(out)]
    t0 = time.monotonic()
    proc = subprocess.run(cmd + ([] if record else ["--no-record"]), capture_output=True, text=True, timeout=300)
    elapsed = time.monotonic() - t0
    assert proc.returncode != 0 and elapsed < 60.0, (proc.returncode, elapsed, proc.stderr)
    errors = [line for line in proc.stderr.splitlines() if line.startswith("uuv-mujoco: error")]
    assert errors and "No space left on device" in errors[0] and str(out) in errors[0], proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    assert not (out / "run.rrd").exists()
    assert not any(p.name.startswith(".tmp") or p.name.endswith(".tmp") for p in out.iterdir()), list(out.iterdir())

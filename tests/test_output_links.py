"""Outputs never follow links: a symbolic link planted at any name a command writes into its
output folder (the lock, a run's recording, figures and summary, a study's row log, tables and
figures, compare's figure and JSON) is refused with one line naming it, exit 2, and the file it
points to is left as it was; the files opened in place refuse a link planted after the check
(``O_NOFOLLOW``); an atomic write replaces a link, never its target; an output folder that is
itself a link is resolved once.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import tomllib
from pathlib import Path

import pytest

from uuv_mujoco.atomic import atomic_path
from uuv_mujoco.cli import main
from uuv_mujoco.outputs import (COMPARE_OUTPUTS, LOCK_NAME, RUN_OUTPUTS, STUDY_OUTPUTS, OutputLink, claim,
                                open_output)
from uuv_mujoco.scenario import builtin_scenarios

pytestmark = pytest.mark.skipif(not hasattr(os, "symlink") or os.name == "nt",
                                reason="symbolic links need privileges on Windows")

#: what the outside file holds: it must hold exactly this afterwards
PRECIOUS = b"someone else's data\n"


def _cli(argv) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    return rc, out.getvalue(), err.getvalue()


def _plant(folder: Path, name: str, outside: Path, dangling: bool = False) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    if not dangling:
        outside.write_bytes(PRECIOUS)
    (folder / name).symlink_to(outside)


def _refused_naming(rc: int, err: str, link: Path) -> None:
    lines = [line for line in err.splitlines() if line.strip()]
    assert rc == 2 and len(lines) == 1, (rc, err)
    assert lines[0].startswith("uuv-mujoco: error: ") and str(link) in lines[0] and "symbolic link" in lines[0], err


@pytest.fixture(scope="module")
def short_scenario(tmp_path_factory) -> Path:
    doc = builtin_scenarios()["default"].read_text()
    assert tomllib.loads(doc)["duration"] > 0.2
    path = tmp_path_factory.mktemp("scenario") / "short.toml"
    path.write_text("\n".join("duration = 0.2" if line.startswith("duration") else line for line in doc.splitlines()))
    return path


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("study") / "tiny.toml"
    path.write_text('name = "tiny"\nbase = "default"\nruns = 1\nseed = 1\nduration = 0.1\n')
    return path


@pytest.mark.parametrize("name", [*RUN_OUTPUTS, LOCK_NAME])
def test_run_refuses_a_link_at_each_of_its_output_names(tmp_path, short_scenario, name):
    folder, outside = tmp_path / "o", tmp_path / "elsewhere.dat"
    _plant(folder, name, outside)
    rc, _, err = _cli(["run", str(short_scenario), "--out", str(folder), "--json"])
    _refused_naming(rc, err, folder / name)
    assert outside.read_bytes() == PRECIOUS
    assert (folder / name).is_symlink()  # not removed as a stale output either


@pytest.mark.parametrize("name", [*STUDY_OUTPUTS, LOCK_NAME])
def test_study_refuses_a_link_at_each_of_its_output_names(tmp_path, tiny_study, name):
    folder, outside = tmp_path / "o", tmp_path / "elsewhere.dat"
    _plant(folder, name, outside)
    rc, _, err = _cli(["study", str(tiny_study), "--out", str(folder), "--workers", "1"])
    _refused_naming(rc, err, folder / name)
    assert outside.read_bytes() == PRECIOUS
    assert sorted(p.name for p in folder.iterdir()) == [name]  # nothing computed, nothing written


@pytest.mark.parametrize("name", COMPARE_OUTPUTS)
def test_compare_refuses_a_link_at_each_of_its_output_names_before_it_computes(tmp_path, name):
    folder, outside = tmp_path / "o", tmp_path / "elsewhere.dat"
    _plant(folder, name, outside)
    rc, _, err = _cli(["compare", "--duration", "0.1", "--out", str(folder)])
    _refused_naming(rc, err, folder / name)
    assert outside.read_bytes() == PRECIOUS


def test_a_dangling_link_is_refused_and_nothing_is_created_where_it_points(tmp_path, tiny_study):
    folder, outside = tmp_path / "o", tmp_path / "would-be-created.jsonl"
    _plant(folder, "rows.jsonl", outside, dangling=True)
    rc, _, err = _cli(["study", str(tiny_study), "--out", str(folder), "--workers", "1"])
    _refused_naming(rc, err, folder / "rows.jsonl")
    assert not outside.exists()


@pytest.mark.parametrize("lines", [0, 1])
def test_the_row_log_refuses_a_link_through_the_api_too(tmp_path, tiny_study, lines):
    """run_study without the command's claim (the issue's case: an empty and a one-line target)."""
    from uuv_mujoco.study import StudyError, load_study, run_study

    outside = tmp_path / "elsewhere.jsonl"
    content = b"" if lines == 0 else b'{"keep": "me"}\n'
    (tmp_path / "o").mkdir()
    outside.write_bytes(content)
    (tmp_path / "o" / "rows.jsonl").symlink_to(outside)
    with pytest.raises(StudyError, match="rows.jsonl is a symbolic link"):
        run_study(load_study(tiny_study), tmp_path / "o", workers=1)
    assert outside.read_bytes() == content


def test_a_link_planted_after_the_check_is_refused_at_the_open(tmp_path):
    outside = tmp_path / "elsewhere"
    outside.write_bytes(PRECIOUS)
    (tmp_path / "f").symlink_to(outside)
    for mode in ("rb", "r+b", "wb", "ab"):
        with pytest.raises(OutputLink) as caught:
            open_output(tmp_path / "f", mode)
        assert caught.value.filename == str(tmp_path / "f") and str(outside) in str(caught.value)
    assert outside.read_bytes() == PRECIOUS


def test_the_recorder_refuses_a_link_at_its_partial_or_final_name(tmp_path):
    import numpy as np
    from uuv_mujoco_viz.recording import RecordingError, RunRecorder, partial_path

    from uuv_mujoco.scenario import load_scenario

    sc = load_scenario("default")
    outside = tmp_path / "elsewhere"
    outside.write_bytes(PRECIOUS)
    for link in (tmp_path / "a.rrd", partial_path(tmp_path / "b.rrd")):
        link.symlink_to(outside)
        target = tmp_path / ("a.rrd" if link.name == "a.rrd" else "b.rrd")
        with pytest.raises(RecordingError, match="is a symbolic link"):
            RunRecorder(target, sc, "mujoco", (1.0, 0.5, 0.5), np.zeros((2, 3)))
    assert outside.read_bytes() == PRECIOUS


def test_an_atomic_write_replaces_a_link_never_its_target(tmp_path):
    outside = tmp_path / "elsewhere"
    outside.write_bytes(PRECIOUS)
    (tmp_path / "out.json").symlink_to(outside)
    with atomic_path(tmp_path / "out.json") as tmp:
        tmp.write_text("{}\n")
    assert not (tmp_path / "out.json").is_symlink() and (tmp_path / "out.json").read_text() == "{}\n"
    assert outside.read_bytes() == PRECIOUS


def test_an_output_folder_that_is_a_link_is_resolved_once(tmp_path, short_scenario):
    real = tmp_path / "big-disk" / "runs"
    real.mkdir(parents=True)
    (tmp_path / "out").symlink_to(real, target_is_directory=True)
    with claim(tmp_path / "out") as folder:
        assert folder == Path(os.path.realpath(real))
    with claim(tmp_path / "plain") as folder:  # no link: the folder as given
        assert folder == tmp_path / "plain"
    rc, out, err = _cli(["run", str(short_scenario), "--out", str(tmp_path / "out"), "--json", "--no-record"])
    assert rc == 0, err
    summary = json.loads(out)
    assert Path(summary["outputs"]["summary"]).parent == Path(os.path.realpath(real))
    assert (real / "summary.json").is_file() and (tmp_path / "out").is_symlink()

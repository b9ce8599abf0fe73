"""Shared fixtures: model files written to a temporary folder with one change each."""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

import pytest

from uuv_mujoco.plant.model_file import MODELS_DIR

# The recorder sets mimalloc's options (viz/recording.py ALLOCATOR_OPTIONS) before it first
# imports rerun; mimalloc reads them once, when rerun's library loads. A test process imports
# rerun from many places (a test file may import it directly before any recording), so the
# options are set here, before any of them: tests/test_recorder_memory.py then measures the
# recorder as a run of the command has it, whatever ran before it in the same worker.
from uuv_mujoco_viz.recording import ALLOCATOR_OPTIONS  # noqa: E402  (imports no rerun)

for _name, _value in ALLOCATOR_OPTIONS.items():
    os.environ.setdefault(_name, _value)


@pytest.fixture
def edited_model(tmp_path):
    """``edited_model(vehicle, (old, new), ...)``: a copy of a preset with text replacements.

    Returns the path of the copied ``scene.xml``. Fails the test if an ``old`` does not occur,
    so a test cannot pass by editing nothing. With ``regex=True`` each ``old`` is a pattern.
    """
    count = [0]

    def make(vehicle: str, *edits: tuple[str, str], regex: bool = False) -> Path:
        count[0] += 1
        dst = tmp_path / f"{count[0]}" / vehicle
        shutil.copytree(MODELS_DIR / vehicle, dst)
        f = dst / f"{vehicle}.xml"
        text = f.read_text()
        for old, new in edits:
            edited = re.sub(old, new, text) if regex else text.replace(old, new)
            assert edited != text, f"the edit {old!r} -> {new!r} changed nothing in {f}"
            text = edited
        f.write_text(text)
        return dst / "scene.xml"

    return make

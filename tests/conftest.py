"""Shared fixtures: model files written to a temporary folder with one change each."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from uuv_mujoco.plant.model_file import MODELS_DIR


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

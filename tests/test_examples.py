"""The scripts in examples/ run, from a folder of their own, and show what they say they show.

Each script is run in a subprocess with this interpreter, the working directory a temporary
folder (so nothing depends on being started from the repository), and exits 0 only if its own
checks hold; the test also looks for the line that states the result. The whole file takes about
20-30 s: every script runs its full duration except ``read_recording.py`` (shortened) and the second
``step_plant.py`` run.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
TIMEOUT_S = 120


def _run(args, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONIOENCODING="utf-8")
    return subprocess.run(args, cwd=cwd, capture_output=True, text=True, encoding="utf-8", env=env,
                          timeout=TIMEOUT_S)


def _script(name: str, *args: str, cwd: Path) -> str:
    proc = _run([sys.executable, str(EXAMPLES / name), *args], cwd)
    assert proc.returncode == 0, f"{name} {' '.join(args)} exited {proc.returncode}:\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


def _ok_line(out: str) -> str:
    lines = [line for line in out.splitlines() if line.startswith(("OK:", "FAILED:"))]
    assert len(lines) == 1, out
    assert lines[0].startswith("OK:"), out
    assert "NOT" not in lines[0], out
    return lines[0]


def test_pd_controller_tracks_default(tmp_path):
    out = _script("pd_controller.py", cwd=tmp_path)  # the full 60 s, about 2 s
    line = _ok_line(out)
    assert "final ‖e_p‖" in line and "< 0.01 m" in line  # p_d has stopped: the final error is checked
    assert "theorem1: not applicable" in out and "bound_holds: None" in out


def test_pd_controller_short_run_checks_tracking_only(tmp_path):
    line = _ok_line(_script("pd_controller.py", "--duration", "12", cwd=tmp_path))
    assert "max ‖e_p‖" in line and "final ‖e_p‖" not in line  # still moving at 12 s


def test_own_controller_side_by_side(tmp_path):
    out = _script("own_controller.py", cwd=tmp_path)
    line = _ok_line(out)
    assert "Theorem 1 applicable, bound holds" in line
    assert "Theorem 1 not applicable, bound_holds None" in line
    assert "both final errors < 0.02 m" in line
    for row in ("final ‖e_p‖ (m)", "max ‖e_p‖ (m)", "settling time (s)", "peak |u1| (N)", "peak |u2| (N m)"):
        assert row in out


def test_own_vehicle(tmp_path):
    out = _script("own_vehicle.py", cwd=tmp_path)  # the full 40 s closed loop and 5 s open loop
    line = _ok_line(out)
    assert "the file's hull semi-axes are the computed ones" in line
    assert "compiled M_A = intended M_A" in line
    assert "the run completed, bound (42) holds" in line
    assert "max position difference" in line
    assert "an example, not a real vehicle" in out


def test_own_vehicle_files():
    scene = (EXAMPLES / "my_vehicle" / "scene.xml").read_text()
    assert '<include file="my_vehicle.xml"/>' in scene
    assert "passive callback" in scene and "MujocoPlant" in scene
    assert "NOT A REAL VEHICLE" in (EXAMPLES / "my_vehicle" / "my_vehicle.xml").read_text()
    assert 'vehicle = "my_vehicle/scene.xml"' in (EXAMPLES / "my_vehicle.toml").read_text()


@pytest.mark.parametrize("args", [(), ("--duration", "10", "--timestep", "0.005", "--log-period", "0.05")],
                         ids=["default", "2-steps-per-update"])
def test_step_plant_matches_run_bit_for_bit(tmp_path, args):
    out = _script("step_plant.py", *args, cwd=tmp_path)
    assert "identical to the loop's, bit for bit" in _ok_line(out)
    assert "max |um.run − loop|: t 0, x 0, u1 0, u2 0" in out


def test_read_recording(tmp_path):
    out = _script("read_recording.py", "--duration", "5", "--out", str(tmp_path / "rec"), cwd=tmp_path)
    line = _ok_line(out)
    assert "the file's final ‖e_p‖ is the run's" in line
    assert (tmp_path / "rec" / "run.rrd").is_file()
    assert "e_p_body_m/norm" in out and "time_s" in out


def _cli() -> str | None:
    beside = Path(sys.executable).with_name("uuv-mujoco")
    return str(beside) if beside.is_file() else shutil.which("uuv-mujoco")


@pytest.mark.skipif(_cli() is None, reason="the uuv-mujoco command is not installed")
def test_cli_runs_pd_toml_from_anywhere(tmp_path):
    proc = _run([_cli(), "run", str(EXAMPLES / "pd.toml"), "--trust-code", "--json", "--no-record", "--out",
                 str(tmp_path / "o")],
                tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    s = json.loads(proc.stdout)
    assert s["status"] == "completed"
    assert "PD" in s["controller"] and "pd_controller" in s["controller"]
    assert s["theorem1"].startswith("not applicable")
    assert s["bound_holds"] is None and s["assumptions_hold"] is None
    assert s["final_position_error_m"] < 0.01
    assert s["peak_u1_N"] <= 140.0 and s["peak_u2_Nm"] <= 20.0
    assert (tmp_path / "o" / "summary.json").is_file() and not (tmp_path / "o" / "run.rrd").exists()

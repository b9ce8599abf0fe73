"""The README's contract: its test command is what CI runs, it is a short front page whose links
and pictures exist, and its example runs and prints what its comments say. (What moved to the
documentation site is checked by tests/test_docs.py.)"""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: the README is the front page: what it is, a picture, the two commands, an example, links
MAX_README_LINES = 120


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    block = re.search(r"```sh\n(.*?)```", readme, re.S).group(1)
    commands = [line for line in block.splitlines() if line and not line.startswith("#")]
    assert commands == ["bash scripts/run.sh", "bash scripts/test.sh"], commands
    assert "bash scripts/test.sh" in (ROOT / ".ci" / "run").read_text()


def test_readme_is_short_and_its_sections_links_and_pictures_exist():
    readme = (ROOT / "README.md").read_text()
    headings = re.findall(r"^## (.+)$", readme, re.M)
    assert len(headings) == len(set(headings)), headings
    assert len(readme.splitlines()) <= MAX_README_LINES
    pictures = re.findall(r"\]\((docs/img/[^)]+)\)", readme)
    assert pictures, "the README shows no picture"
    for img in pictures:
        assert (ROOT / img).is_file(), img
    pages = re.findall(r"\]\((docs/[^)]+\.md)\)", readme)
    for page in pages:
        assert (ROOT / page).is_file(), page
    # every page of the site's navigation is linked from the README, but the home page, the API
    # reference and the generated results pages (reached through docs/results.md)
    nav = set(re.findall(r":\s*([\w-]+\.md)$", (ROOT / "mkdocs.yml").read_text(), re.M)) - {"index.md", "api.md"}
    linked = {Path(p).name for p in pages}
    assert nav and nav <= linked, sorted(nav - linked)


def test_the_readme_python_example_runs_and_says_what_it_claims(tmp_path):
    """The API example, run as a user would (a fresh interpreter, outside the repository)."""
    import subprocess
    import sys

    readme = (ROOT / "README.md").read_text()
    block = re.search(r"```python\n(.*?)```", readme, re.S).group(1)
    script = tmp_path / "example.py"
    script.write_text(block + "\nprint(len(df), list(df.columns)[:3])\n")
    proc = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert float(lines[0]) == pytest.approx(0.5 / 50.0, abs=5e-5), lines  # δ1/α of default, as the comment says
    assert lines[1].startswith("not applicable: Theorem 1 is about the paper's law"), lines
    assert lines[2] == "501 ['time_s', 'position_m/x', 'position_m/y']", lines

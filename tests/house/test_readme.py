"""Every code block of the README runs as it stands, in a fresh folder holding examples/:
Python blocks as scripts, shell blocks line by line (installs, the test run itself and the
benchmark left out: they are the CI's and the benchmark's own job)."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text()
BLOCKS = re.findall(r"^```(python|sh)\n(.*?)^```", README, re.S | re.M)
SKIP = ("pip install", "python scripts/", "python -m pytest")


@pytest.fixture()
def folder(tmp_path):
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    return tmp_path


def test_the_readme_has_runnable_blocks():
    assert any(lang == "python" for lang, _ in BLOCKS) and any(lang == "sh" for lang, _ in BLOCKS)


@pytest.mark.parametrize("index", [i for i, (lang, _) in enumerate(BLOCKS) if lang == "python"])
def test_python_block_runs(folder, index):
    code = BLOCKS[index][1]
    r = subprocess.run([sys.executable, "-c", code], cwd=folder, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"README block {index}:\n{code}\n--- stderr:\n{r.stderr[-3000:]}"


def _commands():
    for i, (lang, code) in enumerate(BLOCKS):
        if lang != "sh":
            continue
        for line in code.splitlines():
            parts = [p.strip() for p in line.split("&&")]
            for cmd in parts:
                if cmd and not cmd.startswith("#") and not cmd.startswith(SKIP):
                    yield pytest.param(cmd, id=f"block{i}:{cmd[:40]}")


@pytest.mark.parametrize("command", list(_commands()))
def test_shell_line_runs(folder, command):
    exe = Path(sys.executable).parent
    cmd = command.replace("propgeo ", f"{exe / 'propgeo'} ", 1) if command.startswith("propgeo ") else command
    r = subprocess.run(cmd, shell=True, cwd=folder, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"{command}\n--- stdout:\n{r.stdout[-2000:]}\n--- stderr:\n{r.stderr[-2000:]}"

"""Every code block of the README runs as it stands, in a fresh folder holding examples/:
Python blocks as scripts, shell blocks line by line (installs, the test run itself and the
benchmark left out: they are the CI's and the benchmark's own job)."""

import math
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


NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
PRINTS = re.compile(r"^(\s*)print\((.*)\)\s*# prints: (.*)$")


def _spec(text: str) -> list[str]:
    """The numbers a ``# prints:`` comment promises, up to its words in parentheses: a number
    (the output rounds to it, to the digits written) or ``<X`` (its size is below X)."""
    text = re.split(r"\s\((?=[A-Za-z])", text)[0]
    return re.findall(rf"<{NUMBER}|{NUMBER}", text)


def _keeps(promise: str, value: float) -> bool:
    if promise.startswith("<"):
        return abs(value) < float(promise[1:])
    mantissa = promise.lstrip("+-").split("e")[0].split("E")[0]
    digits = len(mantissa.replace(".", "").lstrip("0")) or 1
    x = float(promise)
    step = 10.0 ** (math.floor(math.log10(abs(x))) - digits + 1) if x else 10.0 ** -digits
    return abs(value - x) <= 0.5 * step * (1 + 1e-9)


def _marked(code: str) -> tuple[str, dict[int, list[str]]]:
    """The block with each ``print(...)  # prints: ...`` line tagged, and the promises by tag."""
    lines, promises = [], {}
    for line in code.splitlines():
        m = PRINTS.match(line)
        if m:
            k = len(promises)
            promises[k] = _spec(m.group(3))
            line = f"{m.group(1)}print('@@{k}', {m.group(2)})"
        lines.append(line)
    return "\n".join(lines) + "\n", promises


@pytest.mark.parametrize("index", [i for i, (lang, _) in enumerate(BLOCKS) if lang == "python"])
def test_python_block_runs_and_prints_what_its_comments_say(folder, index):
    code, promises = _marked(BLOCKS[index][1])
    r = subprocess.run([sys.executable, "-c", code], cwd=folder, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"README block {index}:\n{code}\n--- stderr:\n{r.stderr[-3000:]}"
    printed = {int(l.split()[0][2:]): l.split(None, 1)[1] for l in r.stdout.splitlines() if l.startswith("@@")}
    for k, promise in promises.items():
        assert k in printed, f"README block {index}: the line promising {promise} printed nothing"
        got = [float(x) for x in re.findall(NUMBER, printed[k])]
        assert len(got) == len(promise) and all(_keeps(p, g) for p, g in zip(promise, got)), \
            f"README block {index}: promised {' '.join(promise)}, printed {printed[k]}"


def test_the_promises_are_checked():
    assert _keeps("10.25", 10.2504) and not _keeps("10.25", 10.2551) and _keeps("<1e-12", -3e-13)
    assert not _keeps("<1e-12", 2e-12) and _spec("1.5 (6, 3) <1e-9 (ours: 2 of them)") == ["1.5", "6", "3", "<1e-9"]
    assert sum(len(_marked(c)[1]) for lang, c in BLOCKS if lang == "python") >= 8  # the README makes promises


def test_no_block_writes_into_the_checkout():
    """Outputs of the examples go to a temporary folder, never beside the user's files."""
    for lang, code in BLOCKS:
        for line in code.splitlines():
            if line.startswith(("pip install", "python -m pytest")) or line.strip().startswith("#"):
                continue
            assert not re.search(r"(-o|--out|\.save\()\s*\(?[\"']?(?!\$\{TMPDIR)[\w.]+\.(step|npz|vtu)", line), line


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


def test_the_example_test_file_runs_under_pytest(tmp_path):
    """The README's complete test file for the snapshot plugin: the first run passes and says it
    created the snapshots, the second passes against them and writes nothing."""
    (code,) = [c for lang, c in BLOCKS if lang == "python" and "def test_" in c and "propgeo_snapshot" in c]
    (tmp_path / "test_bracket.py").write_text(code)
    args = [sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-p", "no:xdist", "-q", "test_bracket.py"]
    first = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert first.returncode == 0 and "3 passed" in first.stdout, first.stdout[-3000:]
    assert first.stdout.count("propgeo: snapshot created: ") == 2
    again = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0 and "3 passed" in again.stdout and "propgeo: snapshot" not in again.stdout

"""Never silent on a terminal: a command that waits on a long step redraws its line on stderr
(a pseudo-terminal) at least every 2 s; the wait is injected (PROPGEO_FAULT=slow:NAME), not
hoped for. Off a terminal the same command writes nothing to stderr."""

import os
import pty
import re
import select
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BOX = ROOT / "reference" / "box_twin.step"


def _run_on_a_terminal(args, env):
    """The command's stderr read through a pseudo-terminal: [(seconds since start, bytes)]."""
    master, slave = pty.openpty()
    t0 = time.perf_counter()
    proc = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=slave, env=env)
    os.close(slave)
    chunks = []
    try:
        while True:
            ready, _, _ = select.select([master], [], [], 0.2)
            if ready:
                try:
                    data = os.read(master, 4096)
                except OSError:  # the child closed its end
                    break
                if not data:
                    break
                chunks.append((time.perf_counter() - t0, data))
            elif proc.poll() is not None:
                break
            if time.perf_counter() - t0 > 120:
                proc.kill()
                pytest.fail("the command did not end")
    finally:
        os.close(master)
    out = proc.stdout.read()
    proc.wait()
    return proc.returncode, out, chunks, time.perf_counter() - t0


@pytest.mark.parametrize("command", [["props"], ["compare", None]], ids=["props", "compare"])
def test_a_slow_step_is_shown_at_least_every_two_seconds(tmp_path, command):
    slow = tmp_path / "slow_box.step"
    slow.write_bytes(BOX.read_bytes())
    args = [sys.executable, "-m", "propgeo_occ.cli", command[0], str(slow)] + ([str(BOX)] if len(command) > 1 else [])
    env = dict(os.environ, PROPGEO_FAULT="slow:slow_box")
    env.pop("PROPGEO_PROGRESS", None)
    code, out, chunks, _ = _run_on_a_terminal(args, env)
    assert code == 0, out[-2000:]
    text = b"".join(d for _, d in chunks).decode(errors="replace")
    assert f"propgeo {command[0]}" in text and "reading slow_box.step" in text
    # the line is redrawn while the injected 5 s step runs, its elapsed time read on the
    # command's own clock (no wall-clock figure of this test's: a busy machine cannot fail it)
    shown = [int(x) for x in re.findall(r"reading slow_box\.step[^,]*, elapsed (\d+) s", text)]
    assert len(shown) >= 2 and shown == sorted(shown) and max(shown) >= 4, shown
    assert out.strip()  # the results still go to stdout, apart from the progress


def test_the_ticker_redraws_every_half_second(monkeypatch):
    """The mechanism behind "never silent": the innermost running line is redrawn every TICK
    seconds (0.5, well inside the 2 s promised), counted on an injected sleep, not on a clock."""
    from propgeo_occ import progress

    assert progress.TICK <= 0.5
    drawn, naps = [], []

    class Line:
        def redraw(self):
            drawn.append(len(naps))

    def nap(seconds):
        naps.append(seconds)
        if len(naps) > 6:
            raise SystemExit  # out of the ticker's endless loop

    monkeypatch.setattr(progress.time, "sleep", nap)
    monkeypatch.setattr(progress, "_shown", [Line()])
    with pytest.raises(SystemExit):
        progress._tick()
    assert naps == [progress.TICK] * 7 and drawn == [1, 2, 3, 4, 5, 6]


def test_off_a_terminal_nothing_goes_to_stderr(tmp_path):
    slow = tmp_path / "slow_box.step"
    slow.write_bytes(BOX.read_bytes())
    env = dict(os.environ, PROPGEO_FAULT="slow:slow_box")
    env.pop("PROPGEO_PROGRESS", None)
    r = subprocess.run([sys.executable, "-m", "propgeo_occ.cli", "props", str(slow), "--json"], capture_output=True,
                       text=True, env=env, timeout=120)
    assert r.returncode == 0 and r.stderr == "", r.stderr


def test_the_eta_climbs_over_readings_instead_of_jumping(monkeypatch):
    """Three quick items then one slow one: the shown ETA moves at most 2× (less the time
    passed) from one reading to the next."""
    from propgeo_occ import progress

    clock = [0.0]
    monkeypatch.setattr(progress.time, "perf_counter", lambda: clock[0])
    bar = progress.Progress(10, "files", enabled=False)
    shown = []
    for k, step in enumerate([1, 1, 1, 40, 1, 1, 1, 1, 1]):
        clock[0] += step
        bar.update(work=1)
        shown.append((clock[0], bar.eta()))
    for (t0, a), (t1, b) in zip(shown, shown[1:]):
        ref = max(a - (t1 - t0), 0.5)
        assert ref / 2.0 - 1e-9 <= b <= ref * 2.0 + 1e-9
    assert shown[0][1] == pytest.approx(9.0)  # the first reading is the measured rate itself

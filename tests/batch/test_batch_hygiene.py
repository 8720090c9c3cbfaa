"""Batch hygiene (issue 14): workers never outlive their run or their time limit, environment
failures are retried, results are keyed on the code that computed them, identical copies keep
one row each, runs sharing a store split the work, odd folder entries get rows, OOM is named."""

import json
import os
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from propgeo_occ.batch import store as store_module
from propgeo_occ.batch.run import run_batch
from propgeo_occ.batch.store import Store, code_fingerprint, file_hash, result_key
from propgeo_occ.batch.worker import EXIT_OVERTIME
from propgeo_occ.cli import main
from propgeo_occ.settings import BatchSettings

REF = Path(__file__).resolve().parents[2] / "reference"
FAST = dict(mesh=False, thumbnails=False, progress=False)


def _boxes(d: Path, *names: str) -> list[Path]:
    d.mkdir(parents=True, exist_ok=True)
    text = (REF / "box_twin.step").read_text()
    out = []
    for name in names:  # distinct contents (the name is in the header)
        p = d / f"{name}.step"
        p.write_text(text.replace("FILE_NAME('", f"FILE_NAME('{name}", 1))
        out.append(p)
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")  # a zombie has stopped running


def _parent(pid: int) -> int | None:
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
    except (OSError, ValueError, IndexError):
        return None


def _descendants(pid: int) -> list[int]:
    kids = {}
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                ppid = int((p / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
            kids.setdefault(ppid, []).append(int(p.name))
    out, todo = [], [pid]
    while todo:
        for k in kids.get(todo.pop(), []):
            out.append(k)
            todo.append(k)
    return out


def test_workers_die_with_a_killed_run(tmp_path):
    """kill -9 of the run while its worker hangs on a file (for an hour, injected): the worker
    dies with it (the kernel's PR_SET_PDEATHSIG). The wait is a generous bound, not a speed check."""
    _boxes(tmp_path / "in", "hang_me")
    mark = tmp_path / "hanging"
    env = dict(os.environ, PROPGEO_FAULT="hang:hang_me", PROPGEO_FAULT_MARK=str(mark))
    run = subprocess.Popen([sys.executable, "-m", "propgeo_occ.cli", "validate", str(tmp_path / "in"), "--timeout", "300",
                            "--report", str(tmp_path / "rep"), "--workers", "1", "--quiet", "--no-mesh", "--no-thumbnails"],
                           env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline, workers = time.time() + 60, []
    while time.time() < deadline and not workers:
        # the run's own workers: its direct children (a worker's short-lived helpers, forked
        # while it imports its libraries, carry its command line until they exec)
        workers = [p for p in _descendants(run.pid) if _parent(p) == run.pid
                   and "propgeo_occ.batch.worker" in Path(f"/proc/{p}/cmdline").read_text()]
        time.sleep(0.2)
    assert workers, "the run started a worker"
    while not mark.exists() and time.time() < deadline:  # the worker says when it is inside the file
        time.sleep(0.05)
    assert mark.exists(), "the worker reached the file"
    assert all(_alive(w) for w in workers)
    run.kill()
    run.wait()
    t0 = time.time()
    while any(_alive(w) for w in workers) and time.time() - t0 < 60:
        time.sleep(0.05)
    assert not any(_alive(w) for w in workers), "a worker outlived its run"


def test_a_worker_stops_itself_past_its_time_limit(tmp_path):
    """Nobody kills it: the worker's own watchdog ends a task past MARGIN × timeout + GRACE."""
    (path,) = _boxes(tmp_path, "hang_me")
    env = dict(os.environ, PROPGEO_FAULT="hang:hang_me")
    w = subprocess.Popen([sys.executable, "-m", "propgeo_occ.batch.worker"], stdin=subprocess.PIPE,
                         stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env)
    timeout = 1.0
    w.stdin.write(json.dumps({"id": "k", "path": str(path), "settings": {}, "timeout": timeout}).encode() + b"\n")
    w.stdin.flush()
    # the file hangs for an hour (injected): only the worker's own watchdog ends it, and its
    # exit status says so; the wait is a generous hang bound, not a speed check
    code = w.wait(timeout=120)
    assert code == EXIT_OVERTIME, code


def test_environment_failures_are_retried_and_no_retry_keeps_them(tmp_path, monkeypatch, capsys):
    _boxes(tmp_path / "in", "hang_me", "crash_me", "fine")
    # the time-out is injected (the worker exits as its own watchdog does), so the good file has
    # all the time it needs: no limit in this test depends on the machine's speed
    args = ["validate", str(tmp_path / "in"), "--report", str(tmp_path / "rep"), "--quiet", "--json", "--no-mesh",
            "--no-thumbnails", "--workers", "2", "--timeout", "300"]
    monkeypatch.setenv("PROPGEO_FAULT", "overtime:hang_me,crash:crash_me")
    main(args)
    first = json.loads(capsys.readouterr().out)
    assert first["computed"] == 3 and first["statuses"] == {"crashed": 1, "timed out": 1, "ok": 1}
    main(args + ["--no-retry"])  # kept as they were
    kept = json.loads(capsys.readouterr().out)
    assert kept["computed"] == 0 and kept["reused"] == 3 and kept["statuses"] == first["statuses"]
    monkeypatch.delenv("PROPGEO_FAULT")
    main(args)  # the faults gone: the failures are computed again, the pass is not
    again = json.loads(capsys.readouterr().out)
    assert again["computed"] == 2 and again["reused"] == 1 and again["statuses"] == {"ok": 3}
    main(args)
    assert json.loads(capsys.readouterr().out)["computed"] == 0  # geometry results stay cached


def test_results_are_keyed_on_the_code_fingerprint(tmp_path, monkeypatch):
    _boxes(tmp_path / "in", "a", "b")
    rep = tmp_path / "rep"
    s = run_batch([tmp_path / "in"], BatchSettings(workers=1, **FAST), report_dir=rep)
    assert s.computed == 2 and s.code == code_fingerprint() and len(s.code) == 16
    assert run_batch([tmp_path / "in"], BatchSettings(workers=1, **FAST), report_dir=rep).computed == 0
    monkeypatch.setattr(store_module, "_FINGERPRINT", "0123456789abcdef")  # the code changed
    s = run_batch([tmp_path / "in"], BatchSettings(workers=1, **FAST), report_dir=rep)
    assert s.computed == 2 and s.code == "0123456789abcdef"
    assert "0123456789abcdef" in (rep / "report.md").read_text() and "0123456789abcdef" in (rep / "report.html").read_text()
    assert json.loads((rep / "report.json").read_text())["summary"]["code fingerprint (results are keyed on it)"] == s.code


def test_identical_copies_keep_one_row_per_path(tmp_path, capsys):
    (a,) = _boxes(tmp_path / "in", "a")
    b = tmp_path / "in" / "copy of a.stp"
    b.write_bytes(a.read_bytes())
    rep = tmp_path / "rep"
    s = run_batch([a, b], BatchSettings(workers=2, **FAST), report_dir=rep)
    assert s.files == 2 and s.computed == 1 and s.reused == 0 and s.copies == 1
    assert sorted(Path(r["path"]).name for r in s.rows) == ["a.step", "copy of a.stp"]
    assert all(r["result"]["path"] == r["path"] for r in s.rows)
    files = json.loads((rep / "report.json").read_text())["files"]
    assert sorted(Path(f["path"]).name for f in files) == ["a.step", "copy of a.stp"]
    assert "copy of a.stp" in (rep / "report.md").read_text()
    only = run_batch([b], BatchSettings(workers=1, **FAST), report_dir=tmp_path / "rep2", db=rep / "results.sqlite")
    assert only.computed == 0 and [r["path"] for r in only.rows] == [str(b)]  # its own name, not a's
    assert [Path(f["path"]).name for f in json.loads((tmp_path / "rep2" / "report.json").read_text())["files"]] == ["copy of a.stp"]


def test_two_runs_on_one_store_share_the_work(tmp_path):
    n = 16
    _boxes(tmp_path / "in", *(f"p{i:02d}" for i in range(n)))
    db = tmp_path / "shared.sqlite"
    cmd = [sys.executable, "-m", "propgeo_occ.cli", "validate", str(tmp_path / "in"), "--db", str(db), "--workers", "1",
           "--quiet", "--json", "--no-mesh", "--no-thumbnails"]
    runs = [subprocess.Popen(cmd + ["--report", str(tmp_path / f"rep{k}")], stdout=subprocess.PIPE, text=True)
            for k in range(2)]
    outs = [json.loads(r.communicate(timeout=600)[0]) for r in runs]
    assert all(o["files"] == n and o["statuses"] == {"ok": n} for o in outs)
    assert sum(o["computed"] for o in outs) == n  # nothing computed twice
    with sqlite3.connect(db) as con:
        assert con.execute("SELECT COUNT(*) FROM results").fetchone()[0] == n
        assert con.execute("SELECT COUNT(*) FROM leases").fetchone()[0] == 0
        assert len({r[0] for r in con.execute("SELECT run_id FROM results")}) == 2  # both runs worked


def test_a_stale_lease_is_taken_over(tmp_path):
    (a, b) = _boxes(tmp_path / "in", "a", "b")
    db = tmp_path / "s.sqlite"
    settings = BatchSettings(workers=1, **FAST)
    key = result_key(file_hash(a), settings.result_settings(), code_fingerprint())
    other = Store(db, "someone-else")
    other.claim(key)
    other._db.execute("UPDATE leases SET heartbeat = ?, pid = ?, host = ?", (time.time() - 3600, 1, "elsewhere"))
    other.close()
    s = run_batch([tmp_path / "in"], settings, report_dir=tmp_path / "rep", db=db)  # a hang: pytest-timeout
    assert s.computed == 2 and s.statuses == {"ok": 2}


def test_a_fresh_lease_of_another_live_run_is_respected(tmp_path):
    """A file claimed by a live run is left to it; its result, once stored, is reported."""
    (a,) = _boxes(tmp_path / "in", "a")
    db = tmp_path / "s.sqlite"
    settings = BatchSettings(workers=1, **FAST)
    key = result_key(file_hash(a), settings.result_settings(), code_fingerprint())
    other = Store(db, "live-run")
    assert other.claim(key)
    done = run_batch([a], settings, report_dir=tmp_path / "first", db=tmp_path / "elsewhere.sqlite").rows[0]

    import threading

    def finish():  # the other run finishes the file 3 s later
        time.sleep(3)
        other.put(key, sha256=done["sha256"], settings=settings.result_settings(), version=code_fingerprint(),
                  path=str(a), result=done["result"], run_id="live-run")

    threading.Thread(target=finish).start()
    s = run_batch([a], settings, report_dir=tmp_path / "rep", db=db)
    assert s.computed == 0 and s.reused == 1 and s.rows[0]["run_id"] == "live-run"
    other.close()


def test_folder_entries_that_are_not_files_get_rows(tmp_path, capsys):
    d = tmp_path / "in"
    _boxes(d, "fine")
    os.mkfifo(d / "pipe.step")
    (d / "loop").symlink_to(d / "loop")
    (d / "dangling.step").symlink_to(d / "nowhere.step")
    (d / "up").symlink_to(d)  # a folder link that would recurse forever
    rep = tmp_path / "rep"
    code = main(["validate", str(d), "--report", str(rep), "--quiet", "--json", "--no-mesh", "--no-thumbnails"])
    assert code == 2  # bad input present; a hang on the FIFO would be caught by pytest-timeout
    out = json.loads(capsys.readouterr().out)
    assert out["statuses"].get("ok") == 1
    files = json.loads((rep / "report.json").read_text())["files"]
    why = {Path(f["path"]).name: f["result"].get("error", "") for f in files}
    assert "not a regular file" in why["pipe.step"]
    assert "symlink loop" in why["loop"] or "symlink loop" in why["up"]
    assert "dangling symlink" in why["dangling.step"]
    assert why["fine.step"] == ""


def test_out_of_memory_inside_the_kernel_is_named(tmp_path):
    """A worker that dies by SIGSEGV at its memory limit (OCCT's way) is 'out of memory (at N MB of M)'."""
    _boxes(tmp_path / "in", "oomsegv_me", "crash_me")
    env_fault = "oomsegv:oomsegv_me,crash:crash_me"
    os.environ["PROPGEO_FAULT"] = env_fault
    try:
        s = run_batch([tmp_path / "in"], BatchSettings(workers=2, timeout=60, max_memory_mb=2500, **FAST),
                      report_dir=tmp_path / "rep")
    finally:
        del os.environ["PROPGEO_FAULT"]
    by = {Path(r["path"]).stem: r for r in s.rows}
    assert by["oomsegv_me"]["status"] == "out of memory", by["oomsegv_me"]["result"]
    assert "out of memory (at " in by["oomsegv_me"]["result"]["error"] and "MB of 2500 MB" in by["oomsegv_me"]["result"]["error"]
    assert by["crash_me"]["status"] == "crashed" and "SIGSEGV" in by["crash_me"]["result"]["error"]


def test_props_on_an_assembly_shows_progress_per_solid(tmp_path, corpus):
    """PROPGEO_PROGRESS=1 (or a terminal): each solid, how many are done and an ETA on stderr;
    stdout stays strict JSON."""
    env = dict(os.environ, PROPGEO_PROGRESS="1")
    r = subprocess.run([sys.executable, "-m", "propgeo_occ.cli", "props", str(corpus / "as1-oc-214.stp"), "--json",
                        "--engine", "rim"], capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    bodies = json.loads(r.stdout)["solids"]
    lines = [l for l in r.stderr.splitlines() if "solids of as1-oc-214.stp" in l]
    assert lines and lines[0].startswith("[") and "0/" in lines[0] and "now " in lines[0]
    assert f"{len(bodies)}/{len(bodies)} solids" in lines[-1] and "ETA" in " ".join(lines)
    quiet = subprocess.run([sys.executable, "-m", "propgeo_occ.cli", "props", str(corpus / "as1-oc-214.stp"), "--json",
                            "--engine", "rim"], capture_output=True, text=True, timeout=300,
                           env={k: v for k, v in os.environ.items() if k != "PROPGEO_PROGRESS"})
    assert quiet.returncode == 0 and quiet.stderr == ""  # not a terminal, not asked: silent


def test_suite_shows_progress_per_case(capsys, monkeypatch):
    from propgeo_occ.suite.cases import builtin_cases
    from propgeo_occ.suite.run import run_suite

    monkeypatch.setenv("PROPGEO_PROGRESS", "1")
    cases = builtin_cases()[:2]
    run_suite(None, cases=cases, progress=True)
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("[") and "0/2 cases" in err[0] and f"now {cases[0].name}" in err[0]
    assert "2/2 cases" in err[-1]


def test_the_injected_overtime_is_the_workers_own():
    from propgeo_occ import faults
    from propgeo_occ.batch.worker import EXIT_OVERTIME

    assert faults.EXIT_OVERTIME == EXIT_OVERTIME

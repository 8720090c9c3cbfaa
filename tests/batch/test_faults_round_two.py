"""Faults labelled as what they are (hostile input, round two, items 6, 7 and 10): an allocation
failure inside OCCT is "out of memory" and retried, never "bad input"; a worker that cannot get
ready under its memory limit is "out of memory", within the start-up limit; an interrupted run
stores nothing for the files it was working on. Every fault is injected, none is timed."""

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from propgeo_occ.batch import pool
from propgeo_occ.batch.run import run_batch
from propgeo_occ.occ.step_io import raise_if_out_of_memory
from propgeo_occ.settings import BatchSettings

REF = Path(__file__).resolve().parents[2] / "reference"
FAST = dict(mesh=False, thumbnails=False, progress=False)


def _box(d: Path, name: str) -> Path:
    d.mkdir(parents=True, exist_ok=True)
    p = d / f"{name}.step"
    p.write_text((REF / "box_twin.step").read_text().replace("FILE_NAME('", f"FILE_NAME('{name}", 1))
    return p


# --- 6. an allocation failure inside OCCT is out of memory, and retried --------------------------


def test_occt_allocation_failures_are_memory_errors():
    class Standard_OutOfMemory(Exception):  # as OCP names OCCT's
        pass

    for exc in (MemoryError(), RuntimeError("std::bad_alloc"), Standard_OutOfMemory("")):
        with pytest.raises(MemoryError, match="f.step: out of memory inside OCCT"):
            raise_if_out_of_memory(exc, "f.step")
    raise_if_out_of_memory(RuntimeError("Standard_DomainError"), "f.step")  # anything else: not ours to rename


def test_bad_alloc_in_occts_reader_is_not_bad_input(monkeypatch):
    from OCP.STEPCAFControl import STEPCAFControl_Reader

    from propgeo_occ.occ.load import load_step

    def read_file(self, path):
        raise MemoryError("std::bad_alloc")

    monkeypatch.setattr(STEPCAFControl_Reader, "ReadFile", read_file)
    with pytest.raises(MemoryError, match="out of memory inside OCCT"):
        load_step(REF / "box_twin.step")


def test_bad_alloc_is_stored_as_out_of_memory_and_recomputed_next_run(tmp_path, monkeypatch):
    _box(tmp_path / "in", "badalloc_me")
    monkeypatch.setenv("PROPGEO_FAULT", "badalloc:badalloc_me")
    first = run_batch([tmp_path / "in"], BatchSettings(workers=1, timeout=60, **FAST), report_dir=tmp_path / "rep")
    assert first.rows[0]["status"] == "out of memory", first.rows[0]["result"]
    monkeypatch.delenv("PROPGEO_FAULT")
    second = run_batch([tmp_path / "in"], BatchSettings(workers=1, timeout=60, **FAST), report_dir=tmp_path / "rep")
    assert second.computed == 1 and second.rows[0]["status"] == "ok", second.rows[0]["result"]


# --- 10. a worker that cannot get ready under its limit: out of memory, within the start-up limit --


def test_a_worker_stuck_at_its_limit_while_starting_is_out_of_memory(tmp_path, monkeypatch):
    _box(tmp_path / "in", "box")
    monkeypatch.setattr(pool, "STARTUP_S", 4.0)
    monkeypatch.setenv("PROPGEO_FAULT", "startfill")  # fills its limit before "ready", then waits
    s = run_batch([tmp_path / "in"], BatchSettings(workers=1, timeout=60, max_memory_mb=2500, **FAST),
                  report_dir=tmp_path / "rep")
    row = s.rows[0]
    assert row["status"] == "out of memory", row["result"]
    assert "could not start under --max-memory 2500 MB" in row["result"]["error"], row["result"]


def test_a_worker_that_dies_at_its_limit_is_out_of_memory_whatever_the_sampling(tmp_path, monkeypatch):
    """The pool samples a worker's peak only now and then; a worker that fills its limit and dies
    between two samples is still out of memory (its resident peak tells), not crashed."""
    _box(tmp_path / "in", "oomsegv_me")
    monkeypatch.setattr(pool, "MEMORY_SAMPLE_S", 3600.0)  # no sample at all while it works
    monkeypatch.setenv("PROPGEO_FAULT", "oomsegv:oomsegv_me")
    s = run_batch([tmp_path / "in"], BatchSettings(workers=1, timeout=60, max_memory_mb=2500, **FAST),
                  report_dir=tmp_path / "rep")
    assert s.rows[0]["status"] == "out of memory", s.rows[0]["result"]


def test_a_crash_says_the_workers_last_words(tmp_path, monkeypatch):
    _box(tmp_path / "in", "crash_me")
    monkeypatch.setenv("PROPGEO_FAULT", "crash:crash_me")
    s = run_batch([tmp_path / "in"], BatchSettings(workers=1, timeout=60, **FAST), report_dir=tmp_path / "rep")
    err = s.rows[0]["result"]["error"]
    assert s.rows[0]["status"] == "crashed" and "SIGSEGV" in err and "its last words" in err, err
    assert (tmp_path / "rep" / "workers.1.log").read_text().count("Segmentation fault") >= 1


# --- 7. Ctrl-C stores nothing for the file being worked on -----------------------------------------


def test_an_interrupted_file_is_not_stored_and_is_computed_next_time(tmp_path):
    src = _box(tmp_path / "in", "hang_me")
    mark = tmp_path / "hanging"
    env = dict(os.environ, PROPGEO_FAULT="hang:hang_me", PROPGEO_FAULT_MARK=str(mark))
    cmd = [sys.executable, "-m", "propgeo_occ.cli", "validate", str(src), "--report", str(tmp_path / "rep"), "--quiet",
           "--no-mesh", "--no-thumbnails", "--workers", "1"]
    run = subprocess.Popen(cmd, env=env, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True)
    deadline = time.monotonic() + 300
    while not mark.exists() and run.poll() is None and time.monotonic() < deadline:
        time.sleep(0.1)  # waiting for the worker to be inside the file (the fault says when)
    assert mark.exists(), run.communicate()
    os.killpg(run.pid, signal.SIGINT)  # Ctrl-C: the terminal signals the foreground group
    out, err = run.communicate(timeout=120)
    assert run.returncode == 130 and "interrupted" in err, (run.returncode, err)
    with sqlite3.connect(tmp_path / "rep" / "results.sqlite") as db:
        rows = db.execute("SELECT status FROM results").fetchall()
    assert rows == [], rows
    again = subprocess.run(cmd[:-2] + ["--no-retry", "--json"], capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and json.loads(again.stdout)["statuses"] == {"ok": 1}, again.stdout + again.stderr

"""Faults of the environment are exit 2 with one line naming the path (hostile input, round two,
items 8, 9, 11 and 13): a store another program wrote (refused, never written into), a row
edited by hand, a read-only store, a file size limit, a scheduler address that is none, a port
that refuses, a server that accepts and never answers, a server that is not a scheduler."""

import hashlib
import os
import resource
import socket
import sqlite3
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from propgeo_occ.batch import cluster
from propgeo_occ.batch import store as store_module
from propgeo_occ.batch.run import run_batch
from propgeo_occ.errors import PropgeoError
from propgeo_occ.settings import BatchSettings

REF = Path(__file__).resolve().parents[2] / "reference"
BOX = REF / "box_twin.step"
FAST = dict(mesh=False, thumbnails=False, progress=False)


def _cli(*args, cwd=None, preexec=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "propgeo_occ.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=cwd, preexec_fn=preexec)


def _one_line(res, *words):
    assert res.returncode == 2, (res.returncode, res.stdout[-1000:], res.stderr[-2000:])
    lines = [ln for ln in res.stderr.strip().splitlines() if not ln.startswith("propgeo: connecting")]
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    for w in words:
        assert w in lines[0], lines[0]


def _validate(tmp_path, *extra, **kw):
    return _cli("validate", BOX, "--report", tmp_path / "rep", "--quiet", "--no-mesh", "--no-thumbnails", "--workers",
                "1", *extra, **kw)


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# --- 8. the store ------------------------------------------------------------------------------------


def test_a_database_another_program_wrote_is_refused_and_left_untouched(tmp_path):
    db = tmp_path / "theirs.sqlite"
    with sqlite3.connect(db) as c:
        c.execute("CREATE TABLE results (id INTEGER PRIMARY KEY, value TEXT)")
        c.execute("INSERT INTO results (value) VALUES ('theirs')")
    before = _digest(db)
    _one_line(_validate(tmp_path, "--db", db), str(db), "a database propgeo did not write")
    assert _digest(db) == before


def test_a_store_of_a_newer_schema_is_refused(tmp_path):
    db = tmp_path / "newer.sqlite"
    store_module.Store(db).close()
    with sqlite3.connect(db) as c:
        c.execute(f"PRAGMA user_version = {store_module.SCHEMA_VERSION + 1}")
    _one_line(_validate(tmp_path, "--db", db), str(db), "written by a newer propgeo")


def test_a_store_written_before_the_schema_version_is_adopted(tmp_path):
    """Stores written before the header said whose they are have our tables exactly: kept."""
    db = tmp_path / "old.sqlite"
    with sqlite3.connect(db) as c:
        c.executescript(store_module.SCHEMA)
    s = store_module.Store(db)
    s.close()
    with sqlite3.connect(db) as c:
        assert c.execute("PRAGMA application_id").fetchone()[0] == store_module.APPLICATION_ID


@pytest.mark.parametrize("edit", ["'{not json'", "'null'", "'[1, 2]'"])
def test_a_row_edited_by_hand_is_named(tmp_path, edit):
    assert _validate(tmp_path).returncode == 0
    db = tmp_path / "rep" / "results.sqlite"
    with sqlite3.connect(db) as c:
        c.execute(f"UPDATE results SET result = {edit}")
    _one_line(_validate(tmp_path), str(db), "box_twin.step", "not a result propgeo wrote", "--force")
    assert _validate(tmp_path, "--force").returncode == 0  # as the message says


def test_a_status_that_is_not_ours_is_named(tmp_path):
    assert _validate(tmp_path).returncode == 0
    db = tmp_path / "rep" / "results.sqlite"
    with sqlite3.connect(db) as c:
        c.execute("UPDATE results SET status = 'splendid'")
    _one_line(_validate(tmp_path), str(db), "'splendid' is not one propgeo writes")


def test_a_read_only_store_is_refused_by_name(tmp_path, monkeypatch):
    """Opened read-only (as a read-only or immutable file is, even to root): refused at once."""
    db = tmp_path / "ro.sqlite"
    store_module.Store(db).close()
    real = sqlite3.connect
    monkeypatch.setattr(sqlite3, "connect", lambda p, **kw: real(f"file:{p}?mode=ro", uri=True, **kw))
    with pytest.raises(PropgeoError, match=r"results store .*ro\.sqlite: .*readonly"):
        run_batch([BOX], BatchSettings(workers=1, **FAST), report_dir=tmp_path / "rep", db=db)


def _file_limit(nbytes):
    return lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))


def test_a_file_size_limit_during_validate_is_one_line_naming_the_path(tmp_path):
    res = _validate(tmp_path, preexec=_file_limit(20_000))
    _one_line(res, str(tmp_path / "rep"))


def test_a_file_size_limit_during_stamp_names_the_output(tmp_path):
    out = tmp_path / "stamped.step"
    res = _cli("stamp", BOX, "-o", out, "--replace", preexec=_file_limit(4_000))
    _one_line(res, str(out))
    assert not out.exists()


# --- 9. a URL is not a path ----------------------------------------------------------------------------


def test_a_db_url_is_refused_by_name_and_makes_no_folder(tmp_path):
    _one_line(_cli("validate", BOX, "--report", tmp_path / "rep", "--db", "postgresql://user@host/db", "--quiet",
                   cwd=tmp_path), "postgresql://user@host/db", "URL")
    assert not (tmp_path / "postgresql:").exists()


# --- 11, 13. schedulers -----------------------------------------------------------------------------------


def test_a_scheduler_address_that_is_none_is_one_line(tmp_path):
    _one_line(_validate(tmp_path, "--scheduler", "garbage://x"), "garbage://x", "not a Dask scheduler address")


def _server(behaviour):
    """A local TCP server (port) that treats each connection as ``behaviour(conn)`` says."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen()
    held = []

    def serve():
        while True:
            try:
                conn, _ = srv.accept()
            except OSError:
                return
            held.append(conn)
            behaviour(conn)

    threading.Thread(target=serve, daemon=True).start()
    return srv, srv.getsockname()[1]


def test_a_refused_port_is_said_at_once(tmp_path):
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    port = srv.getsockname()[1]
    srv.close()  # nobody listens there now
    with pytest.raises(PropgeoError, match="connection refused"):
        cluster.probe(f"tcp://127.0.0.1:{port}")


def test_a_server_that_accepts_and_never_answers_is_given_up_on_at_the_stated_limit(tmp_path, monkeypatch, capsys):
    srv, port = _server(lambda conn: None)  # accepts, says nothing
    monkeypatch.setattr(cluster, "CONNECT_S", 1.0)
    try:
        with pytest.raises(PropgeoError, match="did not answer as a Dask scheduler within 1 s"):
            run_batch([BOX], BatchSettings(scheduler=f"tcp://127.0.0.1:{port}", **FAST), report_dir=tmp_path / "rep")
    finally:
        srv.close()
    assert "waiting up to 1 s" in capsys.readouterr().err


def test_a_server_that_is_not_a_scheduler_is_named(tmp_path):
    def http(conn):
        conn.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")

    srv, port = _server(http)
    try:
        with pytest.raises(PropgeoError, match="not a Dask scheduler .*HTTP/1.1 400"):
            cluster.probe(f"tcp://127.0.0.1:{port}", 5.0)
    finally:
        srv.close()


@pytest.mark.parametrize("value, words", [("1e12", None), ("1e30", "more than a 64-bit address space"),
                                          ("1.5", "not a whole number")])
def test_max_memory_takes_any_whole_number(tmp_path, value, words):
    res = _cli("validate", tmp_path / "nothing-here", "--max-memory", value, "--quiet")
    if words is None:  # accepted: the run then fails on the missing path, not on the number
        assert "--max-memory" not in res.stderr, res.stderr
    else:
        _one_line(res, words)

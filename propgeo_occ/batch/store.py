"""The results store: SQLite (embedded, transactional, WAL journal). One row per (file content
hash, settings, code fingerprint); a row is written in one transaction when its file finishes,
so a run killed at any moment keeps everything that had finished and a rerun skips it.

* The key's code part is a fingerprint of the installed package's source (a hash of its .py
  files), so changed code never reuses rows computed by older code.
* Rows that are failures of the environment (timed out, crashed, out of memory, failed) are not
  trusted by a rerun: they are computed again (unless the run says ``retry=False``).
* Runs sharing a store claim a file before computing it: a lease row (run, pid, host,
  heartbeat) that another run respects while it is fresh and takes over once it is stale.
* A store says it is ours in its header (SQLite's application id, and the schema version in
  its user version): a database another program wrote is refused by name and never written
  into; so is a row that is not a result we wrote (edited to bad JSON, null, an unknown status).
* Every failure of the database (read-only, immutable, full disk, ``ulimit -f``) is a
  :class:`PropgeoError` naming the store.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import socket
import sqlite3
import threading
import time
from contextlib import contextmanager
from pathlib import Path

from ..errors import PropgeoError
from ..io import dumps

SCHEMA = """
CREATE TABLE IF NOT EXISTS results (
    key      TEXT PRIMARY KEY,   -- sha256 of (content hash, settings, code fingerprint)
    sha256   TEXT NOT NULL,      -- of the file's bytes
    settings TEXT NOT NULL,      -- JSON
    version  TEXT NOT NULL,      -- the code fingerprint that computed it
    path     TEXT NOT NULL,      -- where it was seen (last run)
    status   TEXT NOT NULL,      -- ok / bad input / failed / crashed / timed out / out of memory
    verdict  TEXT NOT NULL,
    seconds  REAL,
    faces    INTEGER,
    result   TEXT NOT NULL,      -- JSON: every engine's numbers, validation properties, diagnostics
    run_id   TEXT NOT NULL,
    created  REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS leases (
    key       TEXT PRIMARY KEY,  -- the result being computed
    run_id    TEXT NOT NULL,
    pid       INTEGER NOT NULL,
    host      TEXT NOT NULL,
    heartbeat REAL NOT NULL
);
"""
ENVIRONMENT_FAILURES = ("timed out", "crashed", "out of memory", "failed")
STATUSES = ("ok", "bad input") + ENVIRONMENT_FAILURES
APPLICATION_ID = 0x50474F43  # "PGOC" in the database header: a propgeo_occ results store
SCHEMA_VERSION = 1
COLUMNS = {"results": ("key", "sha256", "settings", "version", "path", "status", "verdict", "seconds", "faces",
                       "result", "run_id", "created"),
           "leases": ("key", "run_id", "pid", "host", "heartbeat")}
LEASE_STALE_S = 60.0  # a lease not renewed for this long is taken over
HEARTBEAT_S = 10.0

_FINGERPRINT: str | None = None


def code_fingerprint() -> str:
    """sha256 (first 16 hex digits) of every .py file of the installed package, by relative path:
    computed once per process."""
    global _FINGERPRINT
    if _FINGERPRINT is None:
        root = Path(__file__).resolve().parent.parent
        h = hashlib.sha256()
        for f in sorted(root.rglob("*.py")):
            h.update(str(f.relative_to(root)).encode() + b"\0" + f.read_bytes() + b"\0")
        _FINGERPRINT = h.hexdigest()[:16]
    return _FINGERPRINT


def file_hash(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def result_key(sha: str, settings: dict, version: str) -> str:
    blob = json.dumps([sha, settings, version], sort_keys=True, allow_nan=False)
    return hashlib.sha256(blob.encode()).hexdigest()


class Store:
    """Thread-safe (one connection behind a lock) results store at ``path``.

    Raises :class:`PropgeoError` naming the path when it is not a usable SQLite database (a
    folder, a text file, a truncated database, a folder that cannot be written)."""

    def __init__(self, path: str | Path, run_id: str = ""):
        if isinstance(path, str) and re.match(r"[A-Za-z][A-Za-z0-9+.-]*://", path):
            scheme = path.split(":", 1)[0]
            raise PropgeoError(f"--db {path}: a {scheme} URL; the results store is an SQLite file here, give its path")
        self.path = Path(path)
        self.run_id = run_id
        self.host = socket.gethostname()
        if self.path.is_dir():
            raise PropgeoError(f"results store {self.path}: is a folder, not a results store")
        self._lock = threading.Lock()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._db = sqlite3.connect(str(self.path), timeout=60, isolation_level=None, check_same_thread=False)
        except (sqlite3.Error, OSError) as exc:
            raise self._failure(exc) from None
        try:
            self._adopt()
        except sqlite3.Error as exc:
            self._db.close()
            raise self._failure(exc, "not a usable results store") from None
        except PropgeoError:
            self._db.close()
            raise

    def _adopt(self) -> None:
        """Make a new database a store, or check that an existing one is ours and writable."""
        db = self._db
        app, version = db.execute("PRAGMA application_id").fetchone()[0], db.execute("PRAGMA user_version").fetchone()[0]
        tables = {r[0]: tuple(c[1] for c in db.execute(f"PRAGMA table_info('{r[0]}')"))
                  for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")
                  if not r[0].startswith("sqlite_")}
        if app == APPLICATION_ID:
            if version > SCHEMA_VERSION:
                raise PropgeoError(f"results store {self.path}: written by a newer propgeo (schema {version}; this one "
                                   f"reads {SCHEMA_VERSION}); use that version or another --db")
        elif (tables and any(tables.get(t) != cols for t, cols in COLUMNS.items())) or set(tables) - set(COLUMNS):
            what = ", ".join(f"{t}({', '.join(c[:6])}{', ...' if len(c) > 6 else ''})" for t, c in sorted(tables.items()))
            raise PropgeoError(f"results store {self.path}: a database propgeo did not write (it holds {what[:200]}); it is left "
                               "untouched: give another --db")
        db.execute("BEGIN IMMEDIATE")  # a store we cannot write (read-only, immutable) fails here, named
        try:
            for statement in filter(str.strip, SCHEMA.split(";")):
                db.execute(statement)
            db.execute(f"PRAGMA application_id = {APPLICATION_ID}")
            db.execute(f"PRAGMA user_version = {max(version, SCHEMA_VERSION) if app == APPLICATION_ID else SCHEMA_VERSION}")
            db.execute("COMMIT")
        except BaseException:
            _rollback(db)
            raise
        db.execute("PRAGMA journal_mode=WAL")
        db.execute("PRAGMA synchronous=FULL")

    def _failure(self, exc: BaseException, what: str = "cannot use the results store") -> PropgeoError:
        """A database or file failure as one line naming the store."""
        text = getattr(exc, "strerror", None) or str(exc)
        hint = {"disk I/O error": " (a full disk or a file size limit, ulimit -f?)",
                "attempt to write a readonly database": " (read-only: give a store you can write)",
                "database or disk is full": ""}.get(text, "")
        return PropgeoError(f"results store {self.path}: {what}: {text}{hint}")

    @contextmanager
    def _using(self):
        """The connection, under the lock; a database failure becomes a PropgeoError naming
        the store."""
        with self._lock:
            try:
                yield self._db
            except sqlite3.Error as exc:
                raise self._failure(exc) from None

    def close(self) -> None:
        with self._lock:
            self._db.close()

    def state(self, key: str) -> tuple[str, float] | None:
        """(status, created) of ``key``'s row, or None when it has none."""
        with self._using() as db:
            row = db.execute("SELECT status, created FROM results WHERE key = ?", (key,)).fetchone()
        return (row[0], row[1]) if row else None

    def status(self, key: str) -> str | None:
        """The stored status of ``key``, or None when it has no row."""
        state = self.state(key)
        return state[0] if state else None

    def put(self, key: str, *, sha256: str, settings: dict, version: str, path: str, result: dict, run_id: str) -> None:
        row = (key, sha256, json.dumps(settings, sort_keys=True, allow_nan=False), version, path, result["status"],
               result.get("verdict", result["status"]), result.get("seconds"), result.get("faces"),
               dumps(result, indent=None), run_id, time.time())
        with self._using() as db:
            db.execute("BEGIN IMMEDIATE")
            try:
                db.execute("INSERT OR REPLACE INTO results VALUES (?,?,?,?,?,?,?,?,?,?,?,?)", row)
                db.execute("DELETE FROM leases WHERE key = ?", (key,))
                db.execute("COMMIT")
            except BaseException:
                _rollback(db)
                raise

    def rows(self, keys=None) -> list[dict]:
        """Stored rows (all, or those of ``keys``, in that order), results decoded."""
        with self._using() as db:
            cur = db.execute("SELECT key, sha256, path, status, verdict, seconds, faces, result, run_id, created FROM results")
            found = {r[0]: r for r in cur.fetchall()}
        names = ("key", "sha256", "path", "status", "verdict", "seconds", "faces", "result", "run_id", "created")
        order = keys if keys is not None else list(found)
        out = []
        for k in order:
            if k in found:
                d = dict(zip(names, found[k]))
                d["result"] = self._decoded(d)
                out.append(d)
        return out

    def _decoded(self, row: dict) -> dict:
        """A stored row's result, checked to be one we wrote; else a PropgeoError naming the
        store and the file (a row edited to bad JSON, null, a list, an unknown status)."""
        from ..analysis.reports import Verdict

        try:
            result = json.loads(row["result"]) if isinstance(row["result"], str) else None
        except ValueError:
            result = None
        why = ("its result is not a JSON object" if not isinstance(result, dict)
               else f"its status {row['status']!r} is not one propgeo writes" if row["status"] not in STATUSES
               else f"its verdict {row['verdict']!r} is not a verdict" if row["verdict"] not in set(map(str, Verdict)) | set(STATUSES)
               else "")
        if why:
            raise PropgeoError(f"results store {self.path}: the stored row of {row['path']} is not a result propgeo wrote "
                               f"({why}); run with --force to compute it again")
        return result

    # --- leases -------------------------------------------------------------------------
    def claim(self, key: str, *, stale: float = LEASE_STALE_S) -> bool:
        """Take the lease on ``key`` for this run: True when it is ours (free, ours already,
        stale, or held by a process of this host that no longer exists)."""
        now = time.time()
        with self._using() as db:
            db.execute("BEGIN IMMEDIATE")
            try:
                row = db.execute("SELECT run_id, pid, host, heartbeat FROM leases WHERE key = ?", (key,)).fetchone()
                if row and row[0] != self.run_id and now - row[3] < stale and not self._dead(row[1], row[2]):
                    db.execute("COMMIT")
                    return False
                db.execute("INSERT OR REPLACE INTO leases VALUES (?,?,?,?,?)",
                           (key, self.run_id, os.getpid(), self.host, now))
                db.execute("COMMIT")
                return True
            except BaseException:
                _rollback(db)
                raise

    def _dead(self, pid: int, host: str) -> bool:
        if host != self.host:
            return False
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        except PermissionError:
            return False
        return False

    def heartbeat(self) -> None:
        """Renew every lease of this run."""
        with self._using() as db:
            db.execute("UPDATE leases SET heartbeat = ? WHERE run_id = ?", (time.time(), self.run_id))

    def release_all(self) -> None:
        """Drop this run's leases (files it claimed but did not finish)."""
        with self._using() as db:
            db.execute("DELETE FROM leases WHERE run_id = ?", (self.run_id,))


def _rollback(db) -> None:
    try:
        db.execute("ROLLBACK")
    except sqlite3.Error:  # no transaction left to roll back (the failure ended it)
        pass


class Heartbeat(threading.Thread):
    """Renews a store's leases every ``HEARTBEAT_S`` until stopped."""

    def __init__(self, store: Store, every: float = HEARTBEAT_S):
        super().__init__(daemon=True)
        self.store, self.every = store, every
        self._stop_event = threading.Event()

    def run(self) -> None:
        while not self._stop_event.wait(self.every):
            try:
                self.store.heartbeat()
            except PropgeoError:  # the store's failure is met, and said, by the run's next write
                pass

    def stop(self) -> None:
        self._stop_event.set()

"""The results store: SQLite (embedded, transactional, WAL journal). One row per (file content
hash, settings, code fingerprint); a row is written in one transaction when its file finishes,
so a run killed at any moment keeps everything that had finished and a rerun skips it.

* The key's code part is a fingerprint of the installed package's source (a hash of its .py
  files), so changed code never reuses rows computed by older code.
* Rows that are failures of the environment (timed out, crashed, out of memory, failed) are not
  trusted by a rerun: they are computed again (unless the run says ``retry=False``).
* Runs sharing a store claim a file before computing it: a lease row (run, pid, host,
  heartbeat) that another run respects while it is fresh and takes over once it is stale.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import sqlite3
import threading
import time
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
        self.path = Path(path)
        self.run_id = run_id
        self.host = socket.gethostname()
        if self.path.is_dir():
            raise PropgeoError(f"--db {self.path}: is a folder, not a results store")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._lock = threading.Lock()
            self._db = sqlite3.connect(str(self.path), timeout=60, isolation_level=None, check_same_thread=False)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=FULL")
            self._db.executescript(SCHEMA)
            self._db.execute("SELECT COUNT(*) FROM results").fetchone()
        except sqlite3.DatabaseError as exc:
            raise PropgeoError(f"--db {self.path}: not a usable results store ({exc})") from None
        except OSError as exc:
            raise PropgeoError(f"--db {self.path}: {exc.strerror or exc}") from None

    def close(self) -> None:
        with self._lock:
            self._db.close()

    def state(self, key: str) -> tuple[str, float] | None:
        """(status, created) of ``key``'s row, or None when it has none."""
        with self._lock:
            row = self._db.execute("SELECT status, created FROM results WHERE key = ?", (key,)).fetchone()
        return (row[0], row[1]) if row else None

    def status(self, key: str) -> str | None:
        """The stored status of ``key``, or None when it has no row."""
        state = self.state(key)
        return state[0] if state else None

    def put(self, key: str, *, sha256: str, settings: dict, version: str, path: str, result: dict, run_id: str) -> None:
        row = (key, sha256, json.dumps(settings, sort_keys=True, allow_nan=False), version, path, result["status"],
               result.get("verdict", result["status"]), result.get("seconds"), result.get("faces"),
               dumps(result, indent=None), run_id, time.time())
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                self._db.execute("INSERT OR REPLACE INTO results VALUES (?,?,?,?,?,?,?,?,?,?,?,?)", row)
                self._db.execute("DELETE FROM leases WHERE key = ?", (key,))
                self._db.execute("COMMIT")
            except BaseException:
                self._db.execute("ROLLBACK")
                raise

    def rows(self, keys=None) -> list[dict]:
        """Stored rows (all, or those of ``keys``, in that order), results decoded."""
        with self._lock:
            cur = self._db.execute("SELECT key, sha256, path, status, verdict, seconds, faces, result, run_id, created FROM results")
            found = {r[0]: r for r in cur.fetchall()}
        names = ("key", "sha256", "path", "status", "verdict", "seconds", "faces", "result", "run_id", "created")
        order = keys if keys is not None else list(found)
        out = []
        for k in order:
            if k in found:
                d = dict(zip(names, found[k]))
                d["result"] = json.loads(d["result"])
                out.append(d)
        return out

    # --- leases -------------------------------------------------------------------------
    def claim(self, key: str, *, stale: float = LEASE_STALE_S) -> bool:
        """Take the lease on ``key`` for this run: True when it is ours (free, ours already,
        stale, or held by a process of this host that no longer exists)."""
        now = time.time()
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                row = self._db.execute("SELECT run_id, pid, host, heartbeat FROM leases WHERE key = ?", (key,)).fetchone()
                if row and row[0] != self.run_id and now - row[3] < stale and not self._dead(row[1], row[2]):
                    self._db.execute("COMMIT")
                    return False
                self._db.execute("INSERT OR REPLACE INTO leases VALUES (?,?,?,?,?)",
                                 (key, self.run_id, os.getpid(), self.host, now))
                self._db.execute("COMMIT")
                return True
            except BaseException:
                self._db.execute("ROLLBACK")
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
        with self._lock:
            self._db.execute("UPDATE leases SET heartbeat = ? WHERE run_id = ?", (time.time(), self.run_id))

    def release_all(self) -> None:
        """Drop this run's leases (files it claimed but did not finish)."""
        with self._lock:
            self._db.execute("DELETE FROM leases WHERE run_id = ?", (self.run_id,))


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
            except sqlite3.Error:
                pass

    def stop(self) -> None:
        self._stop_event.set()

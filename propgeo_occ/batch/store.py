"""The results store: SQLite (embedded, transactional, WAL journal). One row per (file content
hash, settings, propgeo version); a row is written in one transaction when its file finishes, so
a run killed at any moment keeps everything that had finished and a rerun skips it."""

from __future__ import annotations

import hashlib
import json
import sqlite3
import threading
import time
from pathlib import Path

from ..io import dumps

SCHEMA = """
CREATE TABLE IF NOT EXISTS results (
    key      TEXT PRIMARY KEY,   -- sha256 of (content hash, settings, version)
    sha256   TEXT NOT NULL,      -- of the file's bytes
    settings TEXT NOT NULL,      -- JSON
    version  TEXT NOT NULL,
    path     TEXT NOT NULL,      -- where it was seen (last run)
    status   TEXT NOT NULL,      -- ok / bad input / failed / crashed / timed out / out of memory
    verdict  TEXT NOT NULL,
    seconds  REAL,
    faces    INTEGER,
    result   TEXT NOT NULL,      -- JSON: every engine's numbers, validation properties, diagnostics
    run_id   TEXT NOT NULL,
    created  REAL NOT NULL
)
"""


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
    """Thread-safe (one connection behind a lock) results store at ``path``."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        self._db = sqlite3.connect(str(self.path), timeout=60, isolation_level=None, check_same_thread=False)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=FULL")
        self._db.execute(SCHEMA)

    def close(self) -> None:
        with self._lock:
            self._db.close()

    def has(self, key: str) -> bool:
        with self._lock:
            return self._db.execute("SELECT 1 FROM results WHERE key = ?", (key,)).fetchone() is not None

    def put(self, key: str, *, sha256: str, settings: dict, version: str, path: str, result: dict, run_id: str) -> None:
        row = (key, sha256, json.dumps(settings, sort_keys=True, allow_nan=False), version, path, result["status"],
               result.get("verdict", result["status"]), result.get("seconds"), result.get("faces"),
               dumps(result, indent=None), run_id, time.time())
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                self._db.execute("INSERT OR REPLACE INTO results VALUES (?,?,?,?,?,?,?,?,?,?,?,?)", row)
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

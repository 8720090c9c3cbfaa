"""``propgeo validate PATH...``: discover, skip what the store already has, run the rest in
isolated workers (local pool or Dask), store each result as it arrives, write the reports."""

from __future__ import annotations

import os
import sys
import threading
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from ..analysis.reports import Verdict
from ..settings import BatchSettings
from ..version import __version__
from .discover import discover
from .store import Store, file_hash, result_key



@dataclass
class BatchSummary:
    files: int
    computed: int
    reused: int
    statuses: dict = field(default_factory=dict)
    verdicts: dict = field(default_factory=dict)
    seconds: float = 0.0
    report_dir: Path | None = None
    rows: list = field(default_factory=list)


class Progress:
    """Files done, failures and an ETA on stderr: a bar on a terminal, a line per tenth else."""

    def __init__(self, total: int, enabled: bool = True):
        self.total, self.done, self.failed = total, 0, 0
        self.t0 = time.perf_counter()
        self.enabled = enabled and total > 0
        self.tty = sys.stderr.isatty()
        self._lock = threading.Lock()
        self._last_tenth = -1

    def update(self, ok: bool) -> None:
        with self._lock:
            self.done += 1
            self.failed += 0 if ok else 1
            if not self.enabled:
                return
            el = time.perf_counter() - self.t0
            eta = el / self.done * (self.total - self.done)
            bar = "#" * int(30 * self.done / self.total)
            line = (f"[{bar:30s}] {self.done}/{self.total} files, {self.failed} failed, "
                    f"elapsed {el:.0f} s, ETA {eta:.0f} s")
            if self.tty:
                print("\r" + line, end="" if self.done < self.total else "\n", file=sys.stderr, flush=True)
            elif self.done * 10 // self.total > self._last_tenth:
                self._last_tenth = self.done * 10 // self.total
                print(line, file=sys.stderr, flush=True)


def run_batch(paths, run: BatchSettings = BatchSettings(), *, report_dir: str | Path, db: str | Path | None = None,
              reports: bool = True, preface: str = "", batch_name: str = "report") -> BatchSummary:
    """Validate the STEP files in ``paths`` (files or folders) under ``run``'s settings.

    Parameters
    ----------
    paths : files and folders (searched recursively for *.step, *.stp)
    run : the run's settings (see :class:`~propgeo_occ.settings.BatchSettings`)
    report_dir : where the reports (and, by default, the results store) go
    db : the SQLite results store (default ``report_dir/results.sqlite``)
    reports : write report.html/.md/.json/.csv
    preface, batch_name : text above the results on the page; the stem of the text reports

    Returns
    -------
    BatchSummary : counts, statuses, verdicts and the stored rows of every file
    """
    t0 = time.perf_counter()
    report_dir = Path(report_dir)
    report_dir.mkdir(parents=True, exist_ok=True)
    store = Store(db or report_dir / "results.sqlite")
    settings = run.result_settings()
    force, progress, timeout, max_memory_mb = run.force, run.progress, run.timeout, run.max_memory_mb
    run_id = uuid.uuid4().hex[:12]
    files = discover(paths)
    keys, tasks, hashes, queued = [], [], {}, set()
    for f in files:  # over files: hashing decides what is already known
        try:
            sha = file_hash(f)
        except OSError as exc:
            sha = f"unreadable:{f}"
            key = result_key(sha, settings, __version__)
            store.put(key, sha256=sha, settings=settings, version=__version__, path=str(f), run_id=run_id,
                      result={"status": "bad input", "verdict": str(Verdict.BAD_INPUT), "error": f"{f}: {exc.strerror or exc}"})
            keys.append(key)
            continue
        key = result_key(sha, settings, __version__)
        keys.append(key)
        hashes[key] = sha
        if (force or not store.has(key)) and key not in queued:  # identical copies run once
            queued.add(key)
            tasks.append({"id": key, "path": str(f), "settings": settings})
    bar = Progress(len(tasks), progress)

    def on_result(task, result):
        result["path"] = task["path"]
        store.put(task["id"], sha256=hashes[task["id"]], settings=settings, version=__version__,
                  path=task["path"], result=result, run_id=run_id)
        bar.update(result.get("status") == "ok")

    if tasks:
        from .pool import run_dask, run_local

        if run.scheduler:
            run_dask(tasks, on_result, address=run.scheduler, timeout=timeout, max_memory_mb=max_memory_mb)
        else:
            run_local(tasks, on_result, workers=run.workers or os.cpu_count() or 1, timeout=timeout,
                      max_memory_mb=max_memory_mb, log=report_dir / "workers.log")
    rows = store.rows(list(dict.fromkeys(keys)))
    store.close()
    summary = BatchSummary(len(rows), len(tasks), len(rows) - len(tasks))
    for r in rows:
        summary.statuses[r["status"]] = summary.statuses.get(r["status"], 0) + 1
        summary.verdicts[r["verdict"]] = summary.verdicts.get(r["verdict"], 0) + 1
    summary.seconds = time.perf_counter() - t0
    summary.report_dir = report_dir
    summary.rows = rows
    if reports:
        from .report import write_reports

        write_reports(rows, report_dir, summary, preface=preface, batch_name=batch_name)
    return summary

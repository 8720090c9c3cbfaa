"""``propgeo validate PATH...``: discover, skip what the store already has, run the rest in
isolated workers (local pool or Dask), store each result as it arrives, write the reports."""

from __future__ import annotations

import os
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from ..analysis.reports import Verdict
from ..errors import PropgeoError
from ..progress import Progress
from ..settings import BatchSettings
from .discover import discover_all
from .store import ENVIRONMENT_FAILURES, Heartbeat, Store, code_fingerprint, file_hash, result_key


MAX_WORKERS = 1024  # worker processes on one machine, at most


@dataclass
class BatchSummary:
    """``files`` paths = ``computed`` (results computed by this run) + ``reused`` (taken from the
    store) + ``copies`` (paths whose content another path of this run already has)."""

    files: int
    computed: int
    reused: int
    statuses: dict = field(default_factory=dict)
    verdicts: dict = field(default_factory=dict)
    seconds: float = 0.0
    report_dir: Path | None = None
    rows: list = field(default_factory=list)
    code: str = ""  # the code fingerprint the results are keyed on
    copies: int = 0


def _check_run(run: BatchSettings, report_dir: Path) -> None:
    """Environment problems as one named line (PropgeoError), before any work."""
    import math

    from .pool import check_memory_limit

    if not (isinstance(run.timeout, (int, float)) and math.isfinite(run.timeout) and run.timeout > 0):
        raise PropgeoError(f"--timeout {run.timeout!r}: must be a finite number of seconds above 0")
    if run.max_memory_mb is not None and not (isinstance(run.max_memory_mb, int) and run.max_memory_mb > 0):
        raise PropgeoError(f"--max-memory {run.max_memory_mb!r}: must be a positive number of MB")
    if run.workers is not None and not (isinstance(run.workers, int) and 0 < run.workers <= MAX_WORKERS):
        raise PropgeoError(f"--workers {run.workers!r}: must be a whole number from 1 to {MAX_WORKERS}")
    check_memory_limit(run.max_memory_mb)
    if run.scheduler:
        from .cluster import parse_address

        parse_address(run.scheduler)
    try:
        report_dir.mkdir(parents=True, exist_ok=True)
        probe = report_dir / f".propgeo-write-test-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise PropgeoError(f"--report {report_dir}: cannot write there ({exc.strerror or exc})") from None
    for name in REPORT_FILES:  # a report that could not be written at the end: said before any work
        if (report_dir / name).is_dir():
            raise PropgeoError(f"--report {report_dir}: {name} there is a folder; the report cannot be written")


REPORT_FILES = ("report.html", "report.md", "report.json", "report.csv", "compare.html", "compare.json", "compare.csv")


class _Gate:
    """Leases for runs sharing a store: a file is computed by the run that claims it."""

    def __init__(self, store: Store, retry: bool, force: bool = False):
        self.store, self.retry, self.force = store, retry, force
        self.since = time.time()  # rows stored after this were written by a run alongside ours: kept

    def claim(self, task: dict) -> bool:
        return self.store.claim(task["id"])

    def settled(self, task: dict) -> bool:
        """Another run has stored a result we keep."""
        state = self.store.state(task["id"])
        if state is None:
            return False
        status, created = state
        if created >= self.since:
            return True
        return not self.force and not (self.retry and status in ENVIRONMENT_FAILURES)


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
    BatchSummary : counts, statuses, verdicts and one row per path (files with the same
        content share one computed result)

    Raises
    ------
    PropgeoError : a path that does not exist, an unusable store or report folder, limits
        that cannot be applied (each named)
    """
    t0 = time.perf_counter()
    report_dir = Path(report_dir)
    found = discover_all(paths)  # nothing to validate is bad input before any store or report is made
    with opened_store(run, report_dir, db) as store:
        return _run(found, run, store, store.run_id, report_dir, reports, preface, batch_name, t0)


@contextmanager
def opened_store(run: BatchSettings, report_dir: Path, db=None) -> Iterator[Store]:
    """The run's store (after the environment checks), its leases renewed while the run lasts
    and released at its end."""
    _check_run(run, report_dir)
    store = Store(db or report_dir / "results.sqlite", uuid.uuid4().hex[:12])
    heart = Heartbeat(store)
    heart.start()
    try:
        yield store
    finally:
        heart.stop()
        store.release_all()
        store.close()


def wanted(store: Store, key: str, run: BatchSettings) -> bool:
    """``key`` must be computed: no row yet, ``--force``, or a failure of the environment to retry."""
    status = store.status(key)
    return status is None or run.force or (run.retry and status in ENVIRONMENT_FAILURES)


def dispatch(tasks: list[dict], on_result, store: Store, run: BatchSettings, report_dir: Path) -> None:
    """Run ``tasks`` on the local pool or the Dask cluster, leases shared through ``store``."""
    if not tasks:
        return
    from .pool import run_dask, run_local

    gate = _Gate(store, run.retry, run.force)
    if run.scheduler:
        run_dask(tasks, on_result, address=run.scheduler, timeout=run.timeout, max_memory_mb=run.max_memory_mb,
                 gate=gate)
    else:
        run_local(tasks, on_result, workers=run.workers or os.cpu_count() or 1, timeout=run.timeout,
                  max_memory_mb=run.max_memory_mb, log=report_dir / "workers.log", gate=gate)


def summarise(rows: list[dict], keys: list[str], computed: set[str], code: str, t0: float,
              report_dir: Path) -> BatchSummary:
    """Counts of one run: ``keys`` one per row (paths or pairs), ``computed`` the keys it wrote."""
    distinct = len(set(keys))
    summary = BatchSummary(len(rows), len(computed), distinct - len(computed), code=code, copies=len(keys) - distinct)
    for r in rows:
        summary.statuses[r["status"]] = summary.statuses.get(r["status"], 0) + 1
        summary.verdicts[r["verdict"]] = summary.verdicts.get(r["verdict"], 0) + 1
    summary.seconds = time.perf_counter() - t0
    summary.report_dir = report_dir
    summary.rows = rows
    return summary


def _size(path: str) -> float:
    try:
        return float(os.path.getsize(path)) + 1.0
    except OSError:
        return 1.0


def _run(found, run, store, run_id, report_dir, reports, preface, batch_name, t0) -> BatchSummary:
    """``found``: the files and the problem entries (:func:`discover_all`)."""
    settings = run.result_settings()
    code = code_fingerprint()
    files, problems = found
    path_keys: list[tuple[str, str]] = []
    tasks, hashes, queued = [], {}, set()
    computed: set[str] = set()  # keys whose result this run wrote

    def bad(path, sha, message):
        key = result_key(sha, settings, code)
        store.put(key, sha256=sha, settings=settings, version=code, path=str(path), run_id=run_id,
                  result={"status": "bad input", "verdict": str(Verdict.BAD_INPUT), "error": f"{path}: {message}"})
        path_keys.append((str(path), key))
        computed.add(key)

    for path, why in problems:
        bad(path, f"not-a-file:{path}", why)
    for f in files:  # over files: hashing decides what is already known
        try:
            sha = file_hash(f)
        except OSError as exc:
            bad(f, f"unreadable:{f}", exc.strerror or str(exc))
            continue
        key = result_key(sha, settings, code)
        path_keys.append((str(f), key))
        hashes[key] = sha
        if wanted(store, key, run) and key not in queued:  # identical copies run once; every path gets its row
            queued.add(key)
            tasks.append({"id": key, "path": str(f), "settings": settings})
    sizes = {t["id"]: _size(t["path"]) for t in tasks}  # the ETA weighs files by their bytes
    bar = Progress(len(tasks), "files", enabled=run.progress, always=True, work=sum(sizes.values()))

    def on_result(task, result):
        result["path"] = task["path"]
        store.put(task["id"], sha256=hashes[task["id"]], settings=settings, version=code,
                  path=task["path"], result=result, run_id=run_id)
        computed.add(task["id"])
        bar.update(result.get("status") == "ok", work=sizes[task["id"]])

    try:
        dispatch(tasks, on_result, store, run, report_dir)
    finally:
        bar.close()
    stored = {r["key"]: r for r in store.rows(list(dict.fromkeys(k for _, k in path_keys)))}
    rows = []
    for path, key in path_keys:  # one row per path, pointing at the (possibly shared) result
        if key in stored:
            r = dict(stored[key], path=path)
            r["result"] = dict(r["result"], path=path)
            rows.append(r)
    summary = summarise(rows, [k for _, k in path_keys], computed, code, t0, report_dir)
    if reports:
        from ..render.validation import write_reports

        write_reports(rows, report_dir, summary, preface=preface, batch_name=batch_name)
    return summary

"""``propgeo compare DIR_A DIR_B`` (or ``--manifest pairs.csv``): every pair one isolated task
through the batch machinery (the store keyed on both files' contents, the settings and the
code; workers with time and memory limits; leases; resume; Dask), then a collection report
(compare.html / .json / .csv, atomically)."""

from __future__ import annotations

import csv
import dataclasses
import io
import time
from pathlib import Path

from ..analysis.reports import Verdict
from ..errors import PropgeoError
from ..progress import Progress
from ..render.collection import write_collection_reports
from ..settings import BatchSettings, CompareSettings
from .discover import discover_all
from .run import BatchSummary, dispatch, opened_store, summarise, wanted
from .store import code_fingerprint, file_hash, result_key


def pairs_of(a, b, manifest=None) -> tuple[list[tuple[Path, Path]], list[Path]]:
    """(pairs, files without a partner): from a manifest (CSV, columns a,b; relative paths are
    relative to the manifest's folder), or by relative path (case-insensitive) under two folders."""
    if manifest:
        m = Path(manifest)
        try:
            rows = list(csv.reader(io.StringIO(m.read_text())))
        except (OSError, UnicodeDecodeError) as exc:
            raise PropgeoError(f"--manifest {m}: cannot be read ({getattr(exc, 'strerror', None) or exc})") from None
        if rows and [c.strip().lower() for c in rows[0][:2]] == ["a", "b"]:
            rows = rows[1:]
        pairs = []
        for k, row in enumerate(rows, start=2):
            if not any(c.strip() for c in row):
                continue
            if len(row) < 2:
                raise PropgeoError(f"--manifest {m}, line {k}: needs two paths (a,b)")
            pa, pb = (Path(c.strip()) if Path(c.strip()).is_absolute() else m.parent / c.strip() for c in row[:2])
            pairs.append((pa, pb))
        return pairs, []
    da, db = Path(a), Path(b) if b else None
    if db is None or not db.is_dir():
        raise PropgeoError(f"{b}: not a folder (compare a folder with a folder, or give --manifest)")
    fa, pa_ = discover_all([da])
    fb, pb_ = discover_all([db])
    rel_a = {str(f.relative_to(da.resolve())).lower(): f for f in fa}
    rel_b = {str(f.relative_to(db.resolve())).lower(): f for f in fb}
    pairs = [(rel_a[k], rel_b[k]) for k in sorted(rel_a) if k in rel_b]
    unpaired = [rel_a[k] for k in sorted(rel_a) if k not in rel_b] + [rel_b[k] for k in sorted(rel_b) if k not in rel_a]
    return pairs, unpaired + [p for p, _ in pa_ + pb_]


def run_compare_batch(pairs, unpaired, run: BatchSettings, cmp: CompareSettings, *, report_dir, db=None) -> BatchSummary:
    """Compare every pair as an isolated task; one row per pair (status, verdict, the comparison)."""
    t0 = time.perf_counter()
    report_dir = Path(report_dir)
    with opened_store(run, report_dir, db) as store:
        settings = {"compare": dataclasses.asdict(cmp)}
        code = code_fingerprint()
        keys, tasks, computed, hashes, queued = [], [], set(), {}, set()
        for a, b in pairs:
            label = f"{a} ↔ {b}"
            try:
                sha = f"{file_hash(a)}:{file_hash(b)}"
            except OSError as exc:
                key = result_key(f"unreadable:{label}", settings, code)
                store.put(key, sha256="", settings=settings, version=code, path=label, run_id=store.run_id,
                          result={"status": "bad input", "verdict": str(Verdict.BAD_INPUT),
                                  "error": f"{exc.filename}: {exc.strerror or exc}"})
                keys.append(key)
                computed.add(key)
                continue
            key = result_key(sha, settings, code)
            keys.append(key)
            hashes[key] = sha
            if wanted(store, key, run) and key not in queued:
                queued.add(key)
                tasks.append({"id": key, "path": str(a), "other": str(b), "settings": settings, "label": label})
        bar = Progress(len(tasks), "pairs", enabled=run.progress, always=True)

        def on_result(task, result):
            store.put(task["id"], sha256=hashes[task["id"]], settings=settings, version=code, path=task["label"],
                      result=result, run_id=store.run_id)
            computed.add(task["id"])
            bar.update(result.get("status") == "ok")

        dispatch(tasks, on_result, store, run, report_dir)
        stored = {r["key"]: r for r in store.rows(list(dict.fromkeys(keys)))}
        rows = [dict(stored[k], path=f"{a} ↔ {b}") for k, (a, b) in zip(keys, pairs) if k in stored]
    summary = summarise(rows, keys, computed, code, t0, report_dir)
    write_collection_reports(rows, unpaired, summary, report_dir)
    return summary

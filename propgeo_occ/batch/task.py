"""The task function: everything the batch records for one STEP file (``propgeo props`` per
body with its verdicts, a mesh cross-check, a thumbnail, timings). Runs inside an isolated worker; it
never raises: a bad file is a result with status "bad input", an unexpected error "failed"."""

from __future__ import annotations

import os
import time
import traceback

from ..analysis.reports import BodyStatus, Verdict
from ..settings import TOL
from ..occ.pictures import thumbnail
from ..faults import FAULT_ENV

MESH_DEFLECTIONS = (1e-2, 1e-3)  # times the part's box diagonal (a coarse and a fine mesh)


def _mesh_check(body, rim: dict | None, size: float, f: float) -> list[dict]:
    from ..occ.mesh import mesh_properties

    out = []
    for rel in MESH_DEFLECTIONS:
        m = mesh_properties(body.shape, rel * size)
        row = {"deflection": rel, "triangles": m["triangles"], "watertight": m["watertight"]}
        if rim is not None and "volume" in m:
            row["volume_rel_diff"] = abs(m["volume"] * f**3 - rim["volume"]) / abs(rim["volume"])
            row["area_rel_diff"] = abs(m["area"] * f**2 - rim["area"]) / abs(rim["area"])
        out.append(row)
    return out


def process_task(task: dict) -> dict:
    """A worker's task: one file to validate, or (with ``other``) a pair to compare."""
    if task.get("other"):
        return _guarded(task["path"], lambda: compare_pair(task["path"], task["other"], task["settings"]))
    return process_file(task["path"], task["settings"])


def compare_pair(a: str, b: str, settings: dict) -> dict:
    """The result record of comparing A with B (``settings["compare"]``: CompareSettings fields)."""
    from ..translation.pairs import compare
    from ..render.comparison import comparison_dict
    from ..settings import CompareSettings

    c = compare(a, b, CompareSettings(**settings.get("compare", {})))
    verdict = Verdict.DIFFERS if c.verdict.is_failure else Verdict.PASS
    return {"status": "ok", "verdict": str(verdict), "comparison": comparison_dict(c)}


def process_file(path: str, settings: dict) -> dict:
    """The result record of one file (JSON-ready: the store and the reports read it)."""
    return _guarded(path, lambda: _validate_file(path, settings))


def _guarded(path: str, work) -> dict:
    """``work()``'s record, or the record of how it failed; never raises; with its seconds."""
    from ..errors import PropgeoError

    t0 = time.perf_counter()
    try:
        if os.environ.get(FAULT_ENV):  # the test hook, fenced: inert unless the variable is set
            from ..faults import inject

            inject(path, os.environ[FAULT_ENV])
        out = work()
    except PropgeoError as exc:
        out = {"status": "bad input", "verdict": str(Verdict.BAD_INPUT), "error": str(exc)}
    except MemoryError as exc:  # numpy's, or OCCT's std::bad_alloc (see occ.step_io.raise_if_out_of_memory)
        out = {"status": "out of memory", "verdict": str(Verdict.OUT_OF_MEMORY),
               "error": "the worker ran out of memory (--max-memory)" + (f": {exc}" if str(exc) else "")}
    except Exception as exc:  # noqa: BLE001 - every file gets a result
        out = {"status": "failed", "verdict": str(Verdict.FAILED), "error": f"{type(exc).__name__}: {exc}",
               "traceback": traceback.format_exc(limit=8)}
    out["seconds"] = time.perf_counter() - t0
    return out


def _validate_file(path: str, settings: dict) -> dict:
    """Everything the batch records for one file (may raise: see :func:`_guarded`)."""
    from ..analysis.files import analyse_step
    from ..occ.load import load_step

    model = load_step(path, settings.get("units"))
    report = analyse_step(path, eps=settings.get("eps", TOL.occt_eps), model=model)  # judged there
    f = 1.0 / model.unit[1]
    data = report.to_dict()
    sizes = []
    for body, rep, entry in zip(model.bodies, report.bodies, data["solids"]):
        size = rep.size / f
        sizes.append(size)
        if settings.get("mesh", True) and size > 0 and rep.status is BodyStatus.OK:
            try:
                entry["mesh"] = _mesh_check(body, entry.get("rim"), size, f)
            except Exception as exc:  # noqa: BLE001 - a mesh failure is itself a finding
                entry["mesh"] = [{"error": f"{type(exc).__name__}: {exc}"}]
    out = {"status": "ok", "verdict": str(report.verdict), "report": data,
           "faces": sum(b.faces for b in report.bodies)}
    if settings.get("thumbnails", True) and sizes and max(sizes) > 0:
        try:
            out["thumbnail"] = thumbnail([b.shape for b in model.bodies], max(sizes))
        except Exception as exc:  # noqa: BLE001
            out["thumbnail_error"] = f"{type(exc).__name__}: {exc}"
    return out


def warm_up() -> None:
    """Import what a task needs (numpy, scipy, OCP and the readers, the compiled kernels'
    cache), so that a worker's start-up is paid before its first task's clock starts."""
    from ..nurbs import kernels

    if kernels.COMPILED:
        kernels.load_compiled()
    from ..occ import load, step_read  # noqa: F401
    from ..occ.step_io import warm_occt

    warm_occt()  # OCCT's libraries load here (through occ/, the one door), not inside the first file's time

"""The task function: everything the batch records for one STEP file (``propgeo props`` per
body, a mesh cross-check, a thumbnail, timings, a verdict). Runs inside an isolated worker; it
never raises: a bad file is a result with status "bad input", an unexpected error "failed"."""

from __future__ import annotations

import base64
import io
import math
import os
import time
import traceback

import numpy as np

UNCONVERGED = "pass (OCCT unconverged)"  # RIM stable, OCCT still moving towards it
AGREE_TOL = 1e-6  # RIM vs OCCT adaptive (volume, area): beyond this a solid "differs"
FILE_TOL = 1e-4  # RIM vs the file's own validation properties
MESH_DEFLECTIONS = (1e-2, 1e-3)  # times the part's box diagonal (a coarse and a fine mesh)
THUMB_PX = (200, 150)
MAX_THUMB_TRIANGLES = 20000


def _fault_injection(path: str) -> None:
    """Test hook: PROPGEO_FAULT="crash:NAME" (or hang:, oom:) makes the worker misbehave on files
    whose name contains NAME, to prove that the batch survives it."""
    spec = os.environ.get("PROPGEO_FAULT", "")
    for item in filter(None, spec.split(",")):
        kind, _, name = item.partition(":")
        if name and name in os.path.basename(path):
            if kind == "crash":
                import signal

                os.kill(os.getpid(), signal.SIGSEGV)
            if kind == "hang":
                time.sleep(3600)
            if kind == "oom":
                blocks = []
                while True:  # until the memory limit stops it
                    blocks.append(np.ones(1 << 27))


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


def thumbnail(shapes, size: float) -> str:
    """A small shaded picture of the shapes (PNG, base64) from a coarse tessellation."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from ..occ.mesh import tessellate

    tris = []
    for shape in shapes:
        v, t = tessellate(shape, 5e-3 * size)
        if len(t):
            tris.append(v[t])
    fig = plt.figure(figsize=(THUMB_PX[0] / 50, THUMB_PX[1] / 50), dpi=50)
    try:
        ax = fig.add_subplot(projection="3d")
        ax.set_axis_off()
        if tris:
            tri = np.concatenate(tris)
            if len(tri) > MAX_THUMB_TRIANGLES:
                tri = tri[:: math.ceil(len(tri) / MAX_THUMB_TRIANGLES)]
            n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
            shade = 0.35 + 0.65 * np.abs(n @ np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8]))
            ax.add_collection3d(Poly3DCollection(tri, facecolors=np.outer(shade, [0.35, 0.55, 0.8]), edgecolors="none"))
            lo, hi = tri.reshape(-1, 3).min(0), tri.reshape(-1, 3).max(0)
            c, r = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) or 1.0
            ax.set_xlim(c[0] - r, c[0] + r)
            ax.set_ylim(c[1] - r, c[1] + r)
            ax.set_zlim(c[2] - r, c[2] + r)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=50, transparent=False)
    finally:
        plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode()


def _rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b) if b else math.inf


def _solid_verdict(entry: dict, body, f: float) -> tuple[str, str]:
    """pass: RIM and OCCT adaptive agree on volume and area within AGREE_TOL; where they do not
    at eps 1e-9, OCCT is asked again at 1e-12 (its adaptive rule is often not converged on
    rational faces at 1e-9) before the solid is said to differ."""
    if entry.get("status") not in ("ok",):
        return "error", "; ".join(entry.get("diagnostics", []))[:300] or entry.get("status", "")
    if "rim" not in entry:
        return "area only", entry.get("note", "")
    cmp = entry.get("comparison", {}).get("occt_adaptive")
    rim = entry["rim"]
    # what RIM's own estimate allows (it carries the file's gaps between faces, if any)
    tol = {q: max(AGREE_TOL, 2 * rim["error"][q] / abs(rim[q])) for q in ("volume", "area")}
    if not cmp or all(cmp[q] <= tol[q] for q in tol):
        return "pass", ""
    from ..occ.gprop import occ_mass_properties

    tight = occ_mass_properties(body.shape, eps=1e-12)
    vol, area = abs(tight.volume) * f**3, tight.area * f**2
    again = {"volume": _rel(rim["volume"], vol), "area": _rel(rim["area"], area)}
    entry["comparison"]["occt_1e-12"] = again
    if all(again[q] <= tol[q] for q in tol):
        return "pass", (f"OCCT adaptive at eps 1e-9 was {max(cmp['volume'], cmp['area']):.1e} off; "
                        f"at 1e-12 it agrees ({max(again.values()):.1e}, within RIM's estimate)")
    # OCCT still moving: if its own value changed between eps 1e-9 and 1e-12 by at least what
    # still separates it from RIM, the disagreement is OCCT's unconverged rule, not a finding
    occ9 = entry["occt"]["occt_adaptive"]
    moved = {"volume": _rel(occ9["volume"], vol), "area": _rel(occ9["area"], area)}
    failing = [q for q in tol if again[q] > tol[q]]
    if all(moved[q] >= again[q] for q in failing):
        return UNCONVERGED, ("OCCT adaptive not converged: between eps 1e-9 and 1e-12 its "
                        + ", ".join(f"{q} moved {moved[q]:.1e} and is still {again[q]:.1e} from RIM" for q in failing))
    return "differs", f"RIM vs OCCT adaptive (eps 1e-12): volume {again['volume']:.1e}, area {again['area']:.1e}"


def _file_value_verdict(v: dict, single_body: bool) -> str:
    """Judge a validation property the file carries against our value. Volume and area do not
    depend on placement; a centroid is written in its product's own frame, which an assembly
    instance moves, so it is shown, not judged. A property matched only to the file's total is
    judged when the file has one body."""
    if "rim_rel_diff" not in v:
        return "not matched"
    if v["kind"] == "centroid":
        return "not judged (product frame)"
    if v.get("matched") == "file total" and not single_body:
        return "not judged (assembly total)"
    return "differs" if v["rim_rel_diff"] > FILE_TOL else "agrees"


def process_file(path: str, settings: dict) -> dict:
    """The result record of one file (JSON-ready)."""
    from ..errors import PropgeoError

    t0 = time.perf_counter()
    try:
        _fault_injection(path)
        from ..occ.load import load_step
        from ..analysis.files import analyse_step

        model = load_step(path, settings.get("units"))
        report = analyse_step(path, eps=settings.get("eps", 1e-9), model=model)
        f = 1.0 / model.unit[1]
        sizes = []
        for body, entry in zip(model.bodies, report["solids"]):
            entry["verdict"], entry["reason"] = _solid_verdict(entry, body, f)
            size = entry.get("size", 0.0) / f if entry.get("size") else 0.0
            sizes.append(size)
            if settings.get("mesh", True) and size > 0 and entry.get("status") == "ok":
                try:
                    entry["mesh"] = _mesh_check(body, entry.get("rim"), size, f)
                except Exception as exc:  # noqa: BLE001 - a mesh failure is itself a finding
                    entry["mesh"] = [{"error": f"{type(exc).__name__}: {exc}"}]
        single = sum(1 for e in report["solids"] if "rim" in e) == 1
        for v in report["validation_properties"]:
            v["verdict"] = _file_value_verdict(v, single)
        verdicts = {e["verdict"] for e in report["solids"]}
        if any(v["verdict"] == "differs" for v in report["validation_properties"]):
            verdicts.add("file differs")
        order = ("differs", "file differs", UNCONVERGED, "pass", "area only", "error")
        verdict = next((v for v in order if v in verdicts), "empty")
        if verdict in ("area only",) and "error" in verdicts:
            verdict = "error"
        out = {"status": "ok", "verdict": verdict, "report": report,
               "faces": sum(e.get("faces", 0) for e in report["solids"])}
        if settings.get("thumbnails", True) and sizes and max(sizes) > 0:
            try:
                out["thumbnail"] = thumbnail([b.shape for b in model.bodies], max(sizes))
            except Exception as exc:  # noqa: BLE001
                out["thumbnail_error"] = f"{type(exc).__name__}: {exc}"
    except PropgeoError as exc:
        out = {"status": "bad input", "verdict": "bad input", "error": str(exc)}
    except MemoryError:
        out = {"status": "out of memory", "verdict": "out of memory",
               "error": "the worker ran out of memory (--max-memory)"}
    except Exception as exc:  # noqa: BLE001 - every file gets a result
        out = {"status": "failed", "verdict": "failed", "error": f"{type(exc).__name__}: {exc}",
               "traceback": traceback.format_exc(limit=8)}
    out["seconds"] = time.perf_counter() - t0
    return out

"""Benchmark: RIM (ours) against OCCT's BRepGProp (default; adaptive at eps 1e-9 and 1e-12) and
against a mesh tool (trimesh on OCCT tessellations at two deflections), side by side in one
process, on the same solids.

Groups: the built-in suite (RIM on the native NURBS solid, OCCT on the analytic build123d twin
and on the NURBS solid handed to OCCT), the plane section of the paper's C-beam (``propgeo
section``, and sectionproperties when installed), every valid closed solid of the STEP corpus,
and two scaling series (a section with N fillets; a plate with N holes).

Times are medians of repeated runs (``--repeat``; a run longer than a second is not repeated).
Errors are relative (volume, area to themselves, centroid to the box diagonal, inertia to the
largest entry): against the closed form where there is one, else against OCCT at eps 1e-12 and
against our own run with a higher fixed rule.

    python scripts/bench.py [--out bench-results] [--corpus ../shared/corpus] [--quick]

writes bench.md, bench.json, time_vs_faces.png and error_vs_time.png under --out.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from propgeo_occ.errors import PropgeoError  # noqa: E402
from propgeo_occ.properties import mass_properties  # noqa: E402
from propgeo_occ.validate.compare import relative_differences  # noqa: E402
from propgeo_occ.validate.report import write_atomic  # noqa: E402

EPS_LOOSE, EPS_TIGHT = 1e-9, 1e-12
MESH_DEFLECTIONS = (1e-2, 1e-3)  # times the box diagonal (a coarse and a fine mesh)
HIGH_ORDER = 28  # our own reference: a fixed 28-point rule on every span


def timed(fn, repeat: int):
    """(result, median seconds); a call longer than 1 s is not repeated."""
    times, out = [], None
    for k in range(max(1, repeat)):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
        if k == 0 and times[0] > 1.0:
            break
    return out, statistics.median(times)


def worst(a, b, size) -> float:
    return max(relative_differences(a, b, size).values())


def _mesh_rows(shape, size, ref, repeat):
    from propgeo_occ.occ.mesh import mesh_properties

    rows = {}
    for f in MESH_DEFLECTIONS:
        m, t = timed(lambda: mesh_properties(shape, f * size), 1)
        row = {"seconds": t, "triangles": m["triangles"], "watertight": m["watertight"]}
        if "volume" in m and ref is not None and m["volume"] != 0:
            class _P:  # the mesh's numbers in the comparison's shape
                volume, area = m["volume"], m["area"]
                centroid, inertia = np.array(m["centroid"]), np.array(m["inertia"])
            row["error"] = worst(_P, ref, size)
        rows[f"mesh_{f:g}"] = row
    return rows


def occ_rows(shape, repeat, ref, size):
    """OCCT default and adaptive runs on one shape: times and, when ``ref`` is given, errors."""
    from propgeo_occ.occ.gprop import occ_mass_properties, run_gprops

    rows = {}
    for key, eps in (("occt_default", None), ("occt_1e-9", EPS_LOOSE), ("occt_1e-12", EPS_TIGHT)):
        _, t = timed(lambda: run_gprops(shape, eps), repeat)
        props = occ_mass_properties(shape, eps=eps)
        rows[key] = {"seconds": t, "props": props}
        if ref is not None:
            rows[key]["error"] = worst(props, ref, size)
    return rows


def _strip(rows):
    return {k: {kk: vv for kk, vv in v.items() if kk != "props"} for k, v in rows.items()}


# --- groups -------------------------------------------------------------------------------------
def bench_suite(repeat: int, names=None) -> list[dict]:
    from propgeo_occ.occ.to_occ import solid_to_occ
    from propgeo_occ.occ.twin import build123d_solid
    from propgeo_occ.validate.cases import builtin_cases

    out = []
    for case in builtin_cases():
        if names and case.name not in names:
            continue
        solid = case.solid()
        exact = case.exact()
        box = solid.control_box()
        size = float(np.linalg.norm(box[1] - box[0]))
        mass_properties(solid)  # first call: Gauss tables and imports, not the solid's cost
        rim, t_rim = timed(lambda: mass_properties(solid), repeat)
        twin = build123d_solid(case.section, case.operation).wrapped
        native = solid_to_occ(solid)
        row = {"group": "suite", "name": case.name, "faces": len(solid.faces),
               "engines": {"rim": {"seconds": t_rim, "error": worst(rim, exact, size),
                                   "estimate": _estimate(rim, exact, size)}}}
        row["engines"].update(_strip(occ_rows(twin, repeat, exact, size)))
        row["engines"].update({f"nurbs_{k}": v for k, v in _strip(occ_rows(native, repeat, exact, size)).items()})
        row["engines"].update(_mesh_rows(twin, size, exact, repeat))
        out.append(row)
        print(f"  suite {case.name:15s} RIM {t_rim * 1e3:8.2f} ms  OCCT default {row['engines']['occt_default']['seconds'] * 1e3:7.2f} ms"
              f"  err RIM {row['engines']['rim']['error']:.1e}", flush=True)
    return out


def _estimate(props, ref, size) -> float:
    e = props.error
    return max(e.volume / abs(ref.volume), e.area / abs(ref.area), float(e.centroid.max()) / size,
               float(e.inertia.max()) / float(np.abs(ref.inertia).max()))


def bench_section(repeat: int) -> list[dict]:
    from propgeo_occ.sections.figure import PlaneFigure
    from propgeo_occ.sections.properties import section_properties
    from propgeo_occ.validate import closed_form
    from propgeo_occ.validate.cases import c_beam_section

    section = c_beam_section()
    exact_area = closed_form.section_moment(section, 0, 0)
    section_properties(section)
    props, t = timed(lambda: section_properties(PlaneFigure.from_section(section)), max(repeat, 20))
    row = {"group": "section", "name": "c_beam (propgeo section)", "faces": len(section.loops),
           "engines": {"rim": {"seconds": t, "error": abs(props.area - exact_area) / exact_area,
                               "estimate": props.max_relative_error}}}
    try:
        from sectionproperties.analysis.section import Section as SPSection
        from sectionproperties.pre.geometry import Geometry
        from shapely import Polygon

        def polygon(loop, n):
            return np.array([s.point_at(i / (n if s.is_arc else 1)) for s in loop.segments
                             for i in range(n if s.is_arc else 1)])

        for n in (16, 64):
            def run():
                g = Geometry(Polygon(polygon(section.outer_loops[0], n), [polygon(h, n) for h in section.holes]))
                g.create_mesh(mesh_sizes=[0])
                sp = SPSection(g)
                sp.calculate_geometric_properties()
                return sp
            run()
            sp, ts = timed(run, 3)
            row["engines"][f"sectionproperties_{n}seg"] = {"seconds": ts, "error": abs(sp.get_area() - exact_area) / exact_area}
    except ImportError:
        pass
    print(f"  section c_beam: {t * 1e3:.3f} ms, area error {row['engines']['rim']['error']:.1e}", flush=True)
    return [row]


def _corpus_file(args) -> list[dict]:
    """All valid closed solids of one STEP file (run in a worker process)."""
    path, repeat = args
    from propgeo_occ.occ.load import load_step
    from propgeo_occ.solids import Solid

    rows = []
    try:
        model = load_step(path)
    except PropgeoError as exc:
        return [{"group": "corpus", "name": Path(path).name, "skipped": str(exc)}]
    for body in model.bodies:
        if not (body.has_volume and body.faces and not body.diagnostics):
            continue
        solid = Solid(body.faces, body.name)
        box = solid.control_box()
        size = float(np.linalg.norm(box[1] - box[0]))
        name = f"{Path(path).name}:{body.name}"[:70]
        try:
            rim, t_rim = timed(lambda: mass_properties(solid, closure_tol=1e-7), repeat)
        except PropgeoError as exc:
            rows.append({"group": "corpus", "name": name, "skipped": str(exc)})
            continue
        occ = occ_rows(body.shape, repeat, None, size)
        tight = occ["occt_1e-12"]["props"]
        for v in occ.values():
            v["error"] = worst(v["props"], tight, size)
        row = {"group": "corpus", "name": name, "faces": len(solid.faces),
               "engines": {"rim": {"seconds": t_rim, "error": worst(rim, tight, size),
                                   "estimate": _estimate(rim, rim, size), "closure": float(rim.error.closure)}}}
        if t_rim < 0.5:  # our own higher-order run, where affordable
            try:
                high = mass_properties(solid, gauss_points=HIGH_ORDER, closure_tol=1e-7)
                row["engines"]["rim"]["vs_high_order"] = worst(rim, high, size)
            except PropgeoError:
                pass
        row["engines"].update(_strip(occ))
        row["engines"].update(_mesh_rows(body.shape, size, tight, 1))
        rows.append(row)
    return rows


def bench_corpus(folder: Path, repeat: int, workers: int) -> list[dict]:
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in (".step", ".stp"))
    out = []
    import multiprocessing

    # spawn, not fork: the parent has OCCT and BLAS threads running, and a forked child can
    # inherit their locks held
    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        for rows in pool.map(_corpus_file, [(str(f), repeat) for f in files]):
            for r in rows:
                if "skipped" not in r:
                    e = r["engines"]
                    print(f"  corpus {r['name'][:50]:50s} faces {r['faces']:4d} RIM {e['rim']['seconds']:8.3f} s"
                          f"  OCCT 1e-9 {e['occt_1e-9']['seconds']:8.3f} s", flush=True)
            out.extend(rows)
    return out


def _fillet_section(n: int):
    from propgeo_occ.sections.shapes import filleted_polygons

    k = np.arange(n)
    r_out = np.where(k % 2 == 0, 10.0, 9.0)  # a star-like polygon with n corners, all filleted
    ang = 2 * np.pi * k / n
    poly = np.column_stack([r_out * np.cos(ang), r_out * np.sin(ang)])
    prev, nxt = poly - np.roll(poly, 1, 0), np.roll(poly, -1, 0) - poly
    edge = np.minimum(np.linalg.norm(prev, axis=1), np.linalg.norm(nxt, axis=1))
    turn = np.abs(np.arctan2(prev[:, 0] * nxt[:, 1] - prev[:, 1] * nxt[:, 0], np.sum(prev * nxt, axis=1)))
    return filleted_polygons([poly], [0.3 * edge / np.tan(turn / 2)])  # tangent length 0.3 edge


def _plate_section(n: int):
    from propgeo_occ.sections import Section

    m = int(math.ceil(math.sqrt(n)))
    pts, segs = [[0, 0], [10 * m, 0], [10 * m, 10 * m], [0, 10 * m]], [[1, 2, 0], [2, 3, 0], [3, 4, 0], [4, 1, 0]]
    for i in range(n):
        cx, cy = 10 * (i % m) + 5, 10 * (i // m) + 5
        a = len(pts) + 1
        pts += [[cx + 2, cy], [cx - 2, cy]]
        segs += [[a, a + 1, 2.0], [a + 1, a, 2.0]]
    return Section.from_table(pts, segs)


def bench_scaling(repeat: int, quick: bool) -> list[dict]:
    from propgeo_occ.nurbs.bezier import bezier_patches
    from propgeo_occ.occ.gprop import run_gprops
    from propgeo_occ.occ.twin import build123d_solid
    from propgeo_occ.solids import extrude

    out = []
    sizes = (4, 16, 64, 256) if quick else (4, 16, 64, 256, 1024)
    for series, make in (("fillets", _fillet_section), ("holes", _plate_section)):
        for n in sizes if series == "fillets" else sizes[:-1]:
            section = make(n)
            solid = extrude(section, 5.0)
            spans = sum(bezier_patches(f.surface)[0].shape[0] for f in solid.faces if not f.is_trimmed) + \
                sum(len(loop.segments) for loop in section.loops) * 2
            rim, t_rim = timed(lambda: mass_properties(solid), repeat)
            twin = build123d_solid(section, ("extrude", 5.0)).wrapped
            _, t_occ = timed(lambda: run_gprops(twin, None), repeat)
            out.append({"group": f"scaling_{series}", "name": f"{series} N={n}", "faces": len(solid.faces),
                        "spans": spans, "engines": {"rim": {"seconds": t_rim}, "occt_default": {"seconds": t_occ}}})
            print(f"  scaling {series} N={n:5d} faces {len(solid.faces):5d} spans {spans:6d} RIM {t_rim * 1e3:9.2f} ms"
                  f"  OCCT default {t_occ * 1e3:8.2f} ms", flush=True)
    return out


# --- output -------------------------------------------------------------------------------------
def fitted_exponent(rows) -> float:
    x = np.log([r["spans"] for r in rows])
    y = np.log([r["engines"]["rim"]["seconds"] for r in rows])
    return float(np.polyfit(x[1:], y[1:], 1)[0])  # the smallest size is all fixed overhead


def summary(rows: list[dict]) -> list[str]:
    lines = []
    groups = sorted({r["group"] for r in rows if "engines" in r})
    for g in groups:
        rs = [r for r in rows if r["group"] == g and "engines" in r]
        for other in ("occt_default", "occt_1e-9", "occt_1e-12", "nurbs_occt_default"):
            ratios = [r["engines"]["rim"]["seconds"] / r["engines"][other]["seconds"] for r in rs if other in r["engines"]]
            if ratios:
                lines.append(f"{g}: RIM / {other} time ratio: median {statistics.median(ratios):.3g}, "
                             f"min {min(ratios):.3g}, max {max(ratios):.3g} ({len(ratios)} solids)")
        errs = [r["engines"]["rim"]["error"] for r in rs if "error" in r["engines"]["rim"]]
        if errs:
            lines.append(f"{g}: RIM worst relative difference {max(errs):.2e}"
                         + (" (vs closed forms)" if g in ("suite", "section") else
                            f" vs OCCT eps 1e-12 (median {statistics.median(errs):.1e}; OCCT's centroid and "
                            "inertia are not always converged at 1e-12)"))
        if g == "corpus":
            rims = [r["engines"]["rim"] for r in rs]
            within = sum(e["estimate"] <= 1e-10 for e in rims)
            tight = [e for e in rims if e["closure"] <= 1e-11]
            lines.append(f"{g}: RIM error estimate <= 1e-10 on {within} of {len(rims)} solids; on "
                         f"{sum(e['estimate'] <= 1e-10 for e in tight)} of the {len(tight)} that close to round-off "
                         f"(the others' estimates carry the file's own gaps between faces)")
            high = [e["vs_high_order"] for e in rims if "vs_high_order" in e]
            if high:
                lines.append(f"{g}: RIM vs its own 28-point rule: worst {max(high):.1e} ({len(high)} solids)")
        if g.startswith("scaling") and len(rs) >= 3:
            lines.append(f"{g}: fitted exponent of RIM time vs spans: {fitted_exponent(rs):.2f}")
    cb = [r for r in rows if r["group"] == "suite" and r["name"] == "c_beam"]
    if cb:
        e = cb[0]["engines"]
        lines.append(f"target C-beam: RIM {e['rim']['seconds'] * 1e3:.3f} ms vs OCCT default (twin) "
                     f"{e['occt_default']['seconds'] * 1e3:.3f} ms: ratio {e['rim']['seconds'] / e['occt_default']['seconds']:.2f} "
                     f"(target <= 0.5), RIM error {e['rim']['error']:.1e}")
    corp = [r for r in rows if r["group"] == "corpus" and "engines" in r]
    if corp:
        ratios = [r["engines"]["rim"]["seconds"] / r["engines"]["occt_1e-9"]["seconds"] for r in corp]
        lines.append(f"target corpus: median RIM / OCCT adaptive (1e-9) = {statistics.median(ratios):.2f} (target <= 1.0)")
    return lines


def markdown(rows, lines, seconds) -> str:
    engines = ["rim", "occt_default", "occt_1e-9", "occt_1e-12", "nurbs_occt_default", "nurbs_occt_1e-9",
               f"mesh_{MESH_DEFLECTIONS[0]:g}", f"mesh_{MESH_DEFLECTIONS[1]:g}"]
    out = ["# propgeo benchmark", "", f"Run {time.strftime('%Y-%m-%d %H:%M')} on {os.cpu_count()} cores, {seconds:.0f} s.", "",
           "## Summary", ""] + [f"- {l}" for l in lines] + ["", "## Results (time ms / relative error)", ""]
    out.append("| group | solid | faces | " + " | ".join(engines) + " |")
    out.append("|" + "---|" * (3 + len(engines)))
    for r in rows:
        if "engines" not in r:
            out.append(f"| {r['group']} | {r['name']} | | skipped: {r.get('skipped', '')[:80]} |" + " |" * (len(engines) - 1))
            continue
        cells = []
        for k in engines:
            e = r["engines"].get(k)
            if e is None:
                cells.append("")
                continue
            c = f"{e['seconds'] * 1e3:.3g}"
            if "error" in e:
                c += f" / {e['error']:.1e}"
            if k.startswith("mesh") and not e.get("watertight", True):
                c += " (not watertight)"
            cells.append(c)
        out.append(f"| {r['group']} | {r['name']} | {r['faces']} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def plots(rows, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 5))
    for g, marker in (("suite", "o"), ("corpus", "s"), ("scaling_fillets", "^"), ("scaling_holes", "v")):
        rs = [r for r in rows if r["group"] == g and "engines" in r]
        if not rs:
            continue
        f = [r["faces"] for r in rs]
        ax.loglog(f, [r["engines"]["rim"]["seconds"] for r in rs], marker, label=f"RIM {g}")
        if all("occt_default" in r["engines"] for r in rs):
            ax.loglog(f, [r["engines"]["occt_default"]["seconds"] for r in rs], marker, mfc="none", label=f"OCCT default {g}")
    _finish(plt, fig, ax, "faces", "time [s]", out / "time_vs_faces.png")
    fig, ax = plt.subplots(figsize=(7, 5))
    for k, marker in (("rim", "o"), ("occt_default", "s"), ("occt_1e-9", "^"), ("occt_1e-12", "v"),
                      (f"mesh_{MESH_DEFLECTIONS[0]:g}", "x"), (f"mesh_{MESH_DEFLECTIONS[1]:g}", "+")):
        pts = [(r["engines"][k]["seconds"], max(r["engines"][k]["error"], 1e-17)) for r in rows
               if r["group"] == "suite" and k in r["engines"] and "error" in r["engines"][k]]
        if pts:
            t, e = zip(*pts)
            ax.loglog(t, e, marker, label=k)
    _finish(plt, fig, ax, "time [s]", "relative error vs closed form (suite)", out / "error_vs_time.png")


def _finish(plt, fig, ax, xlabel: str, ylabel: str, path: Path) -> None:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    ax.grid(True, which="both", lw=0.3)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="bench-results")
    ap.add_argument("--corpus", default=str(ROOT.parent / "shared" / "corpus"))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--quick", action="store_true", help="smaller scaling series, no corpus")
    ap.add_argument("--only", default=None, help="comma-separated groups: suite,section,corpus,scaling")
    ap.add_argument("--cases", default=None, help="suite: comma-separated case names only")
    args = ap.parse_args(argv)
    groups = set((args.only or "suite,section,corpus,scaling").split(","))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rows: list[dict] = []
    if "suite" in groups:
        print("suite:", flush=True)
        rows += bench_suite(args.repeat, args.cases.split(",") if args.cases else None)
    if "section" in groups:
        print("section:", flush=True)
        rows += bench_section(args.repeat)
    corpus = Path(args.corpus)
    if "corpus" in groups and not args.quick and corpus.is_dir():
        print(f"corpus ({corpus}):", flush=True)
        rows += bench_corpus(corpus, args.repeat, args.workers)
    if "scaling" in groups:
        print("scaling:", flush=True)
        rows += bench_scaling(args.repeat, args.quick)
    seconds = time.perf_counter() - t0
    lines = summary(rows)
    print("\n".join(lines))
    write_atomic(out / "bench.json", json.dumps({"seconds": seconds, "summary": lines, "rows": rows}, indent=1, default=float))
    write_atomic(out / "bench.md", markdown(rows, lines, seconds))
    plots(rows, out)
    print(f"wrote {out / 'bench.md'}, bench.json, time_vs_faces.png, error_vs_time.png ({seconds:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

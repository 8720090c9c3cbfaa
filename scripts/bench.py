"""Benchmark: RIM (ours) against OCCT's BRepGProp (default; adaptive at eps 1e-9 and 1e-12) and
against a mesh tool (trimesh on OCCT tessellations at two deflections), side by side in one
process, on the same solids.

Groups: the built-in suite (RIM on the native NURBS solid, OCCT on the analytic build123d twin
and on the NURBS solid handed to OCCT), the plane section of the paper's C-beam (``propgeo
section``, and sectionproperties when installed), every valid closed solid of the STEP corpus
(each file in a fresh worker process, whose peak memory is recorded), and three scaling series
(a section with N fillets; a plate with N holes; one B-spline surface of N × N spans trimmed by
a loop of M arcs), and our Part 21 pass against OCCT's reading (scripts/bench_reading.py: the
corpus, and a big file made from it, with peak memory), and what a user waits for
(scripts/bench_command.py: the whole ``propgeo props`` command per corpus file against a fresh
OCP read with BRepGProp's default rule; ``pg.mass_properties`` of a build123d part against its
``.volume``).

Times are medians of repeated runs (``--repeat``; a run longer than a second is not repeated).
RIM is always timed on its first call on a fresh solid object, as a user's first call would be
(its quadrature plan is then built); the same call on the same object again, which finds its
moment sums kept on the solid, is reported apart as ``rim_cached``. Errors are relative (volume, area to
themselves, centroid to the box diagonal, inertia to the largest entry): against the closed form
where there is one, else against OCCT at eps 1e-12, against our own run with every block
bisected once more (the estimate must cover the difference) and with a fixed 28-point rule.

    python scripts/bench.py [--out bench-results] [--corpus ../shared/corpus] [--quick]

writes bench.md, bench.json, time_vs_faces.png and error_vs_time.png under --out.
"""

from __future__ import annotations

import argparse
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
from propgeo_occ.brep import Solid  # noqa: E402
from propgeo_occ.properties.compare import relative_differences  # noqa: E402
from propgeo_occ.io import dumps, write_atomic  # noqa: E402
from bench_reading import bench_part21, part21_lines, part21_table  # noqa: E402
from bench_command import bench_cad, bench_command, bench_pipeline, command_lines, command_table, pipeline_lines  # noqa: E402
from bench_torsion import bench_torsion, convergence_plot, torsion_lines, torsion_table  # noqa: E402
from bench_cadquery import bench_cadquery, cadquery_lines  # noqa: E402
from bench_mass import bench_mass, mass_lines  # noqa: E402
from bench_polyhedra import bench_polyhedra, polyhedra_lines  # noqa: E402

EPS_LOOSE, EPS_TIGHT = 1e-9, 1e-12
MESH_DEFLECTIONS = (1e-2, 1e-3)  # times the box diagonal (a coarse and a fine mesh)
HIGH_ORDER = 28  # our own reference: a fixed 28-point rule on every span


SOURCE_NOTES = ("closed to ", "its faces point inward", "faces meet only within")  # notes about the file, not the quadrature

def timed_fresh(solid, repeat: int, **kw):
    """RIM on a fresh copy of ``solid`` every time (its plan built anew): (props, median
    seconds), and the seconds of one more call on the last copy (the kept plan)."""
    last = []

    def first():
        s = Solid(solid.faces, solid.name)
        last[:] = [s]
        return mass_properties(s, **kw)

    props, t = timed(first, repeat)
    t0 = time.perf_counter()
    mass_properties(last[0], **kw)
    return props, t, time.perf_counter() - t0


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
    from propgeo_occ.suite.cases import builtin_cases

    out = []
    for case in builtin_cases():
        if names and case.name not in names:
            continue
        solid = case.solid()
        exact = case.exact()
        size = solid.size
        mass_properties(Solid(solid.faces))  # warm-up: Gauss tables and imports, not the solid's cost
        rim, t_rim, t_cached = timed_fresh(solid, repeat)
        twin = build123d_solid(case.section, case.operation).wrapped
        native = solid_to_occ(solid)
        row = {"group": "suite", "name": case.name, "faces": len(solid.faces),
               "engines": {"rim": {"seconds": t_rim, "error": worst(rim, exact, size),
                                   "estimate": _estimate(rim, exact, size)},
                           "rim_cached": {"seconds": t_cached}}}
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
    from propgeo_occ.suite import closed_form
    from propgeo_occ.suite.cases import c_beam_section

    section = c_beam_section()
    exact_area = closed_form.section_moment(section, 0, 0)
    section_properties(section, warping=False)  # the geometric properties (torsion: group torsion)
    props, t = timed(lambda: section_properties(PlaneFigure.from_section(section), warping=False), max(repeat, 20))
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
    """All valid closed solids of one STEP file (run in a fresh worker process)."""
    import resource

    path, repeat = args
    from propgeo_occ.occ.load import load_step

    rows = []
    try:
        model = load_step(path)
    except PropgeoError as exc:
        return [{"group": "corpus", "name": Path(path).name, "skipped": str(exc)}]
    if model.bodies:  # warm-up (imports, Gauss tables) on the first body, not counted
        try:
            mass_properties(Solid(model.bodies[0].faces))
        except PropgeoError:
            pass
    for body in model.bodies:
        if not (body.has_volume and body.faces and not body.diagnostics):
            continue
        solid = Solid(body.faces, body.name)
        size = solid.size
        name = f"{Path(path).name}:{body.name}"[:70]
        try:
            rim, t_rim, t_cached = timed_fresh(solid, repeat)
        except PropgeoError as exc:
            rows.append({"group": "corpus", "name": name, "skipped": str(exc)})
            continue
        occ = occ_rows(body.shape, repeat, None, size)
        tight = occ["occt_1e-12"]["props"]
        for v in occ.values():
            v["error"] = worst(v["props"], tight, size)
        fine = mass_properties(Solid(solid.faces), refine=1)
        high = mass_properties(Solid(solid.faces), gauss_points=HIGH_ORDER)
        cert = _certificate(solid, body.shape, rim, fine)
        row = {"group": "corpus", "name": name, "faces": len(solid.faces),
               "engines": {"rim": {"seconds": t_rim, "error": worst(rim, tight, size),
                                   "estimate": _estimate(rim, rim, size), "closure": float(rim.error.closure),
                                   "loop_gaps": float(rim.error.gaps), "notes": list(rim.notes), "points": rim.n_points,
                                   # what the file's tolerances leave open, of the area or the volume
                                   "file_precision": float(max(rim.file_precision.area / rim.area,
                                                               rim.file_precision.volume / abs(rim.volume))),
                                   "limits": [n for n in rim.notes if not n.startswith(SOURCE_NOTES)],
                                   "vs_refined": worst(rim, fine, size), "refined_covered": _covered(rim, fine, size),
                                   "vs_high_order": worst(rim, high, size)},
                           "rim_cached": {"seconds": t_cached}},
               "certificate": cert}
        row["engines"].update(_strip(occ))
        row["engines"].update(_mesh_rows(body.shape, size, tight, 1))
        rows.append(row)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # MB (Linux: KB)
    for r in rows:
        r["peak_mb_file"] = peak
    return rows


def _certificate(solid, shape, rim, fine) -> dict:
    """What the watertight issue measures on one solid: the volume estimate against three
    measured ambiguities (the other admissible closure, a rule twice as fine, 1e-14 of the
    value) and against OCCT at eps 1e-12 taken about our centroid (its faces' cones from that
    point, summed); the closure's share of the RIM time; the integrals about a point 10 sizes
    away."""
    from propgeo_occ.occ.checks import occ_face_moments
    from propgeo_occ.quadrature.closure import closure_surface
    from propgeo_occ.quadrature.solid import solid_plan

    v = abs(rim.volume)
    closest = mass_properties(Solid(solid.faces), ruling="closest")
    amb = max(abs(closest.volume - rim.volume), abs(fine.volume - rim.volume), 1e-14 * v)
    rows = occ_face_moments(shape, rim.centroid, EPS_TIGHT)
    occ_v = abs(math.fsum(r[0] for r in rows)) if all(r is not None for r in rows) else math.nan
    fresh = Solid(solid.faces)
    plan = solid_plan(fresh, polynomial=True, gauss_points=None)
    t0 = time.perf_counter()
    surf = closure_surface(fresh, plan)
    t_closure = time.perf_counter() - t0
    far = mass_properties(Solid(solid.faces), origin=0.5 * (solid.box()[0] + solid.box()[1]) + 10 * solid.size / math.sqrt(3))
    return {"estimate": rim.error.volume / v, "closest": abs(closest.volume - rim.volume) / v,
            "refined": abs(fine.volume - rim.volume) / v, "ratio": rim.error.volume / amb,
            "vs_occt_centroid": abs(rim.volume - occ_v) / v, "closure_seconds": t_closure,
            "widest": (surf.widest / solid.size) if surf is not None else 0.0,
            "ribbons": surf.n_ribbons if surf is not None else 0,
            "edge_tolerance": solid.precision / solid.size,
            "far_point": max(abs(far.volume - rim.volume) / v, float(np.abs(far.centroid - rim.centroid).max()) / solid.size),
            "parts": {"quadrature": rim.error.quadrature_volume / v, "rounding": rim.error.rounding_volume / v,
                      "closure": rim.error.closure_volume / v, "file": rim.file_precision.volume / v}}


def _covered(a, b, size) -> bool:
    """|a − b| within the two estimates, for volume, area, centroid and inertia."""
    ea, eb = a.error, b.error
    scale = max(float(np.abs(a.inertia).max()), 1e-300)
    return bool(abs(a.volume - b.volume) <= ea.volume + eb.volume + 1e-15 * abs(a.volume)
                and abs(a.area - b.area) <= ea.area + eb.area + 1e-15 * a.area
                and np.all(np.abs(a.centroid - b.centroid) <= ea.centroid + eb.centroid + 1e-15 * size)
                and np.all(np.abs(a.inertia - b.inertia) <= ea.inertia + eb.inertia + 1e-15 * scale))


def bench_corpus(folder: Path, repeat: int, workers: int) -> list[dict]:
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in (".step", ".stp"))
    out = []
    import multiprocessing

    # spawn, not fork: the parent has OCCT and BLAS threads running, and a forked child can
    # inherit their locks held; one file per process, so that its peak memory is its own
    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                             max_tasks_per_child=1) as pool:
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


def _bumpy_face(n: int, m: int):
    """A bicubic B-spline surface of n × n spans over [0, 1]² (a smooth bump field, non-planar)
    trimmed by a circle of radius 0.4 written as m arcs."""
    from propgeo_occ.nurbs import NurbsSurface, make_arc
    from propgeo_occ.brep import TrimmedFace

    p = 3
    knots = np.concatenate([np.zeros(p), np.linspace(0, 1, n + 1), np.ones(p)])
    g = np.array([knots[i + 1 : i + 1 + p].mean() for i in range(n + p)])  # Greville abscissae
    u, v = np.meshgrid(g, g, indexing="ij")
    ctrl = np.stack([10 * u, 10 * v, 0.5 * np.sin(2 * np.pi * u) * np.cos(3 * np.pi * v)], axis=-1)
    surface = NurbsSurface(p, p, knots, knots, ctrl, np.ones(u.shape))
    arcs = tuple(make_arc(np.array([0.5, 0.5]), 0.4, 2 * np.pi * k / m, 2 * np.pi / m) for k in range(m))
    return TrimmedFace(surface, (arcs,), name=f"bump {n}x{n}, {m} arcs")


def bench_trim_scaling(repeat: int, quick: bool) -> list[dict]:
    """RIM on one trimmed B-spline face of N × N spans and M trimming arcs, against OCCT's
    BRepGProp (default rule, volume and area) on the same face."""
    from propgeo_occ.occ.gprop import run_gprops
    from propgeo_occ.occ.to_occ import face_to_occ
    from propgeo_occ.quadrature import integrate_faces, moment_terms

    out = []
    ns = (4, 8, 16, 32) if quick else (4, 8, 16, 32, 64)
    ms = (8, 32, 128) if quick else (8, 32, 128, 512)
    for series, pairs in (("trim_N", [(n, 16) for n in ns]), ("trim_M", [(16, m) for m in ms])):
        for n, m in pairs:
            face = _bumpy_face(n, m)
            origin = np.array([5.0, 5.0, 0.0])

            def run():
                return integrate_faces(Solid((face,)), origin, moment_terms, polynomial=True)

            sums, t_rim = timed(run, repeat)
            occ_face = face_to_occ(face, 1e-7)
            _, t_occ = timed(lambda: run_gprops(occ_face, None), repeat)
            out.append({"group": f"scaling_{series}", "name": f"{face.name}", "faces": 1, "n": n, "m": m,
                        "spans": n if series == "trim_N" else m,
                        "engines": {"rim": {"seconds": t_rim, "points": sums.n_points}, "occt_default": {"seconds": t_occ}}})
            print(f"  scaling {series} N={n:3d} M={m:4d} RIM {t_rim * 1e3:9.2f} ms ({sums.n_points} points)"
                  f"  OCCT default {t_occ * 1e3:8.2f} ms", flush=True)
    return out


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
            rim, t_rim, _ = timed_fresh(solid, repeat)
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
            tight = [e for e in rims if e["closure"] <= 1e-12 and e["loop_gaps"] == 0 and e["file_precision"] <= 1e-12]
            over = [e for e in tight if e["estimate"] > 1e-12 or e["limits"]]
            lines.append(f"target {g}: RIM error estimate <= 1e-12 (volume, area, centroid, inertia) with no limit hit "
                         f"on {len(tight) - len(over)} of the {len(tight)} solids that are exact to round-off (vector area "
                         f"<= 1e-12 of the area, no gaps between trimming curves, p-curves on their 3D edges to 1e-12 "
                         f"of the area); worst of them {max((e['estimate'] for e in tight), default=0):.1e}")
            gapped = [e for e in rims if e not in tight]
            if gapped:
                lines.append(f"{g}: the other {len(gapped)} solids are exact only to their file's precision (area it "
                             f"leaves undefined: median {statistics.median(e['file_precision'] for e in gapped):.1e} of "
                             f"the area, worst {max(e['file_precision'] for e in gapped):.1e}); their estimates carry it "
                             f"(median {statistics.median(e['estimate'] for e in gapped):.1e}, "
                             f"worst {max(e['estimate'] for e in gapped):.1e}, while RIM vs OCCT 1e-12 is at most "
                             f"{max(e['error'] for e in gapped):.1e})")
            lines.append(f"{g}: estimate covers the difference to a rule twice as fine (every block bisected once more) "
                         f"on {sum(e['refined_covered'] for e in rims)} of {len(rims)} solids; worst difference "
                         f"{max(e['vs_refined'] for e in rims):.1e}")
            lines.append(f"{g}: RIM vs its own fixed 28-point rule: worst {max(e['vs_high_order'] for e in rims):.1e} "
                         f"({len(rims)} solids)")
            limited = [r["name"] for r in rs if r["engines"]["rim"]["limits"]]
            lines.append(f"{g}: quadrature limits hit (in words, on the result): {len(limited)} solids"
                         + (f" ({', '.join(limited[:5])})" if limited else ""))
            lines.extend(_certificate_lines(rs))
            peaks = [r["peak_mb_file"] for r in rs if "peak_mb_file" in r]
            if peaks:
                lines.append(f"{g}: peak memory of a file's bench worker (our RIM, OCCT's rules and its meshes together): max "
                             f"{max(peaks):.0f} MB (the target is on the command's own process: see 'target memory')")
        if g == "scaling_trim_N" and len(rs) >= 3:
            lines.append(f"target {g}: fitted exponent of RIM time vs N (N x N spans, M = {rs[0]['m']} arcs): "
                         f"{fitted_exponent(rs):.2f} (target <= 2.1; cells grow as N^2)")
        elif g == "scaling_trim_M" and len(rs) >= 3:
            lines.append(f"target {g}: fitted exponent of RIM time vs M arcs (N = {rs[0]['n']}): "
                         f"{fitted_exponent(rs):.2f} (target <= 1.1)")
        elif g.startswith("scaling") and len(rs) >= 3:
            lines.append(f"{g}: fitted exponent of RIM time vs spans: {fitted_exponent(rs):.2f}")
    cb = [r for r in rows if r["group"] == "suite" and r["name"] == "c_beam"]
    if cb:
        e = cb[0]["engines"]
        lines.append(f"target C-beam: RIM {e['rim']['seconds'] * 1e3:.3f} ms vs OCCT default (twin) "
                     f"{e['occt_default']['seconds'] * 1e3:.3f} ms: ratio {e['rim']['seconds'] / e['occt_default']['seconds']:.2f} "
                     f"(target <= 0.5), RIM error {e['rim']['error']:.1e}")
    suite = [r for r in rows if r["group"] == "suite"]
    if suite:
        ratios = [r["engines"]["rim"]["seconds"] / r["engines"]["occt_default"]["seconds"] for r in suite]
        lines.append(f"target suite: median RIM / OCCT default = {statistics.median(ratios):.2f} (target <= 1), "
                     f"worst {max(ratios):.1f} ({suite[int(np.argmax(ratios))]['name']})")
        cached = [r["engines"]["rim_cached"]["seconds"] / r["engines"]["occt_default"]["seconds"] for r in suite]
        lines.append(f"suite: the same solid asked again (its moment sums kept on it): median RIM / OCCT default "
                     f"{statistics.median(cached):.2f}")
    corp = [r for r in rows if r["group"] == "corpus" and "engines" in r]
    if corp:
        t_rim = sum(r["engines"]["rim"]["seconds"] for r in corp)
        t_occ = sum(r["engines"]["occt_1e-9"]["seconds"] for r in corp)
        ratios = [r["engines"]["rim"]["seconds"] / r["engines"]["occt_1e-9"]["seconds"] for r in corp]
        k = int(np.argmax(ratios))
        lines.append(f"target corpus: total RIM time {t_rim:.2f} s / total OCCT adaptive (1e-9) {t_occ:.2f} s = "
                     f"{t_rim / t_occ:.2f} (target <= 0.5) over {len(corp)} solids")
        within = sum(1 for x in ratios if x <= 1.0)
        lines.append(f"target corpus: worst single solid RIM / OCCT adaptive (1e-9) = {ratios[k]:.2f} (target <= 1; "
                     f"{within} of {len(ratios)} solids within it): "
                     f"{corp[k]['name']} ({corp[k]['engines']['rim']['seconds'] * 1e3:.1f} ms vs "
                     f"{corp[k]['engines']['occt_1e-9']['seconds'] * 1e3:.1f} ms); median {statistics.median(ratios):.2f}")
        t_def = sum(r["engines"]["occt_default"]["seconds"] for r in corp)
        t_12 = sum(r["engines"]["occt_1e-12"]["seconds"] for r in corp)
        t_cached = sum(r["engines"]["rim_cached"]["seconds"] for r in corp)
        lines.append(f"target corpus: total RIM time {t_rim:.2f} s / total OCCT default {t_def:.2f} s = {t_rim / t_def:.2f} "
                     f"(target <= 1: exact, and faster than the inexact rule) over {len(corp)} solids")
        lines.append(f"corpus: totals OCCT 1e-12 {t_12:.2f} s; RIM asked again of the same solids (their moment sums kept) "
                     f"{t_cached:.2f} s")
    return lines


def _certificate_lines(rs) -> list[str]:
    cs = [(r["name"], r["certificate"], r["engines"]["rim"]["seconds"]) for r in rs if "certificate" in r]
    if not cs:
        return []
    q = lambda xs, p: float(np.quantile(np.array(xs), p))  # noqa: E731
    ratio = [c["ratio"] for _, c, _ in cs]
    k = int(np.argmax(ratio))
    over = [n for n, c, _ in cs if c["ratio"] > 30]
    vs = [c["estimate"] / max(c["vs_occt_centroid"], 1e-16) for _, c, _ in cs if math.isfinite(c["vs_occt_centroid"])]
    tight = [(n, c["estimate"]) for n, c, _ in cs if c["edge_tolerance"] <= 1e-4]
    wn, we = max(tight, key=lambda t: t[1]) if tight else ("", 0.0)
    share = [c["closure_seconds"] / t for _, c, t in cs]
    t_all = sum(t for _, _, t in cs)
    t_cl = sum(c["closure_seconds"] for _, c, _ in cs)
    far = [c["far_point"] for _, c, _ in cs]
    lines = [
        f"target corpus: volume estimate / max(other admissible closure, rule twice as fine, 1e-14 of the value): "
        f"median {statistics.median(ratio):.1f}, 90% {q(ratio, 0.9):.1f}, max {max(ratio):.1f} ({cs[k][0]}); "
        f"{len(over)} of {len(cs)} above 30 (target <= 30)" + (f": {', '.join(over[:4])}" if over else ""),
        f"corpus: volume estimate / max(|RIM - OCCT eps 1e-12 about our centroid|, 1e-16): median "
        f"{statistics.median(vs):.2g}, 10% {q(vs, 0.1):.2g}, 90% {q(vs, 0.9):.2g} ({len(vs)} solids; OCCT integrates "
        f"the faces open, so where they leave gaps it is the one that moves, and the ratio is small there)",
        f"target corpus: volume estimate on the {len(tight)} solids whose edge tolerances are <= 1e-4 of their size: "
        f"max {we:.1e} ({wn}) (target <= 1e-6)",
        f"target corpus: the gap closure's share of a solid's RIM time: median {statistics.median(share):.0%}, "
        f"max {max(share):.0%}, aggregate {t_cl / t_all:.0%} (target <= 10%)",
        f"corpus: integrals about a point 10 sizes away vs about the box centre: volume and centroid agree to "
        f"max {max(far):.1e} (median {statistics.median(far):.1e})",
    ]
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
            if "skipped" in r:
                out.append(f"| {r['group']} | {r['name']} | | skipped: {r['skipped'][:80]} |" + " |" * (len(engines) - 1))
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
    return "\n".join(out + part21_table(rows) + command_table(rows) + torsion_table(rows)) + "\n"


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
    leaky_box_plot(out / "closure_leaky_box.png")


def leaky_box_plot(path: Path) -> None:
    """The README's figure: a 40 x 20 x 10 box whose top face sits δ = 0.01 above its side
    faces' edges, its trim scaled by 1 + δ/40 (so the faces' vector areas no longer cancel); its
    volume taken about points up to 10 sizes away, from the faces alone (what an engine that
    does not close them gets) and closed by the ribbons, against the closed form (a box and a
    frustum)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sys.path.insert(0, str(ROOT / "tests"))
    from occ_builders import leaky_box
    from propgeo_occ.api.cad import solids_of
    from propgeo_occ.quadrature.moments import moment_terms
    from propgeo_occ.quadrature.solid import integrate_faces

    d, e = 0.01, 0.01 / 40
    (solid,) = solids_of(leaky_box(d, "scaled", eps=e))
    a1, a2 = 800.0, 800.0 * (1 + e) ** 2
    exact = 8000.0 + d / 3 * (a1 + a2 + math.sqrt(a1 * a2))
    c = 0.5 * (solid.box()[0] + solid.box()[1])
    shifts = np.linspace(-10, 10, 41) * solid.size
    open_, closed = [], []
    for z in shifts:
        o = c + np.array([0.0, 0.0, z])
        open_.append(integrate_faces(solid, o, moment_terms, polynomial=True, closure=False).value[1])
        closed.append(mass_properties(solid, origin=o).volume)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.semilogy(shifts / solid.size, np.maximum(np.abs(np.array(open_) - exact) / exact, 1e-17), "s-", ms=3,
                label="faces alone (open)")
    ax.semilogy(shifts / solid.size, np.maximum(np.abs(np.array(closed) - exact) / exact, 1e-17), "o-", ms=3,
                label="faces + ribbons + vertex patches (closed)")
    ax.set_title("leaky box (top 0.01 above its edges, trim scaled): volume about a point moved along z", fontsize=9)
    _finish(plt, fig, ax, "reference point offset along z [box diagonals]", "relative error vs closed form", path)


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
    ap.add_argument("--corpus", default=os.environ.get("PROPGEO_CORPUS", str(ROOT.parent / "shared" / "corpus")),
                    help="folder of STEP files (default $PROPGEO_CORPUS, else ../shared/corpus)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--quick", action="store_true", help="smaller scaling series, no corpus")
    ap.add_argument("--only", default=None,
                    help="comma-separated groups: suite,section,torsion,corpus,scaling,part21,command,cad,pipeline,cadquery,polyhedra,mass")
    ap.add_argument("--big-mb", type=float, default=200.0,
                    help="part21: size of the big file made from the corpus's largest (0: none)")
    ap.add_argument("--cases", default=None, help="suite: comma-separated case names only")
    ap.add_argument("--cadquery", default=os.environ.get("PROPGEO_CADQUERY"),
                    help="cadquery: a git repository of CadQuery/cadquery (its tests at v2.8.0 are run; "
                         "default $PROPGEO_CADQUERY)")
    args = ap.parse_args(argv)
    groups = set((args.only or "suite,section,torsion,corpus,scaling,part21,command,cad,pipeline,cadquery,polyhedra,mass")
                 .split(","))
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
    if "torsion" in groups:
        print("torsion:", flush=True)
        rows += bench_torsion()
        rows.append({"group": "torsion_convergence", "name": "J error vs unknowns",
                     "points": convergence_plot(out / "torsion_convergence.png")})
    corpus = Path(args.corpus)
    if "corpus" in groups and not args.quick and corpus.is_dir():
        print(f"corpus ({corpus}):", flush=True)
        rows += bench_corpus(corpus, args.repeat, args.workers)
    if "part21" in groups and not args.quick and corpus.is_dir():
        print("part21:", flush=True)
        rows += bench_part21(corpus, args.big_mb)
    if "command" in groups and not args.quick and corpus.is_dir():
        print("command:", flush=True)
        rows += bench_command(corpus)
    if "cad" in groups:
        print("cad:", flush=True)
        rows += bench_cad()
    if "pipeline" in groups and not args.quick and corpus.is_dir():
        print("pipeline:", flush=True)
        rows += bench_pipeline(corpus)
    if "cadquery" in groups and not args.quick:
        print("cadquery:", flush=True)
        rows += bench_cadquery(args.cadquery)
    if "mass" in groups:
        print("mass:", flush=True)
        rows += bench_mass(Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "propgeo-bench" / "mass")
    if "polyhedra" in groups:
        print("polyhedra:", flush=True)
        cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "propgeo-bench" / "polyhedra"
        rows += bench_polyhedra(cache, args.quick)
    if "scaling" in groups:
        print("scaling:", flush=True)
        rows += bench_scaling(args.repeat, args.quick)
        rows += bench_trim_scaling(args.repeat, args.quick)
    seconds = time.perf_counter() - t0
    lines = (summary(rows) + part21_lines(rows) + command_lines(rows) + pipeline_lines(rows) + torsion_lines(rows)
             + cadquery_lines(rows) + polyhedra_lines(rows) + mass_lines(rows))
    print("\n".join(lines))
    write_atomic(out / "bench.json", dumps({"seconds": seconds, "summary": lines, "rows": rows}))
    write_atomic(out / "bench.md", markdown(rows, lines, seconds))
    plots(rows, out)
    print(f"wrote {out / 'bench.md'}, bench.json, time_vs_faces.png, error_vs_time.png ({seconds:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

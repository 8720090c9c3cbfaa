"""Benchmark group ``torsion`` (imported by scripts/bench.py): our boundary-element torsion and
shear solve against sectionproperties' finite elements, in one run, on an I-beam with root
fillets, a channel and an angle (sectionproperties' own steel sections, exact arcs for us).

The reference for both is our solve at ``rtol=1e-13``. Ours: the time of
``section_properties(..., rtol=1e-8)`` (geometry and both boundary-element solves, the check
solve included), and the error it reaches in J. Theirs: meshes refined (mesh size halved, 16
to 96 chords per fillet) until J is within 1e-4 of the reference; the time of that run (mesh,
geometric and warping analysis), after a warm-up run that compiles its numba kernels.
Also writes ``torsion_convergence.png``: J's error against the number of unknowns, for our
grading depth and panel order on the L (a re-entrant corner) and the I-beam, and for
sectionproperties' meshes.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path


import propgeo_occ as pg
from propgeo_occ.sections import shapes
from propgeo_occ.sections.figure import PlaneFigure
from propgeo_occ.sections.section import Section
from propgeo_occ.sections import torsion as torsion_module

CASES = {
    "i_section": (dict(d=200, b=100, t_f=8.5, t_w=5.6, r=12), lambda: shapes.i_section(200, 100, 8.5, 5.6, 12)),
    "channel_section": (dict(d=250, b=90, t_f=15, t_w=8, r=12), lambda: shapes.channel_section(250, 90, 15, 8, 12)),
    "angle_section": (dict(d=150, b=90, t=12, r_r=10, r_t=5), lambda: shapes.angle_section(150, 90, 12, 10, 5)),
}
MESHES = ((16.0, 16), (8.0, 24), (4.0, 32), (2.0, 48), (1.0, 64), (0.5, 96))  # mesh size, chords per fillet


def _theirs(name: str, kwargs: dict, mesh: float, n_r: int):
    from sectionproperties.analysis import Section as SpSection
    import sectionproperties.pre.library as lib

    t = time.perf_counter()
    geom = getattr(lib, name)(**kwargs, n_r=n_r)
    geom.create_mesh(mesh_sizes=[mesh])
    s = SpSection(geom)
    s.calculate_geometric_properties()
    s.calculate_warping_properties()
    return s.get_j(), time.perf_counter() - t, s.num_nodes


def bench_torsion() -> list[dict]:
    warnings.simplefilter("ignore")
    rows = []
    _theirs("i_section", CASES["i_section"][0], 16.0, 8)  # numba compiles once
    for name, (kwargs, ours_of) in CASES.items():
        section = ours_of()
        ref = pg.section_properties(section, rtol=1e-13).j
        pg.section_properties(section, rtol=1e-8)  # first calls of numpy paths
        t = time.perf_counter()
        sp = pg.section_properties(section, rtol=1e-8)
        ours_s = time.perf_counter() - t
        sweep = []
        for mesh, n_r in MESHES:
            j, sec, nodes = _theirs(name, kwargs, mesh, n_r)
            sweep.append({"mesh": mesh, "n_r": n_r, "j": j, "seconds": sec, "nodes": nodes, "error": abs(j - ref) / ref})
            if abs(j - ref) <= 1e-4 * ref:
                break
        hit = next((s for s in sweep if s["error"] <= 1e-4), None)
        rows.append({"group": "torsion", "name": name, "ours_seconds": ours_s, "ours_error": abs(sp.j - ref) / ref,
                     "ours_estimate": sp.torsion.errors["j"] / ref, "ours_unknowns": sp.torsion.unknowns,
                     "theirs": sweep, "theirs_seconds": hit["seconds"] if hit else None,
                     "theirs_mesh": hit["mesh"] if hit else None})
        print(f"  {name}: ours {ours_s:.2f} s (error {rows[-1]['ours_error']:.1e}); sectionproperties "
              f"{hit['seconds'] if hit else float('nan'):.2f} s at mesh {hit['mesh'] if hit else '-'}", flush=True)
    return rows


def torsion_lines(rows: list[dict]) -> list[str]:
    rs = [r for r in rows if r["group"] == "torsion"]
    if not rs:
        return []
    ratios = [r["ours_seconds"] / r["theirs_seconds"] for r in rs if r["theirs_seconds"]]
    out = ["target torsion: ours to 1e-8 / sectionproperties to 1e-4, time ratio: "
           + ", ".join(f"{r['name']} {r['ours_seconds'] / r['theirs_seconds']:.2f}" if r["theirs_seconds"]
                       else f"{r['name']} (theirs never reached 1e-4)" for r in rs)
           + (f"; worst {max(ratios):.2f} (target <= 0.1)" if ratios else "")]
    out.append("torsion: our J error at rtol 1e-8 (estimate): " + ", ".join(
        f"{r['name']} {r['ours_error']:.1e} ({r['ours_estimate']:.1e}, {r['ours_unknowns']} nodes)" for r in rs))
    return out


def torsion_table(rows: list[dict]) -> list[str]:
    rs = [r for r in rows if r["group"] == "torsion"]
    if not rs:
        return []
    out = ["", "## Torsion: our BEM to 1e-8 against sectionproperties to 1e-4 (J)", "",
           "| section | ours [s] | our error | our estimate | sectionproperties [s] | its mesh | its error | ratio |",
           "|---|---|---|---|---|---|---|---|"]
    for r in rs:
        hit = next((s for s in r["theirs"] if s["mesh"] == r["theirs_mesh"]), r["theirs"][-1])
        ratio = f"{r['ours_seconds'] / r['theirs_seconds']:.2f}" if r["theirs_seconds"] else "-"
        out.append(f"| {r['name']} | {r['ours_seconds']:.2f} | {r['ours_error']:.1e} | {r['ours_estimate']:.1e} | "
                   f"{hit['seconds']:.2f} | {hit['mesh']:g} | {hit['error']:.1e} | {ratio} |")
    return out


def convergence_plot(path: Path) -> dict:
    """J's error against unknowns: our corner grading (rtol) at two panel orders and the panel
    order at the deepest grading, on the L and the I-beam, and sectionproperties' meshes on the
    I-beam; returns the points plotted."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    warnings.simplefilter("ignore")
    ell = Section.from_table([[0, 0], [2, 0], [2, 0.4], [0.4, 0.4], [0.4, 1.5], [0, 1.5]],
                             [[1, 2, 0], [2, 3, 0], [3, 4, 0], [4, 5, 0], [5, 6, 0], [6, 1, 0]])
    figures = {"L (270° corner)": ell, "I-beam (fillets)": CASES["i_section"][1]()}
    points: dict[str, list] = {}
    fig, ax = plt.subplots(figsize=(12, 5.5))
    for label, sec in figures.items():
        f = PlaneFigure.from_section(sec)
        ref = torsion_module.torsion_properties(f, rtol=1e-14).j
        geometry = pg.section_properties(sec, warping=False)
        # grading depth at two orders, and the order at the deepest grading
        sweeps = [(f"grading, {order} nodes/panel", [(order, r) for r in (5e-3, 1e-3, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12)])
                  for order in (8, 12)] + [("nodes/panel 6-16", [(o, 1e-12) for o in (6, 8, 10, 12, 14, 16)])]
        for (what, runs), marker in zip(sweeps, ("s-", "o-", "d:")):
            pts = []
            for order, rtol in runs:
                s = _single_solve(f, geometry, order, rtol)
                pts.append((s[0], max(abs(s[1] - ref) / ref, 1e-16)))
            points[f"{label}: {what}"] = pts
            n, e = zip(*pts)
            ax.loglog(n, e, marker, ms=4, label=f"BEM {label}: {what}")
    ref = torsion_module.torsion_properties(PlaneFigure.from_section(CASES["i_section"][1]()), rtol=1e-14).j
    pts = []
    for mesh, n_r in MESHES:
        j, _, nodes = _theirs("i_section", CASES["i_section"][0], mesh, n_r)
        pts.append((nodes, abs(j - ref) / ref))
    points["sectionproperties I-beam"] = pts
    n, e = zip(*pts)
    ax.loglog(n, e, "^--", ms=4, label="sectionproperties I-beam (6-node triangles, 16-96 chords per fillet)")
    ax.set_title("torsion constant J: relative error against unknowns", fontsize=9)
    ax.set_xlabel("unknowns (our boundary nodes; sectionproperties' mesh nodes)")
    ax.set_ylabel("relative error in J")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.subplots_adjust(left=0.08, right=0.6)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return points


def _single_solve(figure, g, order: int, rtol: float) -> tuple[int, float]:
    """One boundary-element solve (no check solve): its nodes and J."""
    import math

    frame = torsion_module._Frame.of(figure, g)
    s = torsion_module._solve(figure, frame, 0.0, order, rtol)
    return s.unknowns, math.ldexp(s.values["j"], -4 * frame.e)

"""A :class:`~propgeo_occ.translation.pairs.Comparison` as text, strict JSON and a self-contained
HTML page (the batch report's escaping and atomic writes; the two parts side by side, and A
coloured by its deviation from B)."""

from __future__ import annotations

import base64
import html
import io
import math
from pathlib import Path

from ..io import dumps, write_atomic
from .pairs import Comparison, PairReport


def _g(x: float) -> str:
    return f"{x:.3g}" if math.isfinite(x) else "—"


def _face_text(p: PairReport) -> list[str]:
    f = p.faces
    out = [f"    faces by type: A {f.types_a}, B {f.types_b}"]
    for i, ta, j, tb in f.changed[:10]:
        out.append(f"    face {i + 1} of A ({ta}) is face {j + 1} of B ({tb}): its surface type changed")
    for i, js in f.split[:10]:
        out.append(f"    face {i + 1} of A is split in B into faces {', '.join(str(j + 1) for j in js)}")
    for j, is_ in f.merged[:10]:
        out.append(f"    face {j + 1} of B merges faces {', '.join(str(i + 1) for i in is_)} of A")
    if f.missing_in_b:
        out.append(f"    faces of A with no counterpart in B within {p.deviation_tolerance:.2g}: "
                   + ", ".join(str(i + 1) for i in f.missing_in_b[:20]))
    if f.missing_in_a:
        out.append(f"    faces of B with no counterpart in A within {p.deviation_tolerance:.2g}: "
                   + ", ".join(str(i + 1) for i in f.missing_in_a[:20]))
    if f.partly_b:
        out.append(f"    faces of A that differ from B in part (beyond {p.deviation_tolerance:.2g} on at most half their area): "
                   + ", ".join(str(i + 1) for i in f.partly_b[:20]))
    if f.partly_a:
        out.append("    faces of B that differ from A in part: " + ", ".join(str(i + 1) for i in f.partly_a[:20]))
    if f.not_sampled:
        out.append(f"    {f.not_sampled} faces not sampled (time budget)")
    return out


def comparison_text(c: Comparison) -> str:
    u = c.unit
    lines = [f"A: {c.path_a}", f"B: {c.path_b}",
             f"{len(c.pairs)} bodies matched (by {c.matched_by}), {sum(x.side == 'A' for x in c.unmatched)} only in A, "
             f"{sum(x.side == 'B' for x in c.unmatched)} only in B; lengths in {u}; verdict: {c.verdict} "
             f"({c.seconds:.1f} s)"]
    lines += [f"note: {n}" for n in c.notes]
    for p in c.pairs:
        lines.append(f"  {p.a}  ↔  {p.b}: {p.verdict}")
        lines.append(f"    volume {p.props_a.volume:.12g} / {p.props_b.volume:.12g} {u}³, area {p.props_a.area:.12g} / "
                     f"{p.props_b.area:.12g} {u}²")
        lines.append("    relative differences (allowed by the two estimates): " + ", ".join(
            f"{d.quantity} {_g(d.relative)} ({_g(d.allowed)})" for d in p.differences))
        w = p.deviation_ab.worst(1)
        where = f" at ({', '.join(f'{x:.6g}' for x in w[0].where)}) on face {w[0].index + 1} of A" if w and w[0].max > 0 else ""
        lines.append(f"    deviation: max {_g(p.hausdorff)} {u} (A→B {_g(p.deviation_ab.max)}{where}, B→A "
                     f"{_g(p.deviation_ba.max)}), RMS A→B {_g(p.deviation_ab.rms)} {u}, B→A {_g(p.deviation_ba.rms)} {u}; "
                     f"tolerance {_g(p.deviation_tolerance)}, files' precision {_g(p.deviation_allowed)}")
        lines += [f"    note: {r}" for r in p.reasons]
        lines += _face_text(p)
    for x in c.unmatched:
        lines.append(f"  only in {x.side}: {x.name}: {x.why}")
    return "\n".join(lines)


def _deviation_dict(d) -> dict:
    return {"max": d.max, "rms": d.rms, "where": list(d.where), "points": d.points, "seconds": d.seconds,
            "complete": d.complete,
            "worst_faces": [{"face": f.index + 1, "name": f.name, "max": f.max, "rms": f.rms, "where": list(f.where),
                             "area": f.area} for f in d.worst(5)]}


def comparison_dict(c: Comparison) -> dict:
    pairs = []
    for p in c.pairs:
        f = p.faces
        pairs.append({
            "a": p.a, "b": p.b, "verdict": str(p.verdict), "match_cost": p.match_cost, "reasons": list(p.reasons),
            "a_properties": p.props_a.to_dict(), "b_properties": p.props_b.to_dict(),
            "differences": {d.quantity: {"relative": d.relative, "allowed": d.allowed, "tolerance": d.tolerance,
                                         "verdict": str(d.verdict)} for d in p.differences},
            "deviation": {"hausdorff": p.hausdorff, "tolerance": p.deviation_tolerance, "allowed": p.deviation_allowed,
                          "verdict": str(p.deviation_verdict), "a_to_b": _deviation_dict(p.deviation_ab),
                          "b_to_a": _deviation_dict(p.deviation_ba)},
            "faces": {"types_a": f.types_a, "types_b": f.types_b,
                      "changed": [{"a": i + 1, "a_type": ta, "b": j + 1, "b_type": tb} for i, ta, j, tb in f.changed],
                      "split": [{"a": i + 1, "b": [j + 1 for j in js]} for i, js in f.split],
                      "merged": [{"b": j + 1, "a": [i + 1 for i in is_]} for j, is_ in f.merged],
                      "missing_in_b": [i + 1 for i in f.missing_in_b], "missing_in_a": [i + 1 for i in f.missing_in_a],
                      "partly_b": [i + 1 for i in f.partly_b], "partly_a": [i + 1 for i in f.partly_a],
                      "not_sampled": f.not_sampled},
        })
    s = c.settings
    return {"a": c.path_a, "b": c.path_b, "unit": c.unit, "verdict": str(c.verdict), "matched_by": c.matched_by,
            "scale": c.scale, "notes": list(c.notes), "seconds": c.seconds,
            "settings": {"properties": s.properties, "deviation": s.deviation, "match": s.match, "budget": s.budget},
            "pairs": pairs, "unmatched": [{"side": x.side, "name": x.name, "why": x.why} for x in c.unmatched]}


def _deviation_picture(c: Comparison) -> str:
    """A's sample points coloured by their distance to B (the pair with the largest deviation)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    if not c.pairs:
        return ""
    p = max(c.pairs, key=lambda q: q.hausdorff)
    if p.hausdorff <= 0 or p.deviation_ab.cloud is None:
        return ""
    pts, d = p.deviation_ab.cloud
    fig = plt.figure(figsize=(5, 4), dpi=80)
    try:
        ax = fig.add_subplot(projection="3d")
        sc = ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], c=d, s=2, cmap="viridis")
        fig.colorbar(sc, ax=ax, shrink=0.7, label=f"distance to B ({c.unit})")
        ax.set_title(f"{p.a}: deviation from B", fontsize=8)
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
    finally:
        plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode()


def comparison_html(c: Comparison, pictures: bool = True) -> str:
    from ..occ.pictures import thumbnail

    e = html.escape
    h = ["<!DOCTYPE html><html><head><meta charset='utf-8'><title>propgeo compare</title><style>"
         "body{font-family:sans-serif;margin:1.5em}table{border-collapse:collapse;font-size:12px}"
         "td,th{border:1px solid #ccc;padding:3px 6px}th{background:#f0f0f0}.differs{background:#fddbc7}"
         ".pics{display:flex;gap:12px}</style></head><body><h1>propgeo compare</h1>",
         f"<p>A: {e(c.path_a)}<br>B: {e(c.path_b)}<br>verdict: <b>{e(str(c.verdict))}</b>; {len(c.pairs)} pairs matched "
         f"by {e(c.matched_by)}; lengths in {e(c.unit)}</p>"]
    h += [f"<p>note: {e(n)}</p>" for n in c.notes]
    if pictures:
        size = max((p.props_a.area ** 0.5 for p in c.pairs), default=1.0) * 2
        h.append("<div class='pics'>")
        for side in ("A", "B"):
            shapes = c.shapes.get(side, [])
            if shapes:
                h.append(f"<div><img alt='{side}' src='data:image/png;base64,{thumbnail(shapes, size)}'><br>{side}</div>")
        dev = _deviation_picture(c)
        if dev:
            h.append(f"<div><img alt='deviation' src='data:image/png;base64,{dev}'><br>A coloured by deviation</div>")
        h.append("</div>")
    h.append("<table id='pairs'><tr><th>A</th><th>B</th><th>verdict</th><th>Δ volume</th><th>Δ area</th><th>Δ centroid</th>"
             "<th>Δ inertia</th><th>max deviation</th><th>RMS A→B</th><th>face findings</th></tr>")
    for p in c.pairs:
        d = {x.quantity: x for x in p.differences}
        f = p.faces
        finds = "; ".join(filter(None, [f"{len(f.changed)} type changes" if f.changed else "",
                                        f"{len(f.split)} split" if f.split else "", f"{len(f.merged)} merged" if f.merged else "",
                                        f"{len(f.missing_in_b)} missing in B" if f.missing_in_b else "",
                                        f"{len(f.missing_in_a)} missing in A" if f.missing_in_a else ""]))
        cls = "differs" if p.verdict.is_failure else ""
        h.append(f"<tr class='{cls}'><td>{e(p.a)}</td><td>{e(p.b)}</td><td>{e(str(p.verdict))}</td>"
                 + "".join(f"<td>{_g(d[q].relative)}</td>" for q in ("volume", "area", "centroid", "inertia"))
                 + f"<td>{_g(p.hausdorff)}</td><td>{_g(p.deviation_ab.rms)}</td><td>{e(finds)}</td></tr>")
    h.append("</table>")
    if c.unmatched:
        h.append("<h2>Unmatched</h2><ul>" + "".join(f"<li>only in {e(x.side)}: {e(x.name)}: {e(x.why)}</li>"
                                                    for x in c.unmatched) + "</ul>")
    h.append("</body></html>")
    return "\n".join(h)


def write_comparison(c: Comparison, out: Path, pictures: bool = True) -> None:
    """compare.html, compare.json and compare.txt in ``out`` (each written atomically)."""
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "compare.json", dumps(comparison_dict(c)))
    write_atomic(out / "compare.txt", comparison_text(c) + "\n")
    write_atomic(out / "compare.html", comparison_html(c, pictures))


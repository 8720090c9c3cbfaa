"""A :class:`~propgeo_occ.translation.pairs.Comparison` as text, strict JSON and a self-contained
HTML page (built with the one HTML helper, written atomically; the two parts side by side, and A
coloured by its deviation from B)."""

from __future__ import annotations

from pathlib import Path

from ..io import dumps, write_atomic
from ..translation.pairs import Comparison, PairReport, PairVerdict
from ..text import count
from .cells import g3 as _g, visible_lines
from .html import esc, page, png, table


SHOWN = 20  # items of a list printed before "and N more" (compare.json has them all)


def _listed(items, show=str) -> str:
    """The items, the first SHOWN of them if there are more, then how many are left out."""
    items = list(items)
    text = ", ".join(show(x) for x in items[:SHOWN])
    return text + (f" and {len(items) - SHOWN} more (all in compare.json)" if len(items) > SHOWN else "")


def _face_lines(p: PairReport) -> list[str]:
    """The face findings, one line each (every list ends in "and N more" when it is cut)."""
    f = p.faces
    tol = _g(p.deviation_tolerance)
    out = []

    def block(rows, line):
        out.extend(line(r) for r in rows[:SHOWN])
        if len(rows) > SHOWN:
            out.append(f"and {len(rows) - SHOWN} more (all in compare.json)")

    block(f.changed, lambda r: f"face {r[0] + 1} of A ({r[1]}) is face {r[2] + 1} of B ({r[3]}): its surface type changed")
    block(f.split, lambda r: f"face {r[0] + 1} of A is split in B into faces {', '.join(str(j + 1) for j in r[1])}")
    block(f.merged, lambda r: f"face {r[0] + 1} of B merges faces {', '.join(str(i + 1) for i in r[1])} of A")
    num = lambda i: str(i + 1)  # noqa: E731
    if f.missing_in_b:
        out.append(f"{count(len(f.missing_in_b), 'face')} of A with no counterpart in B within {tol}: {_listed(f.missing_in_b, num)}")
    if f.missing_in_a:
        out.append(f"{count(len(f.missing_in_a), 'face')} of B with no counterpart in A within {tol}: {_listed(f.missing_in_a, num)}")
    if f.partly_b:
        out.append(f"{count(len(f.partly_b), 'face')} of A that differ from B in part (beyond {tol} on at most half their area): "
                   + _listed(f.partly_b, num))
    if f.partly_a:
        out.append(f"{count(len(f.partly_a), 'face')} of B that differ from A in part: " + _listed(f.partly_a, num))
    if f.not_sampled:
        out.append(f"{count(f.not_sampled, 'face')} not sampled (time budget)")
    return out


def _face_text(p: PairReport) -> list[str]:
    f = p.faces
    return [f"    faces by type: A {f.types_a}, B {f.types_b}"] + [f"    {x}" for x in _face_lines(p)]


def comparison_text(c: Comparison) -> str:
    u = c.unit
    lines = [f"A: {c.path_a}", f"B: {c.path_b}",
             f"{count(len(c.pairs), 'body', 'bodies')} matched (by {c.matched_by}), {sum(x.side == 'A' for x in c.unmatched)} only in A, "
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
        lines += [f"    why: {r.text}" for r in p.reasons]
        lines += _face_text(p)
    for x in c.unmatched:
        lines.append(f"  only in {x.side}: {x.name}: {x.why}")
    return visible_lines(lines)


def _deviation_dict(d) -> dict:
    return {"max": d.max, "rms": d.rms, "where": list(d.where), "points": d.points, "seconds": d.seconds,
            "complete": d.complete, "bound": d.bound, "verified": d.verified, "uncertain": d.uncertain,
            "worst_faces": [{"face": f.index + 1, "name": f.name, "max": f.max, "rms": f.rms, "where": list(f.where),
                             "area": f.area} for f in d.worst(5)]}


def _reason_dict(r) -> dict:
    return {"what": r.what, "verdict": str(r.verdict), "value": r.value, "limit": r.limit, "text": r.text}


def comparison_dict(c: Comparison) -> dict:
    pairs = []
    for p in c.pairs:
        f = p.faces
        pairs.append({
            "a": p.a, "b": p.b, "verdict": str(p.verdict), "match_cost": p.match_cost, "reasons": [_reason_dict(r) for r in p.reasons],
            "all_reasons": [_reason_dict(r) for r in p.all_reasons()],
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


PAGE_CSS = ("body{max-width:1220px}table{font-size:13px;width:100%;table-layout:fixed}td,th{overflow-wrap:anywhere}"
            ".differs{background:#fddbc7}.undecided{background:#fff3bf}.verdict{font-size:1.1em}.why li{margin:.15em 0}"
            "img.where{width:100%;max-width:1180px;height:auto;border:1px solid #ddd}.small{font-size:12px;color:#555}")
PICTURES = 6  # pairs drawn: those that do not pass first, then the largest deviations


def comparison_html(c: Comparison, pictures: bool = True) -> str:
    """A page a CAD engineer reads at 1280 px: the verdict and why, a table of the pairs, and for
    the pairs that matter a picture of where (A coloured by deviation, B by face findings, the
    worst point marked, three views to scale), with the face findings listed under it."""
    from ..translation.picture import deviation_picture

    e = esc
    h = [f"<p>A: {e(c.path_a)}<br>B: {e(c.path_b)}</p>",
         f"<p class='verdict'>verdict: <b id='verdict'>{e(c.verdict)}</b> — {count(len(c.pairs), 'body', 'bodies')} matched by "
         f"{e(c.matched_by)}, {sum(x.side == 'A' for x in c.unmatched)} only in A, "
         f"{sum(x.side == 'B' for x in c.unmatched)} only in B; lengths in {e(c.unit)}; {c.seconds:.1f} s</p>"]
    h += [f"<p>note: {e(n)}</p>" for n in c.notes]
    if c.unmatched:
        h.append("<h2>Bodies without a partner</h2><ul class='why'>" + "".join(
            f"<li>only in {e(x.side)}: {e(x.name)}: {e(x.why)}</li>" for x in c.unmatched) + "</ul>")
    rows, classes = [], []
    for p in c.pairs:
        d = {x.quantity: x for x in p.differences}
        classes.append({PairVerdict.DIFFERS: "differs", PairVerdict.UNDECIDED: "undecided"}.get(p.verdict, ""))
        rows.append([p.a, p.b, str(p.verdict)] + [_g(d[q].relative) for q in ("volume", "area", "centroid", "inertia")]
                    + [_g(p.hausdorff), _g(p.deviation_ab.rms)])
    h.append("<h2>Pairs</h2>" + table(
        ["A", "B", "verdict", "Δ volume", "Δ area", "Δ centroid", "Δ inertia", f"max deviation ({c.unit})",
         f"RMS A→B ({c.unit})"], rows, id="pairs", row_classes=classes,
        widths=("18%", "18%", "12%", "8%", "8%", "8%", "8%", "10%", "10%")))
    order = sorted(range(len(c.pairs)), key=lambda k: (not c.pairs[k].verdict.is_failure, -c.pairs[k].hausdorff))
    shown = order[:PICTURES]
    for k in order:
        p = c.pairs[k]
        h.append(f"<h2>{e(p.a)} ↔ {e(p.b)}: {e(p.verdict)}</h2><ul class='why'>"
                 + "".join(f"<li>{e(r.text)}</li>" for r in p.reasons) + "</ul>")
        placed = c.shapes.get("pairs", [])
        if pictures and k in shown and k < len(placed):
            sa, pa, sb, pb = placed[k]
            picture = deviation_picture(p, sa, sb, c.unit, pa, pb)
            if picture:
                h.append(png(picture, f"where {p.a} and {p.b} differ", cls="where"))
        lines = _face_lines(p)
        if lines:
            h.append("<ul class='small'>" + "".join(f"<li>{e(x)}</li>" for x in lines) + "</ul>")
    if pictures and len(order) > PICTURES:
        h.append(f"<p class='small'>pictures of {PICTURES} of {len(order)} pairs (those that do not pass, then the "
                 "largest deviations); every pair's findings are above and in compare.json</p>")
    return page("propgeo compare", h, PAGE_CSS)


def write_comparison(c: Comparison, out: Path, pictures: bool = True) -> None:
    """compare.html, compare.json and compare.txt in ``out`` (each written atomically)."""
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "compare.json", dumps(comparison_dict(c)))
    write_atomic(out / "compare.txt", comparison_text(c) + "\n")
    write_atomic(out / "compare.html", comparison_html(c, pictures))


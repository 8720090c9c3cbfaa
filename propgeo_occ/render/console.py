"""The console forms of results: a solid's properties, a file's report, a plane section's
properties, and the first thing behind a failing verdict (one line for the terminal summary)."""

from __future__ import annotations

import numpy as np

from ..analysis.reports import ValueVerdict
from ..io import dumps
from ..stepfile.validation import format_value
from ..units import units_phrase
from ..text import count
from .cells import visible_lines


def props_table(props, title: str) -> str:
    e = props.error
    fmt = lambda a: "  ".join(f"{x + 0.0: .15g}" for x in np.ravel(a))  # + 0.0: no -0
    lines = [
        title,
        f"  volume             {props.volume:.15g}   (± {e.volume:.1e})",
        f"  surface area       {props.area:.15g}   (± {e.area:.1e})",
        f"  centroid           {fmt(props.centroid)}   (± {e.centroid.max():.1e})",
        "  inertia about the centroid (OCCT convention, off-diagonals = -products):",
    ]
    lines += [f"    {fmt(row)}" for row in props.inertia]
    lines += [f"                     (± {e.inertia.max():.1e})", f"  principal moments  {fmt(props.principal_moments)}"]
    if props.principal_axes_defined:
        lines.append("  principal axes (rows):")
        lines += [f"    {fmt(row)}" for row in props.principal_axes]
    else:
        lines.append("  principal axes: not unique (two or more principal moments are equal within their estimate)")
    return visible_lines(lines)


def props_json(props) -> str:
    d = props.to_dict()
    keys = ("volume", "area", "centroid", "inertia", "principal_moments", "principal_axes", "error")
    out = {k: d[k] for k in keys}
    if not props.principal_axes_defined:
        out["principal_axes"] = None  # not unique: equal principal moments
    return dumps(out, indent=2)


ROUND_OFF_DEG = 64 * 90 * 2.0 ** -52  # an angle this small is round-off of the axes' computation

SECTION_ROWS = (
    ("area", "area"), ("perimeter", "perimeter (outer)"), ("boundary_length", "boundary length (all loops)"),
    ("qx", "first moment qx = ∫y dA"), ("qy", "first moment qy = ∫x dA"), ("cx", "centroid x"), ("cy", "centroid y"),
    ("ixx_g", "ixx_g = ∫y² dA"), ("iyy_g", "iyy_g = ∫x² dA"), ("ixy_g", "ixy_g = ∫xy dA"),
    ("ixx_c", "ixx_c (centroidal)"), ("iyy_c", "iyy_c"), ("ixy_c", "ixy_c"), ("ip_c", "polar ip_c"),
    ("i11_c", "i11_c (principal, major)"), ("i22_c", "i22_c (principal, minor)"), ("phi", "phi [deg]"),
    ("rx_c", "rx_c"), ("ry_c", "ry_c"), ("r11_c", "r11_c"), ("r22_c", "r22_c"),
    ("zxx_plus", "zxx+"), ("zxx_minus", "zxx-"), ("zyy_plus", "zyy+"), ("zyy_minus", "zyy-"),
    ("z11_plus", "z11+"), ("z11_minus", "z11-"), ("z22_plus", "z22+"), ("z22_minus", "z22-"),
    ("sxx", "plastic sxx"), ("syy", "plastic syy"), ("s11", "plastic s11"), ("s22", "plastic s22"),
    ("y_pc", "x-axis PNA at y ="), ("x_pc", "y-axis PNA at x ="), ("pna_11", "11 PNA offset (along 2)"),
    ("pna_22", "22 PNA offset (along 1)"),
)
TORSION_ROWS = (
    ("j", "torsion constant j"), ("gamma", "warping constant gamma"),
    ("x_se", "shear centre x_se (elastic)"), ("y_se", "shear centre y_se (elastic)"),
    ("x_st", "shear centre x_st (Trefftz)"), ("y_st", "shear centre y_st (Trefftz)"),
    ("a_sx", "shear area a_sx"), ("a_sy", "shear area a_sy"),
)


def section_text(figure, props, in_part: dict | None = None, plot=None) -> str:
    """A plane figure's section properties, one per line with its estimate, then torsion and
    shear; ``in_part``: the centroid, axes and shear centre of a STEP face in the part's frame."""
    lines: list[str] = []
    unit = f" (lengths in {props.units})" if props.units else ""
    holes = sum(l.is_hole for l in figure.loops)
    lines.append(f"{figure.source}: {len(figure.loops)} loop(s), {holes} hole(s){unit}")
    if figure.frame is not None:
        o, ex, ey = (", ".join(f"{x:.6g}" for x in v) for v in figure.frame)
        lines.append(f"  plane frame (the coordinates below are in it): origin ({o}), x ({ex}), y ({ey})")
        for name, v in (in_part or {}).items():
            lines.append(f"  {name.replace('_', ' ') + ' in the part':28s} ({', '.join(f'{x:.15g}' for x in v)})")
    for key, label in SECTION_ROWS:
        value = getattr(props, key) + 0.0  # + 0.0: no -0
        if key == "phi" and abs(value) <= props.errors[key] + ROUND_OFF_DEG:
            value = 0.0  # an angle of round-off size is no angle: 0, with its estimate
        lines.append(f"  {label:28s} {value: .15g}   (± {props.errors[key]:.1e})")
    if props.torsion is not None:
        t = props.torsion
        frame = "the plane frame" if figure.frame is not None else "the figure's axes"
        lines.append(f"  torsion and shear (boundary elements, {t.unknowns} nodes, nu = {t.nu:g}; positions in {frame}):")
        for key, label in TORSION_ROWS:
            lines.append(f"  {label:28s} {getattr(t, key): .15g}   (± {t.errors[key]:.1e})")
    if props.note:
        lines.append(f"  note: {props.note}")
    if plot:
        lines.append(f"  plot: {plot}")
    return visible_lines(lines)


def what_differs(result: dict) -> str:
    """The first thing behind a file's failing verdict: a body and its reason, a validation
    property and its difference, or a compared pair and its first reason ('' when none)."""
    result = result.get("report", result)  # a batch row holds the file's report under "report"
    for b in result.get("solids", []):
        if b.get("verdict") not in (None, "pass") and b.get("reason"):
            return f"{b.get('name', 'a body')}: {b['reason']}"
    for v in result.get("validation_properties", []):
        if v.get("verdict") not in (None, "agrees", "pass") and not v.get("explained"):
            diff = v.get("rim_rel_diff")
            return (f"its {v.get('kind')} of {v.get('target') or v.get('attached_to')!r} {v.get('verdict')}"
                    + (f": the file's value is {diff:.1e} off ours" if diff else ""))
    for p in result.get("pairs", []):
        if p.get("verdict") != "pass" and p.get("reasons"):
            return f"{p.get('a')} / {p.get('b')}: {p['reasons'][0]['text']}"
    return ""


def props_report_text(rep) -> str:
    """The console form of a :class:`~propgeo_occ.analysis.reports.FileReport`."""
    u = rep.unit
    lines = [f"{rep.path}  ({units_phrase(u, rep.file_unit)})"]
    for b in rep.bodies:
        src = b.rim if b.rim is not None else b.occt_adaptive
        engine = "RIM" if b.rim is not None else "OCCT adaptive"
        at = f", placed at ({', '.join(f'{x:.6g}' for x in b.position)}) {u}" if b.position is not None else ""
        lines.append(f"  {b.name}  [{b.kind}, {count(b.faces, 'face')}, {b.status}{at}]")
        if src is not None:
            e = src.error
            c = ", ".join(f"{x:.10g}" for x in src.centroid)
            est = lambda x: f"± {x:.1e}" if np.isfinite(x) else "no estimate"  # noqa: E731
            lines.append(f"      volume {src.volume:.12g} {u}³ ({est(e.volume)}), area {src.area:.12g} {u}² "
                         f"({est(e.area)}), centroid ({c}) {u}   [{engine}]")
        elif b.rim_surface is not None:
            s_ = b.rim_surface
            c = ", ".join(f"{x:.10g}" for x in s_.centroid)
            lines.append(f"      area {s_.area:.12g} {u}² (± {s_.area_error:.1e}), area centroid ({c}) {u}   [RIM; no volume]")
        for d in b.diagnostics:
            lines.append(f"      note: {d}")
        cmp = b.comparison().get("occt_adaptive")
        if cmp:
            lines.append("      RIM vs OCCT adaptive (relative): " + ", ".join(f"{k} {v:.1e}" for k, v in cmp.items()))
        if b.verdict is not None:
            lines.append(f"      verdict: {b.verdict}" + (f" ({b.reason})" if b.reason else ""))
        lines += face_check_lines(b, u)
        lines += _body_mass_lines(rep, b, u)
    if rep.total is not None and len([b for b in rep.bodies if b.rim is not None]) > 1:
        t = rep.total
        lines.append(f"  total: volume {t.volume:.12g} {u}³, area {t.area:.12g} {u}², centroid ("
                     + ", ".join(f"{x:.10g}" for x in t.centroid) + f") {u}")
    lines += mass_lines(rep)
    if rep.validation:
        lines.append("  validation properties in the file (what they are attached to; the file's value; ours and "
                     "OCCT's relative difference; verdict):")
        reported: dict[str, list] = {}
        for v in rep.validation:
            if v.verdict is ValueVerdict.REPORTED:
                reported.setdefault(v.target, []).append(v)
            else:
                lines.append("    " + validation_line(v))
        if reported:
            n = sum(len(r) for r in reported.values())
            counts = [f"{v.kind} {v.file_value}" for r in reported.values() for v in r
                      if v.kind.startswith("number of") and isinstance(v.file_value, int)]
            shown = counts[:6]
            lines.append(f"    and {n} pmi, tessellated or attribute validation values on {len(reported)} targets, "
                         "reported as read, not judged (--json lists them)"
                         + (": " + ", ".join(shown) + (f" and {len(counts) - len(shown)} more counts" if len(counts) > 6 else "")
                            if shown else ""))
    if rep.verdict is not None:
        lines.append(f"  verdict: {rep.verdict} (RIM against OCCT, and the file's own validation properties; as "
                     "propgeo validate gives it)")
    return visible_lines(lines)


def _point(x, u: str) -> str:
    return "(" + ", ".join(f"{c + 0.0:.10g}" for c in x) + f") {u}"


def _body_mass_lines(rep, b, u: str) -> list[str]:
    m = rep.masses
    if m is None:
        return []
    bm = m.bodies[rep.bodies.index(b)]
    mat = bm.material
    if mat is None:
        return ["      material: none in the file or the map (its mass is unknown: --materials gives one)"]
    what = f"{mat.name or 'unnamed'} ({'the file' if mat.source == 'file' else 'the map: ' + mat.detail})"
    if bm.props is None:
        why = mat.problem or "no density given"
        return [f"      material: {what}; no mass: {why}"]
    p = bm.props
    return [f"      material: {what}, density {mat.density:.6g} kg/m³: mass {p.mass:.10g} {m.mass_unit} "
            f"(± {p.error.mass + p.file_precision.mass:.1e}), centre of mass {_point(p.centroid, u)}"]


def mass_lines(rep) -> list[str]:
    """The assembly's masses (each node: mass, share of the total, centre of mass), the overlaps
    found, and the total's inertia about the user's frame."""
    m = rep.masses
    if m is None or not m.nodes or all(n.props is None for n in m.nodes):
        return []
    u, mu = rep.unit, m.mass_unit
    total = m.nodes[0].props.mass if m.nodes[0].props is not None else None
    out = [f"  mass by assembly node (mass in {mu}, centre of mass in {u}; inertia in {mu}·{u}² in --json):"]
    for n in m.nodes:
        pad = "    " + "  " * n.depth
        if n.props is None:
            out.append(f"{pad}{n.label}  [{count(n.bodies, 'body', 'bodies')}]  no mass: no body under it has a density")
            continue
        share = f" ({100 * n.props.mass / total:.3g} % of the total)" if total else ""
        gap = f"  [incomplete: {count(len(n.missing), 'body', 'bodies')} without a density]" if n.missing else ""
        out.append(f"{pad}{n.label}  [{count(n.bodies, 'body', 'bodies')}]  mass {n.props.mass:.10g}{share}, "
                   f"centre of mass {_point(n.props.centroid, u)}{gap}")
    for o in m.overlaps:
        mass = f", {o.mass:.6g} {mu} counted twice" if o.mass is not None else ""
        out.append(f"  overlap: {o.a} and {o.b} share {o.volume:.10g} {u}³ (± {o.error:.1e}{mass}; {o.how})")
    if m.overlaps:
        out.append("  the total " + ("has the overlaps taken out (--overlaps subtract)" if m.overlaps_subtracted else
                                     "keeps them (each counted in both bodies; --overlaps subtract takes them out)"))
    if m.about is not None:
        a = m.about
        out.append(f"  inertia of the total about {_point(a.point, u)}, axes (rows) "
                   + "; ".join("(" + ", ".join(f"{c + 0.0:.6g}" for c in row) + ")" for row in a.axes) + f", in {mu}·{u}²:")
        out += ["    " + "  ".join(f"{x + 0.0: .12g}" for x in row) for row in a.tensor]
        out.append(f"    (± {float(np.max(a.error)):.1e}); principal moments "
                   + ", ".join(f"{x:.12g}" for x in a.principal_moments))
    return out


def validation_line(v) -> str:
    """One validation property: what, where, the file's value, the comparison, the verdict."""
    head = f"{v.kind} of {v.target!r} ({v.attached_to}): {format_value(v.file_value)}"
    found = [f"{k} {d:.1e}" for k, d in (("RIM", v.rim_rel_diff), ("OCCT", v.occt_rel_diff)) if d is not None]
    parts = [head]
    if found:
        parts.append(", ".join(found) + (f" (vs {v.matched})" if v.matched else ""))
    parts.append(str(v.verdict) if v.verdict is not None else "")
    if v.note:
        parts.append(v.note)
    return "; ".join(p for p in parts if p)


def face_check_lines(b, u: str) -> list[str]:
    """The per-face cross-check of a body: the faces where RIM and OCCT (eps 1e-12) disagree."""
    if not b.face_checks:
        return []
    bad = sorted((c for c in b.face_checks if c.cause), key=lambda c: -c.difference)
    moments = [c.moment_difference for c in b.face_checks if c.rim_moments]
    worst = f"; volume and moments about one point agree to {max(moments):.1e} of the solid's" if moments else ""
    out = [f"      faces: {len(b.face_checks)} checked against OCCT (eps 1e-12 and default){worst}; "
           f"{len(bad)} to explain (area beyond 1e-12 of it, or moments beyond 1e-9)" + (":" if bad else "")]
    for c in bad:
        out.append(f"        face {c.index}: area {c.rim:.12g} {u}², OCCT {c.occt_tight:.12g} (default {c.occt_default:.12g});"
                   f" differ {c.difference:.2g}, RIM estimate {c.rim_error:.2g}"
                   f" ({'covers it' if c.covered else 'does not cover it'})"
                   + (f", referee {c.referee:.12g} ± {c.referee_spread:.2g}" if c.referee_side and c.referee == c.referee
                      else "")
                   + (f", moments {c.moment_difference:.1e}" if c.rim_moments else "") + f": {c.cause}")
    return out

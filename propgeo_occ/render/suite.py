"""The Markdown form of a run of the built-in suite (solids and plane sections), and its table
on the HTML report."""

from __future__ import annotations

from .html import table
from .cells import visible_lines


SHORT = {
    "rim": "RIM",
    "occt_default": "OCCT default",
    "occt_adaptive": "OCCT adaptive",
    "occt_nurbs_default": "OCCT default (NURBS)",
    "occt_nurbs_adaptive": "OCCT adaptive (NURBS)",
}


def _e(x: float) -> str:
    return "0" if x == 0 else f"{x:.1e}"


def markdown_report(rows: list[dict], header: dict) -> str:
    v = header["versions"]
    engines = list(SHORT)
    lines = [
        "# propgeo validate: built-in suite",
        "",
        f"{header['date']}; propgeo_occ {v['propgeo_occ']}, OCP {v['cadquery-ocp']}, build123d {v['build123d']}, "
        f"cadquery {v['cadquery']}, numpy {v['numpy']}, Python {v['python']}.",
        "",
        f"Each case is built as our native trimmed-NURBS solid and as a build123d twin (and a cadquery twin, "
        f"which must agree with it to {header['twin_tolerance']:.0e}). Errors are relative to the closed form: "
        "volume and area to themselves, centroid components to the bounding-box diagonal, inertia entries "
        f"(about the centroid) to the largest entry. The RIM must be within {header['tolerance']:.0e} with an "
        f"error estimate that holds; OCCT's adaptive mode ran with eps = {header['eps']:g}.",
        "",
        "Engines: " + "; ".join(f"**{SHORT[k]}**: {d}" for k, d in header["engines"].items()) + ".",
        "",
        "## Summary (worst relative error over all quantities)",
        "",
        "| case | faces | " + " | ".join(SHORT[k] for k in engines) + " | b123d vs cq | RIM ms | OCCT default ms | OCCT adaptive (NURBS) ms | verdict |",
        "|---|---:|" + "---|" * len(engines) + "---|---:|---:|---:|---|",
    ]
    for r in rows:
        if "errors" not in r:
            lines.append(f"| {r['name']} | | " + " | " * len(engines) + f" | | | | ERROR: {r.get('error', '')} |")
            continue
        worst = [_e(max(r["errors"][k].values())) for k in engines]
        eng = r["engines"]
        lines.append(
            f"| {r['name']} | {r['faces']} | " + " | ".join(worst)
            + f" | {_e(max(r['twin_agreement'].values()))} | {1e3 * eng['rim']['seconds']:.1f} | "
            f"{1e3 * eng['occt_default']['seconds']:.1f} | {1e3 * eng['occt_nurbs_adaptive']['seconds']:.1f} | **{r['verdict']}** |"
        )
    n_pass = sum(1 for r in rows if r.get("verdict") == "pass")
    lines += ["", f"**{n_pass} of {len(rows)} cases pass.**", ""]
    lines += ["## Every case and quantity", ""]
    for r in rows:
        if "errors" not in r:
            continue
        lines += [f"### {r['name']}: {r['description']}", "", f"{r['operation']}; reference: {r['reference']}.", ""]
        lines.append("| quantity | closed form | " + " | ".join(f"{SHORT[k]} | err" for k in engines) + " | RIM pass |")
        lines.append("|---|---:|" + "---:|---:|" * len(engines) + "---|")
        for q, ref in r["closed_form"].items():
            cells = []
            for k in engines:
                cells += [f"{r['engines'][k]['values'][q]:.12g}", _e(r["errors"][k][q])]
            ok = "yes" if r["errors"]["rim"][q] <= r["tolerance"] else "NO"
            lines.append(f"| {q} | {ref:.15g} | " + " | ".join(cells) + f" | {ok} |")
        lines.append("")
    return visible_lines(lines)


def sections_markdown(rows: list[dict], tolerance: float) -> list[str]:
    """The plane-section cases of the suite (rows of ``run_section_case``) as Markdown lines."""
    out = ["## Plane sections: torsion and shear (boundary elements) against closed forms", "",
           f"Relative error (positions: to the section's size; gamma: to the polar moment); the estimate must cover "
           f"the error and the error be within {tolerance:.0e}.", "",
           "| case | quantity | closed form | ours | error | estimate | holds | verdict |", "|---|---|---:|---:|---:|---:|---|---|"]
    for r in rows:
        if "quantities" not in r:
            out.append(f"| {r['name']} | | | | | | | ERROR: {r.get('error', '')} |")
            continue
        for i, (q, v) in enumerate(r["quantities"].items()):
            out.append(f"| {r['name'] if i == 0 else ''} | {q} | {v['exact']:.15g} | {v['value']:.15g} | "
                       f"{v['relative_error']:.1e} | {v['estimate']:.1e} | {'yes' if v['estimate_holds'] else 'NO'} | "
                       f"{('**' + r['verdict'] + '**') if i == 0 else ''} |")
    return out + [""]


def suite_table(cases: list[dict]) -> str:
    """The built-in suite's closed-form comparison (rows of ``run_suite``) as an HTML table."""
    engines = ("rim", "occt_default", "occt_adaptive", "occt_nurbs_default", "occt_nurbs_adaptive")
    rows, classes = [], []
    for r in cases:
        if "errors" not in r:
            rows.append([r["name"], "", *[""] * len(engines), f"error: {r.get('error', '')}"])
            classes.append("error")
            continue
        rows.append([r["name"], str(r["faces"]), *[f"{max(r['errors'][e].values()):.1e}" for e in engines], r["verdict"]])
        classes.append(r["verdict"])
    h = ["<h2>Built-in suite: worst relative error against the closed form</h2>"
         + table(["case", "faces", *engines, "verdict"], rows, id="suite", row_classes=classes,
                 column_classes=("", "", *[""] * len(engines), "v"))]
    h.append("<p>Columns: rim, ours on the native NURBS solid; occt_default / occt_adaptive, OCCT's "
             "BRepGProp default rule and adaptive mode on the analytic build123d twin; occt_nurbs_default / "
             "occt_nurbs_adaptive, the same on our NURBS solid handed to OCCT; each cell the worst relative error over "
             "volume, area, centroid and inertia against the closed form.</p><p>Below: the suite's exported STEP files "
             "read back and validated like any user file.</p>")
    return visible_lines(h)

"""Batch reports from the stored results: ``report.html`` (self-contained: styles, plots and
thumbnails inlined, no network needed), ``report.md``, ``report.json`` and ``report.csv`` (one
row per solid). Every file is written atomically."""

from __future__ import annotations

import math
from pathlib import Path

from ..analysis.reports import ValueVerdict, Verdict
from ..io import dumps, png_base64, write_atomic
from ..properties.compare import QUANTITIES
from ..stepfile.validation import format_value
from ..units import GEOMETRIC, dimension, unit_of, units_block, units_phrase, with_unit
from .cells import csv_text, fmt, md_escape, shared_digits
from .html import esc, facts, page, png, table, verdict_class


def solid_rows(rows: list[dict]) -> list[dict]:
    """One flat record per solid (or per file, when the file produced none). A stored result
    that cannot be reported becomes one row saying so: one file never stops the report."""
    out = []
    for r in rows:
        try:
            out.extend(_file_rows(r))
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            path = str(r.get("path", ""))
            out.append({"file": Path(path).name, "path": path, "file_status": r.get("status", ""),
                        "file_verdict": r.get("verdict", ""), "solid": "", "verdict": str(Verdict.ERROR),
                        "reason": f"its stored result is malformed ({type(exc).__name__} in the report); rerun with --force"})
    return out


def _file_rows(r: dict) -> list[dict]:
    out = []
    res = r["result"]
    path = res.get("path", r["path"])
    report = res.get("report")
    base = {"file": Path(path).name, "path": path, "file_status": r["status"], "file_verdict": r["verdict"],
            "unit": (report or {}).get("unit", ""), "file_seconds": res.get("seconds"), "file_faces": res.get("faces")}
    if not report or not report.get("solids"):
        out.append({**base, "solid": "", "verdict": r["verdict"], "reason": res.get("error", "")})
        return out
    vps = report.get("validation_properties", [])
    for s in report["solids"]:
        row = {**base, "solid": s.get("name", ""), "position": s.get("position"), "kind": s.get("kind", ""), "faces": s.get("faces"),
               "status": s.get("status", ""), "verdict": s.get("verdict", ""), "reason": s.get("reason", "")}
        rim = s.get("rim") or s.get("rim_surface")
        if rim:
            row["rim_volume"] = rim.get("volume")
            row["rim_area"] = rim.get("area")
            row["rim_centroid"] = rim.get("centroid")
            for q in ("volume", "area"):  # what is known of it: our estimate and the file's band
                known = [(rim.get(part) or {}).get(q) for part in ("error", "file_precision")]
                if any(isinstance(x, (int, float)) for x in known):
                    row[f"rim_{q}_known"] = sum(x for x in known if isinstance(x, (int, float)))
        for k in ("occt_default", "occt_adaptive"):
            occ = (s.get("occt") or {}).get(k)
            if occ:
                row[f"{k}_volume"] = occ["volume"]
                row[f"{k}_area"] = occ["area"]
        for k, cmp in (s.get("comparison") or {}).items():
            for q in QUANTITIES:
                row[f"rim_vs_{k}_{q}"] = cmp.get(q)
        name = s.get("name")
        mine = [v for v in vps if "rim_rel_diff" in v
                and (v.get("matched") == name or str(v.get("matched")).endswith(f"faces of {name}"))]
        if mine:
            row["file_values"] = "; ".join(f"{v['kind']} {format_value(v['file_value'], 6)} ({v.get('verdict', '')})"
                                           for v in mine)
            # a difference that is no finite number (a file value of 0: infinitely far) is stored as null
            judged = [math.inf if v["rim_rel_diff"] is None else v["rim_rel_diff"] for v in mine
                      if v.get("verdict") in (ValueVerdict.AGREES, ValueVerdict.DIFFERS)]
            if judged:
                row["rim_vs_file"] = max(judged)
            if row["verdict"] == Verdict.PASS and any(v.get("verdict") == ValueVerdict.DIFFERS for v in mine):
                row["verdict"] = str(Verdict.FILE_DIFFERS)
                kinds = ", ".join(sorted({v["kind"] for v in mine if v.get("verdict") == ValueVerdict.DIFFERS}))
                row["reason"] = f"the file's own validation value ({kinds}) disagrees with RIM and OCCT"
        mat = s.get("material") or {}
        if mat:
            row["material"] = mat.get("name") or ""
            row["density"] = mat.get("density")
            if mat.get("problem"):
                row["reason"] = "; ".join(x for x in (row.get("reason"), f"no mass: {mat['problem']}") if x)
        if s.get("mass") is not None:
            row["mass"] = s["mass"]
            row["centre_of_mass"] = s.get("centre_of_mass")
        for m in s.get("mesh", []) or []:
            if "deflection" in m:
                tag = f"mesh_{m['deflection']:g}"
                row[f"{tag}_volume_diff"] = m.get("volume_rel_diff")
                row[f"{tag}_watertight"] = m.get("watertight")
        row["rim_seconds"] = s.get("rim_seconds")
        row["diagnostics"] = " | ".join(s.get("diagnostics", []) + [
            f"face {c['index']}: RIM vs OCCT {c['difference']:.2g} ({'within' if c['covered'] else 'beyond'} "
            f"the estimate): {c['cause']}" for c in s.get("face_checks", [])[:5]])
        out.append(row)
    return out


ENGINES = ("rim", "occt_default", "occt_adaptive")  # columns of one quantity by several engines


def column_digits(srows: list[dict]) -> dict[str, int]:
    """Significant digits per quantity for a whole table, from what is known of it: the
    largest relative estimate (ours plus the file's band) over the column's rows, and one more
    digit (3 to 16). One column, one style; the Δ columns say where engines differ."""
    out = {}
    for q in ("volume", "area"):
        rel = [r[f"rim_{q}_known"] / abs(r[f"rim_{q}"]) for r in srows
               if isinstance(r.get(f"rim_{q}"), (int, float)) and r.get(f"rim_{q}") and r.get(f"rim_{q}_known") is not None]
        worst = max(rel, default=None)
        out[q] = 10 if worst is None else 16 if worst <= 1e-16 else max(3, min(16, math.ceil(-math.log10(worst)) + 1))
    return out


def grouped(text: str) -> str:
    """A number's integer digits in groups of three (narrow no-break spaces), for pages."""
    sign, rest = (text[0], text[1:]) if text[:1] in "-+" else ("", text)
    head = rest.split(".")[0].split("e")[0]
    if not head.isdigit() or len(head) < 5:
        return text
    groups = [head[max(0, i - 3):i] for i in range(len(head), 0, -3)][::-1]
    return sign + "\u202f".join(groups) + rest[len(head):]


def _cell(r: dict, k: str, digits: dict[str, int] | None = None, page: bool = False):
    """A row's value for column k: the engines' values of one quantity to the column's digits
    (:func:`column_digits`), digit groups on a page."""
    v = r.get(k)
    if k.endswith("_watertight") and isinstance(v, bool):  # trimesh on OCCT's tessellation, not the solid
        return "yes" if v else "no (OCCT meshed its faces apart: seams, not a gap in the solid)"
    for q in ("volume", "area"):
        if k in (f"{e}_{q}" for e in ENGINES) and isinstance(v, float):
            d = (digits or {}).get(q) or shared_digits([r.get(f'{e}_{q}') for e in ENGINES])
            text = f"{v + 0.0:.{d}g}"
            return grouped(text) if page else text
    return fmt(v, relative="_vs_" in k or "diff" in k)


def plots(srows: list[dict], rows: list[dict]) -> dict[str, str]:
    """Histograms of RIM-vs-OCCT and RIM-vs-file differences, and time per file vs faces, as
    base64 PNGs."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    out = {}
    for key, title in (("rim_vs_occt_adaptive", "RIM vs OCCT adaptive (worst of volume, area, centroid, inertia)"),
                       ("rim_vs_file", "RIM vs the file's validation properties")):
        vals = []
        for r in srows:
            v = max((r[f"{key}_{q}"] for q in QUANTITIES if r.get(f"{key}_{q}") is not None), default=None) \
                if key != "rim_vs_file" else r.get("rim_vs_file")
            if v is not None:
                vals.append(math.log10(max(v, 1e-17)))
        fig, ax = plt.subplots(figsize=(5.5, 3.2))
        if vals:
            ax.hist(vals, bins=30, range=(-17, 0), color="#3182bd")
        else:
            ax.text(0.5, 0.5, "no data", ha="center", transform=ax.transAxes)
        ax.set_xlabel("log10 relative difference")
        ax.set_ylabel("solids")
        ax.set_title(title, fontsize=9)
        fig.tight_layout()
        out[key] = png_base64(fig, 80)
        plt.close(fig)
    fig, ax = plt.subplots(figsize=(5.5, 3.2))
    pts = [(r["result"].get("faces"), r["result"].get("seconds")) for r in rows
           if r["result"].get("faces") and r["result"].get("seconds")]
    if pts:
        f, t = zip(*pts)
        ax.loglog(f, t, "o", ms=4, color="#e6550d")
    ax.set_xlabel("faces in the file")
    ax.set_ylabel("seconds per file")
    ax.set_title("time per file vs faces", fontsize=9)
    ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    out["time_vs_faces"] = png_base64(fig, 80)
    plt.close(fig)
    return out


COLUMNS = [("file", "file"), ("solid", "solid"), ("position", "placed at"), ("faces", "faces"), ("verdict", "verdict"),
           ("rim_volume", "RIM volume"), ("occt_default_volume", "OCCT default volume"),
           ("occt_adaptive_volume", "OCCT adaptive volume"), ("rim_area", "RIM area"),
           ("file_values", "file's validation values"), ("rim_vs_occt_adaptive_volume", "Δ vol RIM/OCCT ad."),
           ("rim_vs_occt_adaptive_area", "Δ area"), ("rim_vs_occt_adaptive_centroid", "Δ centroid"),
           ("rim_vs_occt_adaptive_inertia", "Δ inertia"), ("rim_vs_occt_default_volume", "Δ vol RIM/OCCT def."),
           ("rim_vs_file", "Δ RIM/file"), ("material", "material"), ("mass", "mass [kg]"), ("mesh_0.01_volume_diff", "mesh coarse Δ vol"),
           ("mesh_0.001_volume_diff", "mesh fine Δ vol"), ("mesh_0.001_watertight", "OCCT mesh closed"),
           ("reason", "reason / diagnostics")]


def common_unit(srows: list[dict]) -> str | None:
    """The one length unit of every row with numbers, or None when the files' units differ."""
    units = {r["unit"] for r in srows if r.get("unit")}
    return units.pop() if len(units) == 1 else None


def _units_item(srows) -> tuple[str, str]:
    u = common_unit(srows)
    if u is not None:
        return ("units", units_phrase(u) + "; mass: none (no density); Δ: relative differences")
    return ("units", "each file's own (the unit column); areas in its square, volumes in its cube; Δ: relative differences")


def _summary_items(summary, srows) -> list[tuple[str, str]]:
    solids = [r for r in srows if r.get("solid")]
    return [_units_item(srows), ("files", str(summary.files)), ("computed this run", str(summary.computed)),
            ("taken from the store", str(summary.reused)),
            ("identical copies (one result, a row each)", str(getattr(summary, "copies", 0))),
            ("solids", str(len(solids))),
            ("file statuses", ", ".join(f"{k} {v}" for k, v in sorted(summary.statuses.items()))),
            ("file verdicts", ", ".join(f"{k} {v}" for k, v in sorted(summary.verdicts.items()))),
            ("solid verdicts", ", ".join(f"{k} {sum(1 for r in solids if r['verdict'] == k)}"
                                         for k in sorted({r["verdict"] for r in solids}))),
            ("code fingerprint (results are keyed on it)", getattr(summary, "code", "") or "unknown"),
            ("wall time of this run", f"{summary.seconds:.1f} s"),
            ("computation time of the stored results", f"{sum(r['result'].get('seconds') or 0 for r in summary.rows):.1f} s")]


PAGE_CSS = (
    "td,th{padding:3px 5px}#results{width:100%;table-layout:fixed}"
    "#results td{overflow-wrap:anywhere}td.n{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap;"
    "overflow:hidden;text-overflow:ellipsis}td.n div{line-height:1.35}.k{color:#777;font-size:10px}"
    "tr.pass td.v{background:#d9f0d3}tr.differs td.v,tr.error td.v,tr.file-differs td.v{background:#fddbc7}"
    "tr.crashed td.v,tr.timed-out td.v,tr.bad-input td.v,tr.failed td.v,tr.out-of-memory td.v{background:#f4a582}"
    "td.v b{display:block}td.v span{font-size:11px}details{font-size:11px;margin-top:2px}summary{cursor:pointer;color:#555}"
    "td.t img{width:56px;height:auto;display:block}.thumbs{display:flex;flex-wrap:wrap;gap:10px}"
    ".thumb{border:1px solid #ccc;padding:4px;font-size:11px;width:210px}.thumb.bad{border:2px solid #b2182b}"
    "#plots img{max-width:100%;height:auto}")

# the page's table: a few columns a person reads at 1280 px; report.csv and report.md keep them all
PAGE_COLUMNS = (("t", "", "3.5em"), ("part", "file · solid (faces)", "15%"), ("v", "verdict · reason", "24%"),
                ("volume", "volume: RIM · OCCT def. · ad.", "15%"), ("area", "area: RIM · OCCT def. · ad.", "15%"),
                ("delta", "Δ RIM vs OCCT ad.: vol · area · centroid · inertia", "12%"),
                ("other", "Δ vs OCCT def. · file · meshes", "11%"))


def _stack(r: dict, parts, digits: dict[str, int] | None = None) -> str:
    """Numbers one above the other in a cell, each with its small label."""
    out = []
    for key, label in parts:
        text = _cell(r, key, digits, page=True)
        if text:
            out.append(f"<div><span class='k'>{esc(label)}</span> {esc(text)}</div>")
    return "".join(out)


def _page_cells(r: dict, thumbs: dict, own_unit: bool = False, digits: dict[str, int] | None = None) -> list[str]:
    """``own_unit``: the files' units differ, so each row names its own; ``digits``: per quantity."""
    thumb = thumbs.get(r.get("path"))
    faces = f" ({r['faces']})" if r.get("faces") else ""
    if r.get("position"):
        faces += " at (" + ", ".join(f"{x:.6g}" for x in r["position"]) + ")"
    if own_unit and r.get("unit"):
        faces += f" [{r['unit']}]"
    part = f"<b>{esc(r.get('file', ''))}</b><br>{esc(r.get('solid', ''))}{faces}"
    verdict = f"<b>{esc(r.get('verdict', ''))}</b>"
    if r.get("reason"):
        verdict += f"<span>{esc(r['reason'])}</span>"
    if r.get("diagnostics"):
        verdict += f"<details><summary>diagnostics</summary>{esc(r['diagnostics'])}</details>"
    if r.get("file_values"):
        verdict += f"<details><summary>the file's validation values</summary>{esc(r['file_values'])}</details>"
    vol = _stack(r, (("rim_volume", "RIM"), ("occt_default_volume", "def."), ("occt_adaptive_volume", "ad.")), digits)
    area = _stack(r, (("rim_area", "RIM"), ("occt_default_area", "def."), ("occt_adaptive_area", "ad.")), digits)
    delta = _stack(r, (("rim_vs_occt_adaptive_volume", "vol"), ("rim_vs_occt_adaptive_area", "area"),
                       ("rim_vs_occt_adaptive_centroid", "centroid"), ("rim_vs_occt_adaptive_inertia", "inertia")))
    other = _stack(r, (("rim_vs_occt_default_volume", "def. vol"), ("rim_vs_file", "file"),
                       ("mesh_0.01_volume_diff", "mesh 1e-2"), ("mesh_0.001_volume_diff", "mesh 1e-3")))
    closed = r.get("mesh_0.001_watertight")
    if isinstance(closed, bool) and not closed:
        other += f"<div class='k' title='{esc(_cell(r, 'mesh_0.001_watertight'))}'>OCCT mesh open (seams)</div>"
    return [png(thumb, "") if thumb else "", part, verdict, vol, area, delta, other]


def html_report(rows, srows, summary, pics, preface: str = "") -> str:
    thumbs = {r["result"].get("path", r["path"]): r["result"].get("thumbnail") for r in rows}
    unit = common_unit(srows)
    titles = [t for _, t in _titled([(k, t) for k, t, _ in PAGE_COLUMNS], unit)]
    digits = column_digits(srows)
    results = table(titles, [_page_cells(r, thumbs, unit is None, digits) for r in srows], id="results",
                    row_classes=[verdict_class(r.get("verdict")) for r in srows], widths=[w for _, _, w in PAGE_COLUMNS],
                    column_classes=("t", "", "v", "n", "n", "n", "n"), escape=False)
    parts = []
    for r in rows:
        res = r["result"]
        bad = r["verdict"] not in (Verdict.PASS, Verdict.AREA_ONLY)
        name = Path(res.get("path", r["path"])).name
        img = png(res["thumbnail"], name) if res.get("thumbnail") else "<div>(no picture)</div>"
        parts.append(f"<div class='thumb{' bad' if bad else ''}'>{img}<br><b>{esc(name)}</b><br>{esc(r['verdict'])}</div>")
    body = ["<h2>Summary</h2>" + facts(_summary_items(summary, srows)) + preface,
            "<h2>Plots</h2><div class='thumbs' id='plots'>" + "".join(png(data, key, id=f"plot-{key}") for key, data in pics.items())
            + "</div>",
            "<h2>Files and solids</h2><p>Δ: relative differences (volume and area to themselves, "
            "centroid to the part's bounding-box diagonal, inertia to its largest entry) of RIM against OCCT's "
            "adaptive mode (ad.), its default rule (def.), the file's own validation values, and meshes "
            "of OCCT's tessellation at 1e-2 and 1e-3 of the part's size. Each column shows the digits that are "
            "known (from the largest estimate in it, ours plus the file's band); report.csv has every digit.</p>" + results,
            "<h2>Parts</h2><div class='thumbs'>" + "".join(parts) + "</div>"] + _trees(rows)
    return page("propgeo validation report", body, PAGE_CSS)


def _titled(columns, unit: str | None):
    """Column titles with their units (the common one, or 'unit' pointing at the unit column)."""
    return [(k, f"{t} [{unit_of(k, unit or 'unit', pretty=True)}]" if dimension(k) in GEOMETRIC else t) for k, t in columns]


def _trees(rows) -> list[str]:
    """Each file's assembly as a tree: mass, share of the file's total and centre of mass per node."""
    out = []
    for r in rows:
        m = ((r["result"].get("report") or {}).get("mass") or {})
        nodes = [n for n in m.get("assembly", []) if n.get("mass") is not None]
        if not nodes:
            continue
        unit = (r["result"].get("report") or {}).get("unit", "")
        items = []
        for n in m["assembly"]:
            pad = f"padding-left:{1.2 * n['depth']:.1f}em"
            if n.get("mass") is None:
                items.append(f"<tr><td style='{pad}'>{esc(n['node'])}</td><td>{n['bodies']}</td><td colspan=3>no density</td></tr>")
                continue
            share = f"{100 * n['share_of_total_mass']:.3g} %" if n.get("share_of_total_mass") is not None else ""
            com = "(" + ", ".join(f"{x + 0.0:.6g}" for x in n["centre_of_mass"]) + ")"
            gap = "" if n.get("complete") else f" (incomplete: {len(n['missing_density'])} without a density)"
            mass = grouped(f"{n['mass']:.6g}")
            items.append(f"<tr><td style='{pad}'>{esc(n['node'])}</td><td>{n['bodies']}</td>"
                         f"<td class='n'>{esc(mass)}{esc(gap)}</td>"
                         f"<td class='n'>{share}</td><td class='n'>{esc(com)}</td></tr>")
        out.append(f"<h3>{esc(Path(r['path']).name)}: assembly</h3><table class='tree'><tr><th>node</th><th>bodies</th>"
                   f"<th>mass [{esc(m.get('mass_unit', 'kg'))}]</th><th>share of the total</th>"
                   f"<th>centre of mass [{esc(unit)}]</th></tr>" + "".join(items) + "</table>")
    return (["<h2>Mass by assembly node</h2>"] + out) if out else []


def markdown_report(srows, summary) -> str:
    unit = common_unit(srows)
    columns = _titled(COLUMNS if unit else COLUMNS[:2] + [("unit", "unit")] + COLUMNS[2:], unit)
    lines = ["# propgeo validation report", ""] + [f"- {k}: {md_escape(v)}" for k, v in _summary_items(summary, srows)]
    lines += ["", "| " + " | ".join(t for _, t in columns) + " |", "|" + "---|" * len(columns)]
    digits = column_digits(srows)
    for r in srows:
        vals = []
        for k, _ in columns:
            text = _cell(r, k, digits)
            if k == "reason":
                text = " ".join(x for x in (r.get("reason"), r.get("diagnostics")) if x)
            vals.append(md_escape(text[:200]))
        lines.append("| " + " | ".join(vals) + " |")
    return "\n".join(lines) + "\n"


def write_reports(rows: list[dict], out: Path, summary, *, preface: str = "", batch_name: str = "report") -> None:
    """``batch_name``: the stem of the Markdown, JSON and CSV files (the suite keeps its own
    report.md and report.json and names the batch part batch.*); the page is report.html."""
    srows = solid_rows(rows)
    pics = plots(srows, rows)
    write_atomic(out / "report.html", html_report(rows, srows, summary, pics, preface))
    write_atomic(out / f"{batch_name}.md", markdown_report(srows, summary))
    slim = [{k: v for k, v in r.items() if k != "result"} | {"result": {k: v for k, v in r["result"].items() if k != "thumbnail"}}
            for r in rows]
    unit = common_unit(srows)
    units = units_block(unit) if unit else {"length": "each file's: files[].result.report.units"}
    write_atomic(out / f"{batch_name}.json", dumps({"units": units, "summary": dict(_summary_items(summary, srows)),
                                                    "files": slim}))
    keys = list(dict.fromkeys(k for r in srows for k in r))
    heads = {k: with_unit(k, unit or "unit") for k in keys}
    flat = [{heads[k]: dumps(v, indent=None) if isinstance(v, list) else v for k, v in r.items()} for r in srows]
    write_atomic(out / f"{batch_name}.csv", csv_text(flat, [heads[k] for k in keys]))

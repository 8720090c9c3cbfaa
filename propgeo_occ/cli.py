"""The ``propgeo`` command line. Bad input exits with status 2 and one line on stderr naming the
problem and where it is; never a traceback (``--debug`` shows one for internal errors)."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .io import dumps

from .text import count

EXIT_OK, EXIT_FAIL, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3
_BAD = "2 bad input (one line on stderr names it and where); 3 internal error (a bug: please report it)."
COMMAND_EXITS = {
    "": f"Exit codes: 0 done; {_BAD}",
    "props": f"Exit codes: 0 every body has its numbers; 1 a body's analysis failed (no numbers: named in its notes); {_BAD}",
    "validate": "Exit codes: 0 every file (or built-in case) passes; 1 something differs, is uncertain or failed "
                "(timed out, crashed, out of memory: the report names it); 2 bad input (a path that is no STEP file "
                "or folder, a folder without STEP files, a file that is not STEP; one line on stderr); 3 internal error.",
    "compare": f"Exit codes: 0 every pair matches within the tolerances; 1 something differs or is unmatched; {_BAD}",
}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, status 2
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


MAX_COUNT = 100_000  # the most of anything counted on the command line (workers, points, faces)


def _number(kind: str):
    """An argparse type for a finite number, positive where ``kind`` says so; a bad value is a
    one-line usage error (exit 2) that names the option's value."""
    def parse(text: str):
        import math

        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{text!r} is not finite")
        if kind in ("count", "megabytes"):  # 1e12 is a whole number too
            if not value.is_integer():
                raise argparse.ArgumentTypeError(f"{text!r} is not a whole number")
            if kind == "megabytes" and value >= 1 << 43:
                raise argparse.ArgumentTypeError(f"{text!r} MB is more than a 64-bit address space holds (at most "
                                                 f"{(1 << 43) - 1})")
            if kind == "count" and value > MAX_COUNT:
                raise argparse.ArgumentTypeError(f"{text!r} is more than {MAX_COUNT}")
            value = int(value)
        if kind in ("positive", "count", "megabytes") and value <= 0:
            raise argparse.ArgumentTypeError(f"{text!r} must be positive")
        if kind == "eps" and not 0 < value < 1e-3:
            raise argparse.ArgumentTypeError(f"{text!r}: OCCT's adaptive eps must be in (0, 1e-3)")
        if kind == "angle" and not 0 < value <= 360:
            raise argparse.ArgumentTypeError(f"{text!r}: the angle must be in (0, 360] degrees")
        if kind == "poisson" and not -1 < value < 0.5:
            raise argparse.ArgumentTypeError(f"{text!r}: Poisson's ratio must be in (-1, 0.5)")
        return value

    parse.__name__ = {"positive": "positive number", "eps": "eps", "angle": "angle", "count": "positive integer",
                      "megabytes": "megabytes", "finite": "number", "poisson": "Poisson's ratio"}[kind]
    return parse


def _solid_command(args) -> int:
    from .properties import mass_properties
    from .sections import Section
    from .solids import extrude, revolve

    section = Section.from_json(args.section)
    if args.command == "extrude":
        solid = extrude(section, args.length)
        title = f"{args.section}: extruded by {args.length:g}"
    else:
        x0, y0, dx, dy = args.axis
        solid = revolve(section, (x0, y0), (dx, dy), args.angle)
        title = f"{args.section}: revolved {args.angle:g}° about ({x0:g}, {y0:g}) + t({dx:g}, {dy:g})"
    props = mass_properties(solid, args.density, gauss_points=args.gauss_points)
    if args.step:
        from .occ.export import export_solid

        model_unit = section.units or "mm"
        path = export_solid(solid, props, args.step, model_unit=model_unit, file_unit=args.step_units or model_unit, name=Path(args.section).stem)
        title += f"\n  STEP: {path}"
    from .render.console import props_json, props_table

    print(props_json(props) if args.json else props_table(props, title))
    return EXIT_OK


def _list_faces(args) -> int:
    from .api.figures import STEP_SUFFIXES
    from .errors import SectionError

    if Path(args.file).suffix.lower() not in STEP_SUFFIXES:
        raise SectionError(f"{args.file}: --list-faces applies to STEP files only")
    from .occ.plane_face import planar_faces

    faces, unit = planar_faces(args.file, args.units)
    if args.json:
        print(dumps({"unit": unit, "planar_faces": [
            {"face": f.number, "body": f.body, "area": f.area, "normal": list(f.normal), "centroid": list(f.centroid)}
            for f in faces]}))
        return EXIT_OK
    print(_safe(f"{args.file}: {len(faces)} planar face(s) (areas in {unit}², centroids in {unit}); use --face N"))
    print(f"  {'face':>5s} {'area':>16s}  {'outward normal':30s}  {'area centroid':36s}  body")
    for f in faces:
        n = ", ".join(f"{x: .4f}" for x in f.normal)
        c = ", ".join(f"{x:.6g}" for x in f.centroid)
        print(_safe(f"  {f.number:5d} {f.area:16.10g}  ({n})  ({c})  {f.body}"))
    return EXIT_OK


def _section_command(args) -> int:
    from .api.figures import load_figure
    from .sections.properties import section_properties

    if args.list_faces:
        return _list_faces(args)
    from .errors import SectionError

    try:
        figure = load_figure(args.file, face=args.face, tol=args.tol, units=args.units)
        props = section_properties(figure, warping=not args.no_warping, nu=args.nu)
    except SectionError as exc:  # named with the file it is about
        text = str(exc)
        raise SectionError(text if str(args.file) in text else f"{args.file}: {text}") from None
    plot = None
    if args.plot:
        from .sections.plot import plot_section

        plot = plot_section(figure, props, args.plot, title=f"{Path(args.file).name}")
    if args.json:
        d = props.as_dict()
        d["source"] = figure.source
        if figure.frame is not None:
            d["frame"] = {k: list(map(float, v)) for k, v in zip(("origin", "x_axis", "y_axis"), figure.frame)}
            d["in_part"] = {k: v.tolist() for k, v in _in_part(figure, props).items()}
        if plot:
            d["plot"] = str(plot)
        print(dumps(d))
        return EXIT_OK
    from .render.console import section_text

    print(section_text(figure, props, _in_part(figure, props) if figure.frame is not None else None, plot))
    return EXIT_OK


def _in_part(figure, props) -> dict:
    """A planar STEP face's centroid, principal axes and shear centre in the part's 3D frame."""
    import math

    import numpy as np

    ph = math.radians(props.phi)
    out = {"centroid": figure.in_part(point=(props.cx, props.cy)),
           "axis_1": figure.in_part(direction=(math.cos(ph), math.sin(ph))),
           "axis_2": figure.in_part(direction=(-math.sin(ph), math.cos(ph)))}
    if props.torsion is not None:
        out["shear_centre"] = figure.in_part(point=(props.x_se, props.y_se))
    return {k: np.asarray(v, float) for k, v in out.items()}


def _batch_settings(args):
    from .settings import BatchSettings

    return BatchSettings(eps=args.eps, units=args.units, mesh=not args.no_mesh, thumbnails=not args.no_thumbnails,
                         timeout=args.timeout, max_memory_mb=args.max_memory, workers=args.workers,
                         scheduler=args.scheduler, force=args.force, retry=not args.no_retry, progress=not args.quiet)


NAMED = 5  # things named per verdict in the terminal summary before "and N more"


def _name_failures(rows) -> None:
    """What is behind each verdict that is not a pass: the file and its first failing body or
    quantity, up to NAMED, then how many more (the report has them all)."""
    from .analysis.reports import Verdict
    from .render import console

    by: dict[str, list[str]] = {}
    for r in rows:
        if Verdict(r["verdict"]).is_failure or r["verdict"] == Verdict.BAD_INPUT:
            what = console.what_differs(r.get("result") or {})
            name = Path(str(r["path"])).name
            by.setdefault(str(r["verdict"]), []).append(f"{name} ({_clip(what)})" if what else name)
    for verdict, names in sorted(by.items()):
        more = f" and {len(names) - NAMED} more (all in the report)" if len(names) > NAMED else ""
        print(_safe(f"  {verdict}: {'; '.join(names[:NAMED])}{more}"))


def _clip(text: str, n: int = 110) -> str:
    return text if len(text) <= n else text[: n - 1] + "…"


def _batch_command(args) -> int:
    from .batch.run import run_batch

    summary = run_batch(args.paths, _batch_settings(args), report_dir=args.report, db=args.db)
    for r in summary.rows:  # one line per file that could not be validated, before the summary
        if r["status"] != "ok":
            msg = r["result"].get("error", "")
            where = "" if msg.startswith(r["path"]) else f"{r['path']}: "
            print(_safe(f"propgeo: error: {where}{r['status']}: {msg}"), file=sys.stderr)
    if args.json:
        print(dumps({"files": summary.files, "computed": summary.computed, "reused": summary.reused,
                          "copies": summary.copies, "code": summary.code,
                          "statuses": summary.statuses, "verdicts": summary.verdicts,
                          "report": str(summary.report_dir)}, indent=1))
    else:
        print(f"report: {summary.report_dir / 'report.html'} (and report.md, report.json, report.csv; "
              f"store {args.db or summary.report_dir / 'results.sqlite'})")
        copies = f", {summary.copies} identical copies" if summary.copies else ""
        print(f"{count(summary.files, 'file')} ({summary.computed} computed, {summary.reused} from the store{copies}) in "
              f"{summary.seconds:.1f} s: " + ", ".join(f"{k} {v}" for k, v in sorted(summary.verdicts.items())))
        _name_failures(summary.rows)
    from .analysis.reports import Verdict

    if any(r["verdict"] == Verdict.BAD_INPUT for r in summary.rows):
        return EXIT_BAD_INPUT
    return EXIT_FAIL if any(Verdict(r["verdict"]).is_failure for r in summary.rows) else EXIT_OK


def _validate_command(args) -> int:
    from .suite.run import validate_builtin

    if args.paths:
        return _batch_command(args)
    suite = validate_builtin(None if args.no_report else Path(args.report), _batch_settings(args), tolerance=args.tolerance)
    if args.json:
        print(dumps(suite.rows + list(suite.sections)))
        return EXIT_OK if suite.ok else EXIT_FAIL
    cols = ("rim", "occt_default", "occt_adaptive", "occt_nurbs_default", "occt_nurbs_adaptive")
    print("worst relative error against the closed form, per engine (RIM: ours on the native NURBS solid; OCCT def/ad: "
          "BRepGProp default and adaptive on the build123d twin; NURBS def/ad: the same on our NURBS solid handed to OCCT; "
          "b123d/cq: build123d twin vs cadquery twin):")
    print(f"{'case':15s} {'faces':>5s} {'RIM':>8s} {'OCCT def':>8s} {'OCCT ad':>8s} {'NURBS def':>9s} {'NURBS ad':>8s} {'b123d/cq':>8s}  verdict")
    for r in suite.rows:
        if "errors" not in r:
            print(f"{r['name']:15s} error: {r.get('error', '')}")
            continue
        w = [max(r["errors"][k].values()) for k in cols]
        print(f"{r['name']:15s} {r['faces']:5d} {w[0]:8.1e} {w[1]:8.1e} {w[2]:8.1e} {w[3]:9.1e} {w[4]:8.1e} "
              f"{max(r['twin_agreement'].values()):8.1e}  {r['verdict']}")
    print("plane sections, torsion and shear by boundary elements (worst relative error against the closed form):")
    for r in suite.sections:
        if "quantities" not in r:
            print(f"  {r['name']:22s} error: {r.get('error', '')}")
            continue
        worst = max(r["quantities"].items(), key=lambda kv: kv[1]["relative_error"])
        print(f"  {r['name']:22s} {worst[1]['relative_error']:8.1e} ({worst[0]})  {r['verdict']}")
    if suite.report_dir is not None:
        print(f"report: {suite.report_dir / 'report.html'} (and report.md, report.json, batch.*, step/)")
    print(f"{suite.passed} of {count(len(suite.rows), 'case')} pass: RIM within {args.tolerance:.0e} of the closed form with an "
          "estimate that holds, twins agree")
    print(f"{suite.sections_passed} of {len(suite.sections)} sections pass: torsion and shear within "
          f"{suite.sections[0]['tolerance'] if suite.sections and 'tolerance' in suite.sections[0] else 1e-10:.0e} "
          "of the closed form with an estimate that holds")
    return EXIT_OK if suite.ok else EXIT_FAIL


def _mass_options(args):
    """The material map and the --about frame of props (bad input named before any file is read)."""
    from .analysis.materials import load_material_map
    from .errors import PropgeoError

    materials = load_material_map(args.materials, fill=args.materials_fill) if args.materials else None
    if args.materials_fill and not args.materials:
        raise PropgeoError("--materials-fill needs --materials FILE")
    if args.axes is not None and args.about is None:
        raise PropgeoError("--axes needs --about X Y Z")
    axes = None
    if args.axes is not None:
        if len(args.axes) not in (6, 9):
            raise PropgeoError(f"--axes takes 6 numbers (x and y) or 9 (x, y, z), got {len(args.axes)}")
        axes = [args.axes[k:k + 3] for k in range(0, len(args.axes), 3)]
        from .properties.frames import _axes

        _axes(axes)  # orthonormal and right-handed, or one line naming it
    return materials, ((args.about, axes) if args.about is not None else None)


def _props_command(args) -> int:
    from .analysis.files import analyse_step
    from .analysis.reports import NO_NUMBERS
    from .errors import PropgeoError
    from .render import console

    reports, failures = [], []
    materials, about = _mass_options(args)
    for path in args.files:  # one failure never stops the others
        try:
            reports.append(analyse_step(path, units=args.units, eps=args.eps, engine=args.engine, faces=args.faces,
                                        progress=True, materials=materials, mass_unit=args.mass_units, about=about,
                                        overlaps=args.overlaps))
        except Exception as exc:  # noqa: BLE001 - each file gets a result or a one-line diagnostic
            msg = str(exc) if isinstance(exc, PropgeoError) else f"{path}: {type(exc).__name__}: {exc}"
            failures.append((path, msg))
    if args.json:
        items = [r.to_dict() for r in reports] + [{"file": str(p), "error": m} for p, m in failures]
        print(dumps(items[0] if len(args.files) == 1 else items))
    else:
        for rep in reports:
            print(console.props_report_text(rep))
    for _, msg in failures:
        print(f"propgeo: error: {_safe(msg)}", file=sys.stderr)
    if failures:
        return EXIT_BAD_INPUT
    # a body whose analysis failed has no numbers: as validate, props says so in its exit code
    return EXIT_FAIL if any(b.status in NO_NUMBERS for r in reports for b in r.bodies) else EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    from .settings import TOL, BatchSettings, CompareSettings
    from .version import __version__

    batch = BatchSettings()
    p = _Parser(prog="propgeo", description="Exact geometric properties of NURBS solids (RIM), validated against OCCT.",
                epilog="Exit codes: 0 done (validate: every file and case passes); 1 validate: something differs or "
                       "failed; 2 bad input (one line on stderr names it); 3 internal error.")
    p.add_argument("--version", action="version", version=f"propgeo {__version__}")
    p.add_argument("--debug", action="store_true", help="show a traceback on internal errors, and OCCT's console messages")
    subparsers = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    units = ["mm", "cm", "m", "in"]

    class sub:  # every subcommand's --help: its description and its exit codes
        @staticmethod
        def add_parser(name, help):
            return subparsers.add_parser(name, help=help, description=help[0].upper() + help[1:] + ".",
                                         epilog=COMMAND_EXITS.get(name, COMMAND_EXITS[""]))

    def solid_opts(sp):
        sp.add_argument("section", help="section JSON file: {points, segments[, units]}")
        sp.add_argument("--density", type=_number("positive"), default=1.0, help="uniform density: mass = density × volume (default 1)")
        sp.add_argument("--gauss-points", type=_number("count"), default=None,
                        help="force N Gauss points per span in every direction (the paper used 6); default: chosen per block")
        sp.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
        sp.add_argument("--step", metavar="OUT.step", help="also write the native NURBS solid as STEP with validation properties")
        sp.add_argument("--step-units", default=None, choices=units,
                        help="length unit of the STEP file (default: the section's units, else mm)")

    e = sub.add_parser("extrude", help="extrude a section along +z and print its properties")
    solid_opts(e)
    e.add_argument("--length", type=_number("positive"), required=True, help="extrusion length along +z (in the section's units)")
    r = sub.add_parser("revolve", help="revolve a section about an in-plane axis and print its properties")
    solid_opts(r)
    r.add_argument("--axis", type=_number("finite"), nargs=4, required=True, metavar=("X0", "Y0", "DX", "DY"),
                   help="the axis in the section's plane: a point (X0, Y0) and a direction (DX, DY)")
    r.add_argument("--angle", type=_number("angle"), default=360.0, help="revolution angle in degrees (default 360)")
    pr = sub.add_parser("props", help="properties of the solids in STEP files (RIM, OCCT, the file's own values)")
    pr.add_argument("files", nargs="+", metavar="PART.step", help="STEP files (AP203, AP214, AP242)")
    pr.add_argument("--json", action="store_true", help="print JSON (one object for one file, else a list; null = not computed)")
    pr.add_argument("--materials", metavar="FILE", help="material map (TOML or CSV): densities by product name, occurrence "
                    "path (glob) or material name; it overrides the file's materials (see --materials-fill)")
    pr.add_argument("--materials-fill", action="store_true", help="the map only fills the bodies the file gives no density")
    pr.add_argument("--mass-units", choices=("kg", "g", "lb"), default="kg", help="unit of mass (default kg)")
    pr.add_argument("--about", type=_number("finite"), nargs=3, metavar=("X", "Y", "Z"),
                    help="also the total's inertia about this point (in the results' unit)")
    pr.add_argument("--axes", type=_number("finite"), nargs="+", metavar="V",
                    help="with --about: the frame's x and y axes (6 numbers) or x, y, z (9); default the global axes")
    pr.add_argument("--overlaps", choices=("auto", "report", "subtract", "off"), default="auto",
                    help="overlapping solids: auto (default) checks the solids of each part, report and subtract every "
                         "pair (subtract takes them out of the total), off none")
    pr.add_argument("--engine", choices=["auto", "all", "rim", "occt"], default="auto",
                    help="auto (default): our quadrature and OCCT's default rule, compared, with OCCT's adaptive rule, "
                         "the referee and the per-face check only where they do not agree; all: OCCT's adaptive rule "
                         "on every body too; rim: our quadrature only; occt: OCCT's BRepGProp only")
    pr.add_argument("--eps", type=_number("eps"), default=TOL.occt_eps, help=f"OCCT adaptive-mode eps (default {TOL.occt_eps:g})")
    pr.add_argument("--units", choices=units, default=None, help="unit of the results (default: the file's)")
    pr.add_argument("--faces", action="store_true",
                    help="per-face cross-check: RIM's area and estimate against OCCT's at eps 1e-12 and default, "
                         "with the cause of each disagreement")
    sc = sub.add_parser("section", help="exact section properties of a plane figure (JSON, DXF or a planar STEP face)")
    sc.add_argument("file", metavar="FILE", help="section .json, .dxf, or .step/.stp with --face N")
    sc.add_argument("--face", type=_number("count"), default=None, help="STEP: the planar face to analyse (1-based; see --list-faces)")
    sc.add_argument("--list-faces", action="store_true", help="STEP: list the planar faces with their areas and normals")
    sc.add_argument("--tol", type=_number("positive"), default=None,
                    help=f"DXF: absolute tolerance for joining curve ends (default {TOL.dxf_join:g} of the drawing's size)")
    sc.add_argument("--units", choices=units, default=None, help="STEP: unit of the results (default: the file's)")
    sc.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    sc.add_argument("--plot", metavar="OUT.png", help="draw the section with its axes and fibres")
    sc.add_argument("--nu", type=_number("poisson"), default=0.0,
                    help="Poisson's ratio for the elastic shear centre and the shear areas (default 0)")
    sc.add_argument("--no-warping", action="store_true",
                    help="skip the torsion solve (j, gamma, shear centres, shear areas)")
    v = sub.add_parser("validate", help="validate STEP files and folders (or, with no PATH, the built-in suite) and write a report")
    v.add_argument("paths", nargs="*", metavar="PATH", help="STEP files or folders (searched recursively for *.step, *.stp)")
    v.add_argument("--report", "--out", dest="report", default="propgeo-report", metavar="DIR",
                   help="report folder (default ./propgeo-report)")
    v.add_argument("--db", default=None, help="results store (SQLite; default DIR/results.sqlite)")
    v.add_argument("--workers", type=_number("count"), default=batch.workers, help="worker processes (default: the number of cores)")
    v.add_argument("--timeout", type=_number("positive"), default=batch.timeout,
                   help=f"seconds per file before its worker is killed (default {batch.timeout:g})")
    v.add_argument("--max-memory", type=_number("megabytes"), default=batch.max_memory_mb, metavar="MB",
                   help=f"memory limit per worker (default {batch.max_memory_mb} MB)")
    v.add_argument("--force", action="store_true", help="recompute files already in the store")
    v.add_argument("--no-retry", action="store_true",
                   help="keep stored failures of the environment (timed out, crashed, out of memory) instead of "
                        "computing them again")
    v.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run on a Dask distributed cluster (tcp://host:8786)")
    v.add_argument("--units", choices=units, default=None, help="unit of the results (default: each file's)")
    v.add_argument("--no-mesh", action="store_true", help="skip the mesh cross-check")
    v.add_argument("--no-thumbnails", action="store_true", help="skip the part pictures")
    v.add_argument("--quiet", action="store_true", help="no progress bar")
    v.add_argument("--eps", type=_number("eps"), default=batch.eps, help=f"OCCT adaptive-mode eps (default {batch.eps:g})")
    v.add_argument("--no-report", action="store_true", help="built-in suite: print only, write no files")
    v.add_argument("--tolerance", type=_number("positive"), default=TOL.suite,
                   help=f"built-in suite: largest relative error of the RIM against a closed form (default {TOL.suite:g})")
    v.add_argument("--json", action="store_true", help="print JSON instead of the table (null = not computed)")
    cmp_ = CompareSettings()
    c = sub.add_parser("compare", help="compare two STEP files (a translation against its original), or two folders of them")
    c.add_argument("a", metavar="A", help="the original: a STEP file, or a folder (paired with B's files by relative path)")
    c.add_argument("b", metavar="B", nargs="?", help="the translation: a STEP file or a folder")
    c.add_argument("--manifest", metavar="PAIRS.csv", default=None,
                   help="explicit pairs: a CSV with columns a,b (paths relative to the manifest's folder or absolute)")
    c.add_argument("--json", action="store_true", help="print JSON instead of the text")
    c.add_argument("--report", metavar="DIR", default=None, help="write compare.html, compare.json and compare.txt there")
    c.add_argument("--units", choices=units, default=None, help="unit of the results (default: A's)")
    c.add_argument("--tolerance", type=_number("positive"), default=cmp_.properties,
                   help=f"relative difference of volume, area, centroid, inertia still within tolerance (default {cmp_.properties:g})")
    c.add_argument("--deviation", type=_number("positive"), default=cmp_.deviation,
                   help=f"geometric deviation still within tolerance, relative to the body's size (default {cmp_.deviation:g})")
    c.add_argument("--match", type=_number("positive"), default=cmp_.match,
                   help=f"largest normalised invariant difference of two matched bodies (default {cmp_.match:g})")
    c.add_argument("--budget", type=_number("positive"), default=cmp_.budget,
                   help=f"seconds of deviation sampling per body pair and direction (default {cmp_.budget:g})")
    c.add_argument("--no-pictures", action="store_true", help="no thumbnails or deviation picture in the HTML report")
    c.add_argument("--db", default=None, help="folders: results store (default DIR/results.sqlite)")
    c.add_argument("--workers", type=_number("count"), default=batch.workers, help="folders: worker processes")
    c.add_argument("--timeout", type=_number("positive"), default=batch.timeout, help="folders: seconds per pair")
    c.add_argument("--max-memory", type=_number("megabytes"), default=batch.max_memory_mb, metavar="MB",
                   help="folders: memory limit per worker")
    c.add_argument("--scheduler", default=None, metavar="ADDRESS", help="folders: run on a Dask distributed cluster")
    c.add_argument("--force", action="store_true", help="folders: recompute pairs already in the store")
    c.add_argument("--quiet", action="store_true", help="folders: no progress")
    st = sub.add_parser("stamp", help="add RIM volume, area and centroid validation properties to a STEP file "
                                      "(appended: the rest of the file stays byte for byte)")
    st.add_argument("file", metavar="IN.step", help="the STEP file to stamp")
    st.add_argument("-o", "--output", required=True, metavar="OUT.step", help="where to write the stamped file")
    st.add_argument("--replace", action="store_true", help="replace the file's own geometric validation properties")
    st.add_argument("--json", action="store_true", help="print what was stamped as JSON")
    q = sub.add_parser("quadrature", help="quadrature points, weights and normals of a STEP file's exact trimmed "
                                          "faces, for IGA and BEM (.npz or .vtu)")
    q.add_argument("file", metavar="FILE.step", help="the STEP file")
    q.add_argument("-o", "--output", required=True, metavar="OUT.npz|OUT.vtu", help="where to write the rule")
    how = q.add_mutually_exclusive_group()
    how.add_argument("--order", type=_number("count"), default=None,
                     help="a fixed Gauss rule of N points per direction on every block (no refinement)")
    how.add_argument("--rtol", type=_number("positive"), default=None,
                     help=f"refine until the solids' moments reach this relative accuracy (default {TOL.rtol:g})")
    q.add_argument("--no-closure", action="store_true", help="leave out the pieces that close the gaps between faces")
    q.add_argument("--units", choices=units, default=None, help="unit of the points (default: the file's)")
    q.add_argument("--json", action="store_true", help="print the summary as JSON")
    return p


def _quadrature_command(args) -> int:
    import numpy as np

    from .api.cad import boundary_quadrature
    from .errors import PropgeoError
    from .occ.load import load_step

    out = Path(args.output)
    if out.suffix.lower() not in (".npz", ".vtu"):
        raise PropgeoError(f"-o {args.output}: the output must end in .npz or .vtu")
    model = load_step(args.file, args.units)
    q = boundary_quadrature(model, order=args.order, rtol=args.rtol, closure=not args.no_closure)
    q.save(out)
    faces = q.face >= 0
    summary = {"file": args.file, "output": str(out), "unit": model.unit[0], "points": len(q),
               "faces": len(q.face_names), "closing_points": int((~faces).sum()),
               "area": float(q.weights[faces].sum()), "area_error": float(q.face_area_error.sum()),
               "volume": q.flux(lambda x: x / 3).value}
    if args.json:
        print(dumps(summary))
    else:
        u = model.unit[0]
        print(f"{out}: {count(len(q), 'point')} on {count(len(q.face_names), 'face')} ({summary['closing_points']} on closing pieces); "
              f"Σw = area {summary['area']:.12g} {u}² (± {summary['area_error']:.1e}), Σw (x·n)/3 = volume "
              f"{summary['volume']:.12g} {u}³; weights signed (min {float(np.min(q.weights)):.3g})")
    return EXIT_OK


def _stamp_command(args) -> int:
    from .analysis.stamp import stamp_step
    from .errors import PropgeoError

    if Path(args.output).resolve() == Path(args.file).resolve():
        raise PropgeoError(f"-o {args.output}: give another file than the input")
    rep = stamp_step(args.file, args.output, replace=args.replace)
    if args.json:
        print(dumps({"source": rep.source, "target": rep.target, "unit": rep.unit, "replaced": rep.replaced,
                     "skipped": list(rep.skipped),
                     "stamped": [{"product": s.product, "kind": s.kind, "volume": s.volume, "area": s.area,
                                  "centroid": list(s.centroid), "entities": list(s.entities)} for s in rep.stamped]}))
    else:
        u = rep.unit
        print(_safe(f"{rep.target}: {count(len(rep.stamped), 'product')} stamped" + (f", {count(rep.replaced, 'entity', 'entities')} replaced" if rep.replaced else "")))
        for s in rep.stamped:
            print(_safe(f"  {s.product} ({s.kind}): volume {s.volume:.12g} {u}³, area {s.area:.12g} {u}², centroid "
                        f"({', '.join(f'{c + 0.0:.10g}' for c in s.centroid)}) {u}"))
        for k in rep.skipped:
            print(_safe(f"  note: {k}"))
    return EXIT_OK


def _compare_settings(args):
    from .settings import CompareSettings

    return CompareSettings(properties=args.tolerance, deviation=args.deviation, match=args.match, budget=args.budget,
                           units=args.units)


def _compare_command(args) -> int:
    from .errors import PropgeoError

    if args.manifest or Path(args.a).is_dir():
        return _compare_collection(args)
    if args.b is None:
        raise PropgeoError("compare: give two STEP files (A B), two folders, or --manifest PAIRS.csv")
    from .translation.pairs import compare
    from .render.comparison import comparison_dict, comparison_text, write_comparison

    from .io import regular_file

    for x in (args.a, args.b):
        regular_file(x, "STEP file")  # missing, a folder, a device: named
    result = compare(args.a, args.b, _compare_settings(args))
    if args.report:
        write_comparison(result, Path(args.report), pictures=not args.no_pictures)
    print(dumps(comparison_dict(result)) if args.json else comparison_text(result))
    return EXIT_FAIL if result.verdict.is_failure else EXIT_OK


def _compare_collection(args) -> int:
    from .analysis.reports import Verdict
    from .batch.compare_run import pairs_of, run_compare_batch
    from .settings import BatchSettings

    pairs, unpaired = pairs_of(args.a, args.b, args.manifest)
    run = BatchSettings(workers=args.workers, timeout=args.timeout, max_memory_mb=args.max_memory, force=args.force,
                        scheduler=args.scheduler, progress=not args.quiet, units=args.units)
    report = Path(args.report or "propgeo-compare")
    summary = run_compare_batch(pairs, unpaired, run, _compare_settings(args), report_dir=report, db=args.db)
    for row in summary.rows:
        if row["status"] != "ok":
            print(_safe(f"propgeo: error: {row['path']}: {row['status']}: {row['result'].get('error', '')}"),
                  file=sys.stderr)
    if args.json:
        print(dumps({"pairs": summary.files, "computed": summary.computed, "reused": summary.reused,
                     "verdicts": summary.verdicts, "unpaired": [str(u) for u in unpaired], "report": str(report)}))
    else:
        print(f"report: {report / 'compare.html'} (and compare.json, compare.csv)")
        print(f"{count(summary.files, 'pair')} ({summary.computed} computed, {summary.reused} from the store), "
              f"{count(len(unpaired), 'file')} without a partner: " + ", ".join(f"{k} {v}" for k, v in sorted(summary.verdicts.items())))
        _name_failures(summary.rows)
    if any(r["status"] == "bad input" for r in summary.rows):
        return EXIT_BAD_INPUT
    return EXIT_FAIL if unpaired or any(r["verdict"] != Verdict.PASS for r in summary.rows) else EXIT_OK


IN_PROCESS = ("props", "section", "compare", "stamp", "extrude", "revolve", "quadrature")  # commands that run OCCT here


def main(argv: list[str] | None = None) -> int:
    """The command line. Run as a program (``argv`` None), a command that runs OCCT in this
    process runs in a forked child, so that a crash inside OCCT (a segfault on a file our checks
    let through) becomes one line naming the file and exit 2, never a dead process without a
    word. Called with ``argv`` (tests, scripts), it runs in the caller's process."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not args.debug:  # numpy's floating-point warnings name our source, not the problem: results are checked finite
        import warnings

        warnings.filterwarnings("ignore", message=r"(overflow|invalid value|divide by zero|underflow) encountered",
                                category=RuntimeWarning)
    if args.debug:  # OCCT's own console text too (occ/step_io.quiet_occt keeps it off otherwise)
        os.environ["PROPGEO_DEBUG"] = "1"
    if argv is None and args.command in IN_PROCESS and hasattr(os, "fork") and not os.environ.get("PROPGEO_NO_FORK"):
        return _in_child(args)
    return _run(args)


def _inputs(args) -> list[str]:
    names = []
    for key in ("files", "file", "a", "b"):
        v = getattr(args, key, None)
        names += [str(x) for x in (v if isinstance(v, list) else [v]) if x is not None]
    return names


def _in_child(args) -> int:
    """Run the command in a forked child and report how it ended (see :func:`main`)."""
    import signal

    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:  # the child: the command itself; its output goes where ours would
        code = EXIT_INTERNAL
        try:
            code = _run(args)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else EXIT_BAD_INPUT)
        finally:
            try:
                sys.stdout.flush()
                sys.stderr.flush()
            finally:
                os._exit(code)
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the child; we wait for it
    try:
        while True:
            try:
                _, status = os.waitpid(pid, 0)
                break
            except InterruptedError:  # pragma: no cover - retried by Python itself since 3.5
                continue
    finally:
        signal.signal(signal.SIGINT, old)
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        if sig == signal.SIGINT:
            print("propgeo: interrupted", file=sys.stderr)
            return 130
        name = signal.Signals(sig).name if sig in signal.Signals._value2member_map_ else str(sig)
        files = ", ".join(_safe(x) for x in _inputs(args)) or "its input"
        print(f"propgeo: error: {files}: OCCT crashed while processing it ({name}); the file is malformed in a way "
              "our checks did not catch", file=sys.stderr)
        return EXIT_BAD_INPUT
    return os.WEXITSTATUS(status)


def _safe(text: str) -> str:
    """Text as it can be printed on one line: control and bidirectional characters (a newline in
    a file name could forge a line of ours, ESC recolour the terminal) shown escaped, everything
    else as it is (:func:`propgeo_occ.text.visible`)."""
    from .text import visible

    return visible(text)


def _run(args) -> int:
    from .errors import PropgeoError

    from .progress import Activity

    commands = {"extrude": _solid_command, "revolve": _solid_command, "props": _props_command,
                "section": _section_command, "compare": _compare_command, "stamp": _stamp_command,
                "quadrature": _quadrature_command, "validate": _validate_command}
    try:
        with Activity(f"propgeo {args.command}"):  # a terminal never waits in silence
            code = commands[args.command](args)
        sys.stdout.flush()  # a reader that went away (``| head``) is met here, not at exit
        return code
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no error at interpreter exit
        return EXIT_OK
    except PropgeoError as exc:
        print(f"propgeo: error: {_safe(str(exc))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        print(f"propgeo: error: {_safe(str(exc.filename or ''))}: {_safe(str(exc.strerror or exc))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("propgeo: interrupted", file=sys.stderr)
        return 130
    except MemoryError as exc:  # the environment's limit, not the file: said as such
        files = ", ".join(_safe(x) for x in _inputs(args)) or "the command"
        print(f"propgeo: error: {files}: out of memory{f' ({_safe(str(exc))})' if str(exc) else ''}; free memory or "
              "raise the limit (ulimit -v) and run it again", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # noqa: BLE001 - the promise is one line, never a traceback
        if args.debug:
            raise
        print(f"propgeo: internal error: {type(exc).__name__}: {_safe(str(exc))} (rerun with --debug for a traceback)",
              file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())

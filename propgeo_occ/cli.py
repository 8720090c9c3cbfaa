"""The ``propgeo`` command line. Bad input exits with status 2 and one line on stderr naming the
problem and where it is; never a traceback (``--debug`` shows one for internal errors)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

EXIT_OK, EXIT_FAIL, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, status 2
        self.exit(EXIT_BAD_INPUT, f"propgeo: error: {message} (see 'propgeo {self.prog.split()[-1]} --help')\n" if " " in self.prog else f"propgeo: error: {message}\n")


def _props_table(props, title: str) -> str:
    import numpy as np

    e = props.error
    fmt = lambda a: "  ".join(f"{x: .15g}" for x in np.ravel(a))
    lines = [
        title,
        f"  volume             {props.volume:.15g}   (± {e.volume:.1e})",
        f"  surface area       {props.area:.15g}   (± {e.area:.1e})",
        f"  centroid           {fmt(props.centroid)}   (± {e.centroid.max():.1e})",
        "  inertia about the centroid (OCCT convention, off-diagonals = -products):",
    ]
    lines += [f"    {fmt(row)}" for row in props.inertia]
    lines += [f"                     (± {e.inertia.max():.1e})", f"  principal moments  {fmt(props.principal_moments)}", "  principal axes (rows):"]
    lines += [f"    {fmt(row)}" for row in props.principal_axes]
    return "\n".join(lines)


def _props_json(props) -> str:
    d = props.to_dict()
    keys = ("volume", "area", "centroid", "inertia", "principal_moments", "principal_axes", "error")
    return json.dumps({k: d[k] for k in keys}, indent=2)


def _solid_command(args) -> int:
    from . import Section, extrude, mass_properties, revolve

    section = Section.from_json(args.section)
    if args.command == "extrude":
        solid = extrude(section, args.length)
        title = f"{args.section}: extruded by {args.length:g}"
    else:
        x0, y0, dx, dy = args.axis
        solid = revolve(section, (x0, y0), (dx, dy), args.angle)
        title = f"{args.section}: revolved {args.angle:g}° about ({x0:g}, {y0:g}) + t({dx:g}, {dy:g})"
    props = mass_properties(solid, args.density, gauss_points=args.gauss_points)
    print(_props_json(props) if args.json else _props_table(props, title))
    return EXIT_OK


def _validate_command(args) -> int:
    from .validate.run import run_suite

    out = None if args.no_report else Path(args.out)
    rows = run_suite(out, args.tolerance)
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        print(f"{'case':16s} {'faces':>5s} {'volume':>9s} {'area':>9s} {'centroid':>9s} {'inertia':>9s}  verdict")
        for r in rows:
            if "diff" not in r:
                print(f"{r['name']:16s} {'':>5s} {r.get('error', '')}")
                continue
            d = r["diff"]
            print(f"{r['name']:16s} {r['faces']:5d} {d['volume']:9.1e} {d['area']:9.1e} {d['centroid']:9.1e} {d['inertia']:9.1e}  {r['verdict']}")
        n_pass = sum(r["verdict"] == "pass" for r in rows)
        print(f"{n_pass} of {len(rows)} cases agree with their closed forms to {args.tolerance:.0e} (relative)")
        if out is not None:
            print(f"report: {out / 'report.md'}, {out / 'report.json'}")
    return EXIT_OK if all(r["verdict"] == "pass" for r in rows) else EXIT_FAIL


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="propgeo", description="Exact geometric properties of NURBS solids (RIM), validated against OCCT.")
    p.add_argument("--debug", action="store_true", help="show a traceback on internal errors")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def solid_opts(sp):
        sp.add_argument("section", help="section JSON file: {points, segments[, units]}")
        sp.add_argument("--density", type=float, default=1.0)
        sp.add_argument("--gauss-points", type=int, default=None, help="force N Gauss points per span (paper: 6)")
        sp.add_argument("--json", action="store_true", help="print one JSON object")

    e = sub.add_parser("extrude", help="extrude a section along +z and print its properties")
    solid_opts(e)
    e.add_argument("--length", type=float, required=True)
    r = sub.add_parser("revolve", help="revolve a section about an in-plane axis and print its properties")
    solid_opts(r)
    r.add_argument("--axis", type=float, nargs=4, required=True, metavar=("X0", "Y0", "DX", "DY"))
    r.add_argument("--angle", type=float, default=360.0, help="degrees (default 360)")
    v = sub.add_parser("validate", help="run the built-in suite against closed forms and write a report")
    v.add_argument("--out", default="propgeo-report", help="report folder (default ./propgeo-report)")
    v.add_argument("--no-report", action="store_true", help="print only, write no files")
    v.add_argument("--tolerance", type=float, default=1e-13)
    v.add_argument("--json", action="store_true")
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from .errors import PropgeoError

    try:
        if args.command in ("extrude", "revolve"):
            return _solid_command(args)
        return _validate_command(args)
    except PropgeoError as exc:
        print(f"propgeo: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        print(f"propgeo: error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("propgeo: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the promise is one line, never a traceback
        if args.debug:
            raise
        print(f"propgeo: internal error: {type(exc).__name__}: {exc} (rerun with --debug for a traceback)", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())

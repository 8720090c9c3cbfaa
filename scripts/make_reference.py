"""Regenerate reference/: STEP files and one JSON record per built-in case.

    python scripts/make_reference.py [--out reference] [--eps 1e-9]

Never edit reference/ by hand: rerun this script and review the diff.
"""

from __future__ import annotations

import argparse
import datetime as dt
import sys
from pathlib import Path

from propgeo_occ.suite.cases import builtin_cases
from propgeo_occ.suite.reference import reference_record
from propgeo_occ.io import write_json
from propgeo_occ.settings import TOL
from propgeo_occ.suite.run import run_case, versions


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent.parent / "reference"))
    ap.add_argument("--eps", type=float, default=TOL.occt_eps)
    args = ap.parse_args(argv)
    out = Path(args.out)
    header = {
        "generated_by": "scripts/make_reference.py",
        "date": dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d"),
        "versions": versions(),
        "eps": args.eps,
    }
    failed = 0
    for case in builtin_cases():
        entry = run_case(case, eps=args.eps, step_dir=out)
        if "errors" not in entry:
            print(f"{case.name}: {entry.get('error')}", file=sys.stderr)
            failed += 1
            continue
        write_json(out / f"{case.name}.json", reference_record(entry, header))
        print(f"{case.name}: {entry['verdict']}, wrote {case.name}.json and {', '.join(entry['step_files'])}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

"""Benchmark group ``cadquery``: cadquery 2.8.0's own test suite with ``Shape.Volume``,
``Shape.Area`` and ``Shape.Center`` answered by propgeo (scripts/cadquery_answered.py).

The suite is taken from a git repository of cadquery (``--cadquery``, default
``$PROPGEO_CADQUERY``) at tag v2.8.0 and run twice in fresh processes: once as it is (its own
failures on this machine, which are not ours) and once answered. Every call records OCCT's value
and time beside ours; where the two differ by more than our estimate, the referee
(propgeo_occ.occ.referee: a tessellation, and our engine in the other parametrisation) says who
is off. Reported: the failures the answering adds (refusals, and values a test rejects), the
calls beyond our estimate and whom the referee sided with, every ``test_interpPlate`` solid, and
the time of our calls against OCCT's (median, 99th percentile, worst, the suite's sum).

    python scripts/bench.py --only cadquery --cadquery PATH_TO_CADQUERY_GIT
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
TAG = "v2.8.0"
# files of the suite that need what this machine has not (a display, jupyter, the docs' examples)
SKIP = ("test_vis.py", "test_jupyter.py", "test_fig.py")


def _checkout(repo: Path, into: Path) -> Path:
    """The suite's tests/ and examples/ at TAG, from a git directory or a work tree."""
    git = ["git", "--git-dir", str(repo)] if (repo / "HEAD").is_file() and not (repo / ".git").exists() else \
        ["git", "-C", str(repo)]
    archive = subprocess.run(git + ["archive", TAG, "tests", "examples"], capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    return into


def _run(root: Path, mode: str | None, record: Path, timeout: float) -> dict:
    """One run of the suite in a fresh process: {nodeid: outcome} and the seconds it took."""
    report = root / f"report-{mode or 'plain'}.json"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(HERE), str(root)]), PROPGEO_CQ_RECORD=str(record),
               MPLBACKEND="Agg", PYTHONDONTWRITEBYTECODE="1")
    args = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "no:propgeo", "-n", "0",
            "-o", "addopts=", "--timeout", "900", "--junit-xml", str(report.with_suffix(".xml")), "tests"]
    args += [a for f in SKIP for a in ("--ignore", f"tests/{f}")]
    if mode:
        env["PROPGEO_CQ_MODE"] = mode
        args[3:3] = ["-p", "cadquery_answered"]
    import time

    t0 = time.perf_counter()
    proc = subprocess.run(args, cwd=root, env=env, capture_output=True, text=True, timeout=timeout)
    seconds = time.perf_counter() - t0
    return {"outcomes": _junit(report.with_suffix(".xml")), "seconds": seconds, "tail": proc.stdout[-3000:]}


def _junit(path: Path) -> dict[str, str]:
    import xml.etree.ElementTree as ET

    out = {}
    for case in ET.parse(path).getroot().iter("testcase"):
        name = f"{case.get('classname')}::{case.get('name')}"
        kind = "passed"
        for child in case:
            if child.tag in ("failure", "error"):
                kind = child.tag + ": " + (child.get("message") or "")[:300]
            elif child.tag == "skipped":
                kind = "skipped"
        out[name] = kind
    return out


def _rows(record: Path) -> list[dict]:
    return [json.loads(line) for line in record.read_text().splitlines() if line.strip()] if record.exists() else []


def _differs(r: dict) -> bool:
    """The call's two answers differ beyond our estimate, the band and OCCT's round-off (as the
    plugin judged it when it called the referee)."""
    from cadquery_answered import _differs as differs

    return r["ours"] is not None and differs(r["ours"], r["occt"], r.get("estimate"), r.get("band", 0.0), r.get("size", 0.0))


def _plate_check(c: dict) -> dict:
    """One test_interpPlate solid against the converged tessellation (the referee's first
    opinion): within our estimate of it (both spreads counted), or marked uncertain with an
    estimate that covers it."""
    tess = ((c.get("referee") or {}).get("tessellation")) or {}
    out = {"occt": c["occt"], "ours": c["ours"], "estimate": c.get("estimate"), "side": (c.get("referee") or {}).get("side")}
    if tess and c["ours"] is not None:
        out.update(tessellation=tess["value"], spread=tess["spread"],
                   within=abs(c["ours"] - tess["value"]) <= c["estimate"] + tess["spread"])
    return out


def _pct(values: list[float], q: float) -> float:
    v = sorted(values)
    return v[min(len(v) - 1, int(round(q * (len(v) - 1))))] if v else float("nan")


def bench_cadquery(repo: str | os.PathLike | None, timeout: float = 3600) -> list[dict]:
    """The group's rows (see the module docstring); [] with a note when no repository is given."""
    if not repo or not Path(repo).exists():
        return [{"group": "cadquery", "name": "skipped", "note": "no cadquery repository (--cadquery or "
                 "$PROPGEO_CADQUERY): fetch CadQuery/cadquery and point at its git directory"}]
    with tempfile.TemporaryDirectory() as tmp:
        root = _checkout(Path(repo), Path(tmp))
        plain = _run(root, None, Path(tmp) / "plain.jsonl", timeout)
        record = Path(tmp) / "answered.jsonl"
        answered = _run(root, "answer", record, timeout)
        calls = _rows(record)
    added = {k: v for k, v in answered["outcomes"].items()
             if v.startswith(("failure", "error")) and not plain["outcomes"].get(k, "").startswith(("failure", "error"))}
    refusals = [c for c in calls if c["ours"] is None]
    beyond = [c for c in calls if _differs(c)]
    sides = {}
    for c in beyond:
        side = (c.get("referee") or {}).get("side", "undecided")
        sides[side] = sides.get(side, 0) + 1
    ours_t = [c["ours_s"] for c in calls]
    occt_t = [c["occt_s"] for c in calls]
    ratios = [c["ours_s"] / c["occt_s"] for c in calls if c["occt_s"] > 0]
    slow = [c for c in calls if c["ours_s"] > 1.0 and c["occt_s"] < 0.01]
    plates = [c for c in calls if "test_interpPlate" in c["test"]]
    summary = {
        "group": "cadquery", "name": "cadquery 2.8.0 test suite, Volume/Area/Center answered",
        "tests": len(answered["outcomes"]), "plain_failures": sum(1 for v in plain["outcomes"].values()
                                                                  if v.startswith(("failure", "error"))),
        "added_failures": len(added), "failures": added, "calls": len(calls), "refusals": len(refusals),
        "refused": sorted({c["refused"][:160] for c in refusals}),
        "beyond_estimate": len(beyond), "referee": sides,
        "beyond_not_ours": [{k: c.get(k) for k in ("test", "method", "type", "occt", "ours", "estimate", "referee")}
                            for c in beyond if (c.get("referee") or {}).get("side") != "ours"],
        "interp_plate": [{k: c.get(k) for k in ("method", "type", "occt", "ours", "estimate", "referee")} for c in plates],
        "interp_plate_solids": [_plate_check(c) for c in plates if c["method"] == "Volume" and c["type"] == "Solid"],
        "median_ratio": statistics.median(ratios) if ratios else float("nan"),
        "p99_s": _pct(ours_t, 0.99), "worst_s": max(ours_t) if ours_t else float("nan"),
        "worst_call": max(calls, key=lambda c: c["ours_s"])["test"] if calls else "",
        "slow_calls": len(slow), "ours_total_s": sum(ours_t), "occt_total_s": sum(occt_t),
        "plain_seconds": plain["seconds"], "answered_seconds": answered["seconds"],
    }
    return [summary]


def cadquery_lines(rows: list[dict]) -> list[str]:
    """The summary lines of the group for bench.md."""
    out = []
    for r in rows:
        if r.get("group") != "cadquery":
            continue
        if r["name"] == "skipped":
            return [f"cadquery suite: skipped ({r['note']})"]
        out += [
            f"cadquery 2.8.0 suite answered by propgeo: {r['tests']} tests, {r['added_failures']} failures added "
            f"(target ≤ 2, the documented conventions), {r['refusals']} refused calls of {r['calls']}",
            f"  calls beyond our estimate: {r['beyond_estimate']}; the referee sides with "
            + ", ".join(f"{k} {v}" for k, v in sorted(r["referee"].items())) + " (target: 0 not ours)",
            "  test_interpPlate solids: " + "; ".join(
                f"{p['ours']:.6g} ± {p['estimate']:.2g} (OCCT {p['occt']:.6g}, tessellation "
                + (f"{p['tessellation']:.6g} ± {p['spread']:.2g}: {'within' if p['within'] else 'NOT within'})"
                   if "tessellation" in p else "not needed: within our estimate of OCCT)")
                for p in r["interp_plate_solids"]),
            f"  time per call: median {r['median_ratio']:.1f}x OCCT's (target ≤ 5), 99th percentile {r['p99_s']:.3g} s, "
            f"worst {r['worst_s']:.3g} s ({r['worst_call']}); {r['slow_calls']} calls over 1 s where OCCT's took "
            f"under 10 ms (target 0); the suite's calls {r['ours_total_s']:.1f} s against OCCT's "
            f"{r['occt_total_s']:.2f} s ({r['ours_total_s'] / max(r['occt_total_s'], 1e-9):.0f}x, target ≤ 10)",
        ]
    return out


if __name__ == "__main__":
    rows = bench_cadquery(sys.argv[1] if len(sys.argv) > 1 else os.environ.get("PROPGEO_CADQUERY"))
    print(json.dumps(rows, indent=1, default=str, allow_nan=True))
    print("\n".join(cadquery_lines(rows)))

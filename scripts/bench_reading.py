"""Benchmark group ``part21`` (imported by scripts/bench.py): our Part 21 pass against OCCT's
reading of the same file, in one fresh process each.

Our pass is what every command runs before OCCT sees a file: the read with its checks (numbers,
nesting, ids, statements), the reference graph (dangling references, cycles), the assembly
graph, the length unit and the validation properties. OCCT's is ``STEPControl_Reader.ReadFile``
(its parse into its model; no transfer). On the corpus both run file after file in one process
with their imports done and a warm-up read of the smallest file (the import of scipy.sparse,
which the cycle check needs only for a cyclic or very deep graph, is timed apart); the big file (the corpus's largest part repeated with fresh ids until it reaches
``--big-mb``) is read once by each in a fresh process, which reports its time and its peak
memory above what the process held after its imports.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

_OURS = """
import json, resource, sys, time
from propgeo_occ.stepfile import length_unit, read_part21, validation_properties
from propgeo_occ.stepfile.part21 import Part21Error, check_assembly, check_references
t = time.perf_counter(); import scipy.sparse.csgraph; imports = time.perf_counter() - t
def one(f):
    p = read_part21(f); check_references(p); check_assembly(p); length_unit(p); validation_properties(p)
one(sys.argv[1])  # a warm-up on a small file (first calls of numpy and re)
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
out = []
for f in sys.argv[2:]:
    t = time.perf_counter()
    try:
        one(f)
        ok = True
    except Part21Error:
        ok = False
    out.append((f, time.perf_counter() - t, ok))
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"files": out, "scipy_import": imports, "peak_mb": (peak - base) / 1024}))
"""

_OCCT = """
import json, resource, sys, time
from OCP.STEPControl import STEPControl_Reader
from OCP.Message import Message, Message_Gravity
for p in Message.DefaultMessenger_s().Printers():
    p.SetTraceLevel(Message_Gravity.Message_Fail)
STEPControl_Reader().ReadFile(sys.argv[1])  # a warm-up on a small file
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
out = []
for f in sys.argv[2:]:
    t = time.perf_counter()
    STEPControl_Reader().ReadFile(f)
    out.append((f, time.perf_counter() - t, True))
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"files": out, "peak_mb": (peak - base) / 1024}))
"""


def _run(script: str, warm: str, files: list[str]) -> dict:
    res = subprocess.run([sys.executable, "-c", script, warm, *files], capture_output=True, text=True, cwd=ROOT,
                         timeout=3600)
    if res.returncode:
        raise RuntimeError(f"benchmark child failed: {res.stderr.strip()[-400:]}")
    return json.loads(res.stdout.strip().splitlines()[-1])


_TOKEN = re.compile(rb"'(?:[^']|'')*'|#(\d+)")


def big_file(src: Path, dst: Path, megabytes: float) -> int:
    """``src``'s DATA section repeated with fresh ids (each copy's ids shifted past the last)
    until the file holds ``megabytes``: a valid file of many independent products."""
    data = src.read_bytes()
    start = data.index(b"DATA;") + 5
    end = data.rindex(b"ENDSEC;")
    body = data[start:end]
    top = max(int(m.group(1)) for m in _TOKEN.finditer(body) if m.group(1))
    copies = max(1, int(megabytes * 1e6 / len(body)))
    with dst.open("wb") as out:
        out.write(data[:start])
        for k in range(copies):
            shift = k * top
            out.write(_TOKEN.sub(lambda m: m.group(0) if not m.group(1) else b"#%d" % (int(m.group(1)) + shift), body)
                      if shift else body)
        out.write(data[end:])
    return copies


def bench_part21(corpus: Path, big_mb: float) -> list[dict]:
    files = sorted(str(p) for p in corpus.iterdir() if p.suffix.lower() in (".stp", ".step"))
    warm = min(files, key=lambda f: Path(f).stat().st_size)
    ours, occt = _run(_OURS, warm, files), _run(_OCCT, warm, files)
    rows = [{"group": "part21", "name": Path(f).name, "ours": a, "occt": b, "read": ok}
            for (f, a, ok), (_, b, _) in zip(ours["files"], occt["files"])]
    rows.append({"group": "part21_imports", "name": "scipy.sparse.csgraph", "seconds": ours["scipy_import"]})
    if big_mb > 0:
        largest = max(files, key=lambda f: Path(f).stat().st_size)
        with tempfile.TemporaryDirectory() as tmp:
            big = Path(tmp) / "big.stp"
            copies = big_file(Path(largest), big, big_mb)
            size = big.stat().st_size / 1e6
            mine, theirs = _run(_OURS, warm, [str(big)]), _run(_OCCT, warm, [str(big)])
        rows.append({"group": "part21_big", "name": f"{Path(largest).name} x{copies}",
                     "megabytes": size, "ours": mine["files"][0][1], "occt": theirs["files"][0][1],
                     "read": mine["files"][0][2], "ours_peak_mb": mine["peak_mb"], "occt_peak_mb": theirs["peak_mb"]})
        print(f"  big file {size:.0f} MB: ours {rows[-1]['ours']:.1f} s, {mine['peak_mb']:.0f} MB; OCCT ReadFile "
              f"{rows[-1]['occt']:.1f} s, {theirs['peak_mb']:.0f} MB", flush=True)
    return rows


def part21_lines(rows: list[dict]) -> list[str]:
    rs = [r for r in rows if r["group"] == "part21"]
    if not rs:
        return []
    ours, occt = sum(r["ours"] for r in rs), sum(r["occt"] for r in rs)
    imp = next((r["seconds"] for r in rows if r["group"] == "part21_imports"), 0.0)
    worst = max(rs, key=lambda r: r["ours"] / max(r["occt"], 1e-9))
    slow = max(rs, key=lambda r: r["ours"] - r["occt"])
    lines = [f"target part21: our Part 21 pass (read, checks, references, assembly, unit, validation properties) "
             f"{ours:.2f} s / OCCT ReadFile {occt:.2f} s = {ours / occt:.2f} over {len(rs)} corpus files "
             f"(target <= 1); scipy.sparse ({imp:.2f} s to import) is imported only for a file whose reference graph "
             f"has a cycle or is deeper than 64",
             f"part21: worst file by ratio {worst['name']} ({worst['ours'] * 1e3:.1f} ms vs {worst['occt'] * 1e3:.1f} ms); "
             f"by time {slow['name']} ({slow['ours'] * 1e3:.0f} ms vs {slow['occt'] * 1e3:.0f} ms)"]
    for b in (r for r in rows if r["group"] == "part21_big"):
        memory = (f"peak memory {b['ours_peak_mb']:.0f} MB vs OCCT's {b['occt_peak_mb']:.0f} MB = "
                  f"{b['ours_peak_mb'] / b['occt_peak_mb']:.2f} (target <= 2)" if b["occt_peak_mb"] > 0 else
                  "peak memory not measured this run (the processes' maximum resident size did not grow past "
                  "their warm-up's)")
        lines.append(f"target part21: a {b['megabytes']:.0f} MB file ({b['name']}): our pass {b['ours']:.1f} s vs OCCT "
                     f"ReadFile {b['occt']:.1f} s = {b['ours'] / b['occt']:.2f} (target <= 1); {memory}")
    return lines


def part21_table(rows: list[dict]) -> list[str]:
    rs = [r for r in rows if r["group"] in ("part21", "part21_big")]
    if not rs:
        return []
    out = ["", "## Our Part 21 pass against OCCT's ReadFile (ms)", "", "| file | ours | OCCT ReadFile | ratio | read |",
           "|---|---|---|---|---|"]
    for r in rs:
        out.append(f"| {r['name']} | {r['ours'] * 1e3:.1f} | {r['occt'] * 1e3:.1f} | {r['ours'] / max(r['occt'], 1e-9):.2f} "
                   f"| {'yes' if r['read'] else 'refused'} |")
    return out

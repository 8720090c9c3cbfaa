"""Benchmark groups ``command`` and ``cad`` (imported by scripts/bench.py): what a user waits for.

``command``: per corpus file, the wall time of a fresh ``propgeo props FILE --engine rim --json``
against a fresh Python process that reads the file with OCP (``STEPControl_Reader``, transfer)
and runs BRepGProp's default rule (volume and surface): both with their imports, one after the
other, three times alternating (the medians), with the package byte-compiled as an install
leaves it, and the peak resident memory of each process. ``cad``: in a fresh process, the README's build123d part: its ``.volume`` (OCCT's
default rule, first call) against ``pg.mass_properties(part)`` (first call: conversion, plan, RIM).
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
COMMAND_RUNS = 3  # fresh processes per file and side: their median (one run varies by 1.5x on this machine)

_OCCT = """
import sys
from OCP.STEPControl import STEPControl_Reader
from OCP.GProp import GProp_GProps
from OCP.BRepGProp import BRepGProp
r = STEPControl_Reader(); r.ReadFile(sys.argv[1]); r.TransferRoots(); s = r.OneShape()
v, a = GProp_GProps(), GProp_GProps()
BRepGProp.VolumeProperties_s(s, v); BRepGProp.SurfaceProperties_s(s, a)
print(v.Mass(), a.Mass())
"""

_CAD = """
import json, sys, time
from build123d import Box, Cylinder, Mode, fillet
part = fillet(Box(40, 20, 10).edges().group_by()[-1], 3) - Cylinder(4, 10, mode=Mode.PRIVATE)
t = time.perf_counter(); v = part.volume; occt = time.perf_counter() - t
import propgeo_occ as pg
t = time.perf_counter()
if len(sys.argv) > 1:  # our modules loaded before the first call
    import propgeo_occ.api.cad, propgeo_occ.occ.step_read, propgeo_occ.occ.shapes, propgeo_occ.properties.mass
loaded = time.perf_counter() - t
t = time.perf_counter(); p = pg.mass_properties(part); ours = time.perf_counter() - t
t = time.perf_counter(); pg.mass_properties(part); again = time.perf_counter() - t
print(json.dumps({"occt": occt, "ours": ours, "again": again, "volume": v, "rim": p.volume, "loaded": loaded}))
"""


_CONVERT = """
import json, sys, time
from pathlib import Path
import propgeo_occ.occ.step_read as sr
spent = [0.0, 0]
inner = sr.face_as_trimmed
def timed(*a, **k):
    t = time.perf_counter()
    try:
        return inner(*a, **k)
    finally:
        spent[0] += time.perf_counter() - t
        spent[1] += 1
sr.face_as_trimmed = timed
out = []
for f in sys.argv[1:]:
    best = None
    for _ in range(2):  # the faster of two reads (this machine's load varies)
        spent[:] = [0.0, 0]
        try:
            bodies = sr.read_bodies(f)
        except Exception as exc:
            best = {"name": Path(f).name, "error": str(exc)[:200]}
            break
        if best is None or spent[0] < best["seconds"]:
            best = {"name": Path(f).name, "faces": spent[1], "seconds": spent[0], "bodies": len(bodies),
                    "definitions": len({b.definition or id(b) for b in bodies})}
    out.append(best)
print(json.dumps(out))
"""

_COMPARE = """
import json, sys, time
t = time.perf_counter()
import propgeo_occ as pg
import OCP.OCP, scipy.spatial, matplotlib.path, propgeo_occ.translation.pairs  # what compare loads on first use
imports = time.perf_counter() - t
t = time.perf_counter(); c = pg.compare(sys.argv[1], sys.argv[2]); s = time.perf_counter() - t
print(json.dumps({"seconds": s, "imports": imports, "verdict": str(c.verdict), "pairs": len(c.pairs)}))
"""


def bench_pipeline(corpus: Path) -> list[dict]:
    """The face conversion per face (every corpus file, one process), repeated instances of a
    definition, and ``compare`` on the README's pairs."""
    files = sorted(str(p) for p in corpus.iterdir() if p.suffix.lower() in (".stp", ".step"))
    res = subprocess.run([sys.executable, "-c", _CONVERT, *files], capture_output=True, text=True, cwd=ROOT, timeout=3600)
    rows = [{"group": "convert", **r} for r in json.loads(res.stdout.strip().splitlines()[-1])] if res.returncode == 0 else []
    beam = str(ROOT / "examples" / "c_beam.step")
    for name, a, b in (("C-beam against itself", beam, beam),
                       ("as1-oc-214 against as1-tu-203", str(corpus / "as1-oc-214.stp"), str(corpus / "as1-tu-203.stp"))):
        if not (Path(a).exists() and Path(b).exists()):
            continue
        r = subprocess.run([sys.executable, "-c", _COMPARE, a, b], capture_output=True, text=True, cwd=ROOT, timeout=1800)
        if r.returncode == 0:
            rows.append({"group": "compare", "name": name, **json.loads(r.stdout.strip().splitlines()[-1])})
            print(f"  compare {name}: {rows[-1]['seconds']:.2f} s", flush=True)
    return rows


def pipeline_lines(rows: list[dict]) -> list[str]:
    lines = []
    conv = [r for r in rows if r["group"] == "convert" and r.get("faces")]
    if conv:
        per = sorted((1e3 * r["seconds"] / r["faces"], r["name"]) for r in conv)
        total = 1e3 * sum(r["seconds"] for r in conv) / sum(r["faces"] for r in conv)
        lines.append(f"target conversion: per face, median over files {per[len(per) // 2][0]:.2f} ms, aggregate {total:.2f} ms, "
                     f"worst {per[-1][0]:.2f} ms ({per[-1][1]}) (target <= 1 ms median, <= 10 ms worst)")
        asm = [r for r in conv if r["definitions"] < r["bodies"]]
        if asm:
            lines.append("target assemblies: converted once per definition: " + ", ".join(
                f"{r['name']} {r['bodies']} bodies, {r['definitions']} converted" for r in asm))
    for r in (r for r in rows if r["group"] == "compare"):
        target = 1.0 if "itself" in r["name"] else 5.0
        lines.append(f"target compare: {r['name']} {r['seconds']:.2f} s (target <= {target:g} s), verdict {r['verdict']}; "
                     f"a fresh process also spends {r.get('imports', float('nan')):.2f} s importing OCP, scipy and our "
                     "modules first")
    return lines


_LAUNCH = """
import json, os, sys, time
t = time.perf_counter()
pid = os.fork()
if pid == 0:
    try:
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 1)
        os.dup2(null, 2)
        os.execvp(sys.argv[1], sys.argv[1:])
    finally:
        os._exit(127)
_, status, usage = os.wait4(pid, 0)
print(json.dumps([time.perf_counter() - t, os.waitstatus_to_exitcode(status), usage.ru_maxrss / 1024.0]))
"""


def _wall(args: list[str]) -> tuple[float, int, float]:
    """Wall time, exit code and peak resident memory (MB) of one fresh process. A small launcher
    process starts it and reads its rusage (wait4): a process forked from this one, which holds
    the other groups' data, would carry this one's resident size into its own peak."""
    res = subprocess.run([sys.executable, "-c", _LAUNCH, *args], capture_output=True, text=True, cwd=ROOT, timeout=1800)
    wall, code, mb = json.loads(res.stdout.strip().splitlines()[-1])
    return float(wall), int(code), float(mb)


def compiled_package() -> None:
    """Byte-compile the installed package first, as ``pip install`` does: a shell that sets
    PYTHONDONTWRITEBYTECODE (this machine's does) would otherwise make every fresh process
    compile our sources again, a cost no installed user pays (0.1-0.3 s a run)."""
    import importlib.util

    spec = importlib.util.find_spec("propgeo_occ")
    for where in (spec.submodule_search_locations or []) if spec else []:
        subprocess.run([sys.executable, "-m", "compileall", "-q", where], capture_output=True, timeout=600)


def bench_command(corpus: Path) -> list[dict]:
    propgeo = str(Path(sys.executable).parent / "propgeo")
    compiled_package()
    rows = []
    for f in sorted(p for p in corpus.iterdir() if p.suffix.lower() in (".stp", ".step")):
        runs = []
        for _ in range(COMMAND_RUNS):  # alternating, so that all three see the same machine
            runs.append((_wall([sys.executable, "-c", _OCCT, str(f)]), _wall([propgeo, "props", str(f), "--engine", "rim", "--json"]),
                         _wall([propgeo, "props", str(f), "--json"])))
        occt, ours = statistics.median(r[0][0] for r in runs), statistics.median(r[1][0] for r in runs)
        default = statistics.median(r[2][0] for r in runs)
        occt_rc, occt_mb = runs[0][0][1], max(r[0][2] for r in runs)
        rc, mb = runs[0][1][1], max(r[1][2] for r in runs)
        rows.append({"group": "command", "name": f.name, "ours": ours, "occt": occt, "exit": rc, "occt_exit": occt_rc,
                     "peak_mb": mb, "occt_peak_mb": occt_mb, "default": default, "default_exit": runs[0][2][1],
                     "default_peak_mb": max(r[2][2] for r in runs)})
        print(f"  {f.name}: props {default:.2f} s (exit {runs[0][2][1]}), --engine rim {ours:.2f} s (exit {rc}, {mb:.0f} MB), "
              f"OCP read + default rule {occt:.2f} s ({occt_mb:.0f} MB)", flush=True)
    return rows


def bench_cad() -> list[dict]:
    """The README part's first call, in a fresh process, twice: as a user meets it (our modules
    load on first use) and with them loaded first (the call's own work)."""
    rows = []
    for name, extra in (("README part", []), ("README part, modules loaded", ["loaded"])):
        res = subprocess.run([sys.executable, "-c", _CAD, *extra], capture_output=True, text=True, cwd=ROOT, timeout=600)
        if res.returncode:
            rows.append({"group": "cad", "name": name, "skipped": res.stderr.strip()[-300:]})
            continue
        rows.append({"group": "cad", "name": name, **json.loads(res.stdout.strip().splitlines()[-1])})
    return rows


def command_lines(rows: list[dict]) -> list[str]:
    lines = []
    rs = [r for r in rows if r["group"] == "command" and r["exit"] in (0, 1) and r["occt_exit"] == 0]
    if rs:
        ratios = sorted(r["ours"] / r["occt"] for r in rs)
        worst = max(rs, key=lambda r: r["ours"] / r["occt"])
        total = sum(r["ours"] for r in rs) / sum(r["occt"] for r in rs)
        within = sum(1 for x in ratios if x <= 1.0)
        lines.append(f"target command: propgeo props FILE --engine rim / a fresh OCP read + default rule: median "
                     f"{ratios[len(ratios) // 2]:.2f}, aggregate {total:.2f}, worst {worst['ours'] / worst['occt']:.2f} "
                     f"({worst['name']}); {within} of {len(rs)} files within 1.0 (target: median <= 1, worst <= 1.5)")
        ds = [r for r in rs if "default" in r and r["default_exit"] in (0, 1)]
        if ds:
            dr = sorted(r["default"] / r["occt"] for r in ds)
            dworst = max(ds, key=lambda r: r["default"] / r["occt"])
            lines.append(f"target command: propgeo props FILE (default engines: RIM, OCCT's default rule, its adaptive rule "
                         f"where needed) / the same OCP process: median {dr[len(dr) // 2]:.2f}, aggregate "
                         f"{sum(r['default'] for r in ds) / sum(r['occt'] for r in ds):.2f}, worst "
                         f"{dworst['default'] / dworst['occt']:.2f} ({dworst['name']}); {sum(1 for x in dr if x <= 2)} of "
                         f"{len(dr)} files within 2 (target: every file <= 2, median <= 1.2)")
        peak = max(rs, key=lambda r: r.get("peak_mb", 0.0))
        if "peak_mb" in peak:
            lines.append(f"target memory: peak resident memory of propgeo props FILE: max {peak['peak_mb']:.0f} MB "
                         f"({peak['name']}; OCP's read + default rule on it {peak['occt_peak_mb']:.0f} MB), median "
                         f"{sorted(r['peak_mb'] for r in rs)[len(rs) // 2]:.0f} MB (target <= 1024 MB)")
    for r in (r for r in rows if r["group"] == "cad" and "ours" in r):
        if r["name"] == "README part":
            lines.append(f"target cad: pg.mass_properties(part) first call {r['ours'] * 1e3:.1f} ms vs its .volume "
                         f"{r['occt'] * 1e3:.2f} ms = {r['ours'] / r['occt']:.0f}x (target <= 5x); asked again "
                         f"{r['again'] * 1e3:.2f} ms")
        else:
            lines.append(f"cad: the same first call with our modules loaded beforehand ({r['loaded'] * 1e3:.0f} ms): "
                         f"{r['ours'] * 1e3:.1f} ms = {r['ours'] / r['occt']:.0f}x its .volume")
    return lines


def command_table(rows: list[dict]) -> list[str]:
    rs = [r for r in rows if r["group"] == "command"]
    if not rs:
        return []
    out = ["", "## The whole command against OCP's read and default rule (s, fresh processes)", "",
           "| file | propgeo props --engine rim | exit | peak MB | OCP read + BRepGProp default | peak MB | ratio |",
           "|---|---|---|---|---|---|---|"]
    for r in rs:
        out.append(f"| {r['name']} | {r['ours']:.2f} | {r['exit']} | {r.get('peak_mb', float('nan')):.0f} | {r['occt']:.2f} | "
                   f"{r.get('occt_peak_mb', float('nan')):.0f} | {r['ours'] / r['occt']:.2f} |")
    return out

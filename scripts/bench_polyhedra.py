"""Benchmark group ``polyhedra`` (imported by scripts/bench.py): loading a closed polyhedron of
many planar faces, the scale case of hostile input round two (a grid cube: each side an n × n
grid of quadrilaterals, 6 n² faces, volume 1000 mm³).

Per size, in fresh processes one after the other: OCCT alone (``STEPControl_Reader``, transfer,
BRepGProp's default volume) against our ``load_step`` (Part 21 checks, XCAF read, every face
converted and mapped to its entity), each with its wall time (imports excluded: both pay them)
and its peak resident memory. The polyhedra are built with OCP (tests/occ_builders.grid_cube)
into a cache folder outside the repository (~/.cache/propgeo-bench: 50k faces are 140 MB).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SIZES = (18, 29, 46, 91)  # 1944, 5046, 12696 and 49686 faces
QUICK = (18,)

_BUILD = """
import sys
sys.path.insert(0, sys.argv[3])
from occ_builders import grid_cube
from propgeo_occ.occ.step_io import write_step
write_step(grid_cube(int(sys.argv[1])), sys.argv[2])
"""

_HWM = """
def _hwm():  # this process's own peak (VmHWM is reset at exec; ru_maxrss keeps the forking parent's)
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
"""

_OCCT = _HWM + """
import json, sys, time
from OCP.STEPControl import STEPControl_Reader
from OCP.GProp import GProp_GProps
from OCP.BRepGProp import BRepGProp
t = time.perf_counter()
r = STEPControl_Reader(); r.ReadFile(sys.argv[1]); r.TransferRoots(); s = r.OneShape()
g = GProp_GProps(); BRepGProp.VolumeProperties_s(s, g)
print(json.dumps({"seconds": time.perf_counter() - t, "volume": g.Mass(),
                  "peak_mb": _hwm()}))
"""

_OURS = _HWM + """
import json, sys, time
from propgeo_occ.occ.load import load_step
t = time.perf_counter()
m = load_step(sys.argv[1])
faces = sum(len(b.faces) for b in m.bodies)
mapped = sum(f is not None for b in m.bodies for f in b.face_entities)
print(json.dumps({"seconds": time.perf_counter() - t, "faces": faces, "mapped": mapped,
                  "incomplete": sum(bool(b.diagnostics) for b in m.bodies),
                  "peak_mb": _hwm()}))
"""


def _run(code: str, *args: str, timeout: float = 3600) -> dict:
    """Run ``code`` in a fresh Python: its JSON line (with its own peak resident memory)."""
    res = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=timeout,
                         cwd=ROOT)
    if res.returncode != 0:
        return {"error": (res.stderr.strip().splitlines() or ["exit %d" % res.returncode])[-1][:200]}
    return json.loads(res.stdout.strip().splitlines()[-1])


def bench_polyhedra(folder: Path, quick: bool = False) -> list[dict]:
    folder.mkdir(parents=True, exist_ok=True)
    rows = []
    for n in QUICK if quick else SIZES:
        path = folder / f"grid_cube_{n}.step"
        if not path.exists():
            built = subprocess.run([sys.executable, "-c", _BUILD, str(n), str(path), str(ROOT / "tests")],
                                   capture_output=True, text=True, cwd=ROOT)
            if built.returncode != 0:
                rows.append({"group": "polyhedra", "name": f"grid cube n={n}", "skipped": built.stderr[-200:]})
                continue
        occt, ours = _run(_OCCT, str(path)), _run(_OURS, str(path))
        row = {"group": "polyhedra", "name": f"grid cube n={n}", "faces": 6 * n * n, "occt": occt, "ours": ours}
        if "seconds" in occt and "seconds" in ours:
            row["ratio"] = ours["seconds"] / occt["seconds"]
        rows.append(row)
        print(f"  {row['name']}: {row['faces']} faces, OCCT {occt.get('seconds', float('nan')):.1f} s, ours "
              f"{ours.get('seconds', float('nan')):.1f} s, peak {ours.get('peak_mb')} MB", flush=True)
    return rows


def polyhedra_lines(rows: list[dict]) -> list[str]:
    rs = [r for r in rows if r["group"] == "polyhedra" and "ratio" in r]
    if not rs:
        return []
    out = ["", "polyhedra (loading, ours / OCCT's read + transfer + default volume, fresh processes):"]
    for r in rs:
        peak = r["ours"].get("peak_mb")
        out.append(f"  {r['faces']:>6} faces: {r['ratio']:.2f}x ({r['ours']['seconds']:.1f} s against "
                   f"{r['occt']['seconds']:.1f} s), peak {'%.0f MB' % peak if peak else 'not measured'}, "
                   f"{r['ours']['mapped']}/{r['ours']['faces']} faces mapped to their entity")
    if len(rs) >= 2:
        import math

        a, b = rs[0], rs[-1]
        k = math.log(b["ours"]["seconds"] / a["ours"]["seconds"]) / math.log(b["faces"] / a["faces"])
        out.append(f"  our load time grows as faces^{k:.2f} ({a['faces']} to {b['faces']} faces)")
    return out

"""Benchmark group ``mass`` (imported by scripts/bench.py): what materials, assembly totals and
the overlap check add to ``propgeo props`` on a 250-solid assembly (a 10 × 25 grid of boxes and
cylinders under five sub-assemblies, each part its own product, densities by a material map).

In one fresh process: OCCT's read, transfer and default volume of every solid (the reference of
every speed figure here), then ``analyse_step`` as ``props`` runs it (default engine) with the
map, the time inside the mass stage (materials, per-node sums, the overlap check of ``auto``)
measured by wrapping it. The share of the mass stage in props' time is the figure; ``report`` (every
pair of solids checked for overlap) is timed beside it.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

_BUILD = """
import sys
import cadquery as cq
top = cq.Assembly(name="grid")
for g in range(5):
    sub = cq.Assembly(name=f"row{g}")
    for k in range(50):
        i = g * 50 + k
        shape = cq.Workplane().box(4, 3, 2) if i % 2 else cq.Workplane().cylinder(3, 1.5)
        sub.add(shape, name=f"p{i}", loc=cq.Location((10.0 * (k % 10), 10.0 * (k // 10), 0), (0, 0, 1), 7.0 * i))
    top.add(sub, name=f"row{g}", loc=cq.Location((0, 60.0 * g, 0)))
top.export(sys.argv[1])
"""

_RUN = """
import json, sys, time
from OCP.STEPControl import STEPControl_Reader
from OCP.GProp import GProp_GProps
from OCP.BRepGProp import BRepGProp
from OCP.TopExp import TopExp_Explorer
from OCP.TopAbs import TopAbs_SOLID
t = time.perf_counter()
r = STEPControl_Reader(); r.ReadFile(sys.argv[1]); r.TransferRoots(); s = r.OneShape()
e = TopExp_Explorer(s, TopAbs_SOLID); n = 0
while e.More():
    g = GProp_GProps(); BRepGProp.VolumeProperties_s(e.Current(), g); n += 1; e.Next()
occt = time.perf_counter() - t
import propgeo_occ.analysis.mass_report as mr
from propgeo_occ.analysis.files import analyse_step
inner = mr.mass_report
spent = []
def timed(*a, **k):
    t0 = time.perf_counter(); out = inner(*a, **k); spent.append(time.perf_counter() - t0); return out
mr.mass_report = timed
out = {"solids": n, "occt_seconds": occt}
for mode in ("auto", "report"):
    spent.clear()
    t = time.perf_counter()
    rep = analyse_step(sys.argv[1], materials=sys.argv[2], overlaps=mode)
    out[mode] = {"props_seconds": time.perf_counter() - t, "mass_seconds": spent[0],
                 "bodies": len(rep.bodies), "mass": rep.masses.nodes[0].props.mass,
                 "complete": rep.masses.nodes[0].complete, "overlaps": len(rep.masses.overlaps)}
print(json.dumps(out))
"""


def bench_mass(folder: Path) -> list[dict]:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "grid_250.step"
    if not path.exists():
        built = subprocess.run([sys.executable, "-c", _BUILD, str(path)], capture_output=True, text=True, cwd=ROOT)
        if built.returncode != 0:
            return [{"group": "mass", "name": "250-solid assembly", "skipped": built.stderr[-300:]}]
    materials = folder / "grid_materials.toml"
    materials.write_text('density_unit = "g/cm^3"\n[products]\n"p*" = 7.85\n')
    res = subprocess.run([sys.executable, "-c", _RUN, str(path), str(materials)], capture_output=True, text=True,
                         cwd=ROOT, timeout=3600)
    if res.returncode != 0:
        return [{"group": "mass", "name": "250-solid assembly", "skipped": res.stderr.strip()[-300:]}]
    row = {"group": "mass", "name": "250-solid assembly", **json.loads(res.stdout.strip().splitlines()[-1])}
    a = row["auto"]
    row["mass_share"] = a["mass_seconds"] / (a["props_seconds"] - a["mass_seconds"])
    print(f"  {row['name']}: props {a['props_seconds']:.1f} s ({a['props_seconds'] / row['occt_seconds']:.1f}x OCCT's "
          f"read + volumes {row['occt_seconds']:.1f} s); the mass stage {a['mass_seconds']:.2f} s, "
          f"+{100 * row['mass_share']:.1f} %", flush=True)
    return [row]


def mass_lines(rows: list[dict]) -> list[str]:
    rs = [r for r in rows if r["group"] == "mass" and "auto" in r]
    out = []
    for r in rs:
        a, p = r["auto"], r["report"]
        out += ["", f"mass ({r['solids']} solids, densities by a material map; OCCT's read + default volume of every "
                    f"solid {r['occt_seconds']:.2f} s):",
                f"  props {a['props_seconds']:.2f} s ({a['props_seconds'] / r['occt_seconds']:.2f}x OCCT); materials, "
                f"assembly totals and the auto overlap check {a['mass_seconds']:.3f} s: +{100 * r['mass_share']:.1f} % "
                f"of the rest (target <= 5 %); total mass {a['mass']:.6g} kg, complete {a['complete']}",
                f"  --overlaps report (every pair of solids whose boxes meet): {p['mass_seconds']:.2f} s for the mass "
                f"stage, {p['overlaps']} overlaps"]
    return out

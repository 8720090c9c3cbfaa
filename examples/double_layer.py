"""The potential of a uniform double layer (the solid angle) on a real part's exact boundary:
4π at points inside the material, 0 outside, and how the accuracy behaves as the point
approaches the surface.

    python examples/double_layer.py [PART.step] [-o double_layer.png]

Without a file, the part is a filleted build123d box (40 × 20 × 10 mm, 2 mm fillets). For a
point p at distance d inside and outside the middle of the part's largest face, it
integrates (x − p)·n / |x − p|³ over the boundary twice: with ``pg.flux`` (refined for the
kernel itself) and with the fixed point set of ``pg.boundary_quadrature`` (the moments' rule),
and plots each one's error against its own estimate.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

import propgeo_occ as pg
from propgeo_occ.properties.boundary import double_layer, solid_angle_sum



def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("step", nargs="?", default=None)
    ap.add_argument("-o", "--output", default="double_layer.png")
    args = ap.parse_args(argv)
    if args.step:
        solid = max(pg.load_step(args.step).solids(), key=lambda s: pg.mass_properties(s).volume)
    else:
        from build123d import Box, fillet

        (solid,) = pg.solids_of(fillet(Box(40, 20, 10).edges(), 2.0))
    name = Path(args.step).name if args.step else "filleted box"
    q = pg.boundary_quadrature(solid)
    faces = q.face >= 0
    # the middle of the largest face: its quadrature point nearest to the face's centroid
    area = np.bincount(q.face[faces], q.weights[faces])
    big = int(np.argmax(area))
    on = np.flatnonzero(q.face == big)
    centre = (q.weights[on, None] * q.points[on]).sum(axis=0) / area[big]
    k = on[np.argmin(np.linalg.norm(q.points[on] - centre, axis=1))]
    x0, n0 = q.points[k], q.normals[k]
    rows = []
    # the wall's thickness behind x0: the nearest boundary point of another face near the inward ray
    rel = q.points - x0
    depth = -(rel @ n0)
    lateral = np.linalg.norm(rel + depth[:, None] * n0, axis=1)
    behind = (q.face != big) & (depth > 1e-9 * solid.size) & (lateral < 0.05 * solid.size)
    thickness = float(depth[behind].min()) if np.any(behind) else float(np.ptp(q.points @ n0))
    for d in min(0.1 * solid.size, 0.25 * thickness) * np.logspace(0, -4, 9):
        for side, expected in ((-1, 4 * math.pi), (1, 0.0)):
            p = x0 + side * d * n0
            adaptive = pg.flux(solid, double_layer(p), rtol=1e-13)
            fixed = solid_angle_sum(q, p)
            rows.append((d, side, abs(adaptive.value - expected), adaptive.error, abs(fixed.value - expected), fixed.error))
            print(f"d = {d:.2e} {'inside ' if side < 0 else 'outside'}: pg.flux error {rows[-1][2]:.1e} (estimate "
                  f"{adaptive.error:.1e}); point set error {rows[-1][4]:.1e} (estimate {fixed.error:.1e})")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    r = np.array(rows)
    for side, marker, label in ((-1, "o", "inside"), (1, "s", "outside")):
        s = r[r[:, 1] == side]
        ax.loglog(s[:, 0], np.maximum(s[:, 2], 1e-17), marker + "-", label=f"pg.flux error, {label}")
        ax.loglog(s[:, 0], s[:, 3], marker + ":", mfc="none", label=f"pg.flux estimate, {label}")
        ax.loglog(s[:, 0], np.maximum(s[:, 4], 1e-17), marker + "--", alpha=0.6, label=f"point set error, {label}")
    ax.axvline(0.01 * solid.size, color="grey", lw=0.8)
    ax.set_xlabel("distance of p from the surface [mm]")
    ax.set_ylabel("|Σ w (x−p)·n/|x−p|³ − (4π or 0)|")
    ax.set_title(f"{name}: solid angle at p, 4π inside, 0 outside")
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.output, dpi=110)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

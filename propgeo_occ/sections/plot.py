"""A picture of a section and its properties (matplotlib, off-screen): the figure filled with
holes clear, the centroid, the principal axes with their angle, the plastic neutral axes and the
extreme fibres, so an engineer can check the numbers at a glance."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..io import atomic_path
from .figure import PlaneFigure
from .properties import SectionProperties

PLOT_SIZE_IN = (8.0, 6.0)
PLOT_DPI = 100


WARPING_GRID = 100  # points across the larger side for the warping colour map


def _warping_map(ax, figure: PlaneFigure, props: SectionProperties, lo, hi, fig, region) -> None:
    from .torsion import warping_function  # noqa: PLC0415

    span = hi - lo
    nx, ny = (np.maximum(8, np.round(WARPING_GRID * span / span.max()))).astype(int)
    gx, gy = np.linspace(lo[0], hi[0], nx), np.linspace(lo[1], hi[1], ny)
    xx, yy = np.meshgrid(gx, gy)
    pts = np.column_stack([xx.ravel(), yy.ravel()])
    inside = region.contains_points(pts)
    w = np.full(len(pts), np.nan)
    w[inside] = warping_function(figure, pts[inside], geometry=props)
    w = w.reshape(xx.shape)
    im = ax.imshow(w, origin="lower", extent=(lo[0], hi[0], lo[1], hi[1]), cmap="coolwarm", interpolation="bilinear")
    fig.colorbar(im, ax=ax, shrink=0.8, label="warping function ω (about the centroid)")


def plot_section(figure: PlaneFigure, props: SectionProperties, out: str | Path, *, title: str = "") -> Path:
    """Write the picture to ``out`` (PNG, 800 × 600 px) atomically; returns the path. With the
    torsion properties, the warping function is drawn as a colour map and the shear centre
    marked."""
    import matplotlib  # noqa: PLC0415  (plotting is optional at import time)

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt  # noqa: PLC0415
    from matplotlib.path import Path as MPath  # noqa: PLC0415
    from matplotlib.patches import PathPatch  # noqa: PLC0415

    out = Path(out)
    polys = figure.polylines(per_piece=24)
    verts, codes = [], []
    for poly in polys:
        verts.extend(poly.tolist() + [poly[0].tolist()])
        codes.extend([MPath.MOVETO] + [MPath.LINETO] * (len(poly) - 1) + [MPath.CLOSEPOLY])
    fig, ax = plt.subplots(figsize=PLOT_SIZE_IN, dpi=PLOT_DPI)
    try:
        allpts = np.concatenate(polys)
        lo, hi = allpts.min(0), allpts.max(0)
        size = float(np.max(hi - lo))
        if props.torsion is not None:  # the warping function as a colour map under the outline
            _warping_map(ax, figure, props, lo, hi, fig, MPath(verts, codes))
            ax.plot([props.x_se], [props.y_se], "x", ms=10, mew=2, color="#d94801", label="shear centre")
        ax.add_patch(PathPatch(MPath(verts, codes), facecolor="none" if props.torsion is not None else "#9ecae1",
                               edgecolor="#08519c", lw=1.2))
        c = np.array([props.cx, props.cy])
        reach = 0.6 * size
        ph = math.radians(props.phi)
        e1, e2 = np.array([math.cos(ph), math.sin(ph)]), np.array([-math.sin(ph), math.cos(ph)])
        for e, name in ((e1, "1"), (e2, "2")):
            seg = np.array([c - reach * e, c + reach * e])
            ax.plot(seg[:, 0], seg[:, 1], color="#cb181d", lw=1.0)
            ax.annotate(name, tuple(c + reach * e), color="#cb181d", fontsize=10)
        label = (f"φ = {props.phi:.4f}° (± {props.errors['phi']:.0e})" if props.principal_axes_defined
                 else "I11 = I22: any axis is principal")
        ax.annotate(label, tuple(c + 0.05 * size * (e1 + e2)), color="#cb181d", fontsize=9)
        # plastic neutral axes: horizontal and vertical, and the principal ones
        kw: dict[str, Any] = dict(color="#238b45", lw=1.0, ls="--")
        ax.plot([lo[0], hi[0]], [props.y_pc, props.y_pc], **kw, label="plastic neutral axes")
        ax.plot([props.x_pc, props.x_pc], [lo[1], hi[1]], **kw)
        for e, off, d in ((e1, props.pna_11, e2), (e2, props.pna_22, e1)):
            base = c + off * d
            seg = np.array([base - reach * e, base + reach * e])
            ax.plot(seg[:, 0], seg[:, 1], color="#238b45", lw=0.7, ls=":")
        # extreme fibres: the lines parallel to each principal axis through the farthest points
        fib: dict[str, Any] = dict(color="#6a51a3", lw=0.8, ls=(0, (1, 2)))
        for along, key in ((e1, "2"), (e2, "1")):
            for dist, point in zip(props.extreme_fibres[key][0], props.extreme_fibres[key][1]):
                base = np.asarray(point)
                seg = np.array([base - reach * along, base + reach * along])
                ax.plot(seg[:, 0], seg[:, 1], **fib)
        pts = np.array([p for k in ("1", "2") for p in props.extreme_fibres[k][1]])
        ax.plot(pts[:, 0], pts[:, 1], "o", ms=5, mfc="none", mec="#6a51a3", label="extreme fibres")
        ax.plot([props.cx], [props.cy], "+", ms=14, mew=2, color="black", label="centroid")
        ax.set_aspect("equal")
        pad = 0.08 * size
        if props.torsion is not None:  # the shear centre may lie outside the figure (a channel)
            sc = np.array([props.x_se, props.y_se])
            lo, hi = np.minimum(lo, sc), np.maximum(hi, sc)
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
        unit = f" [{props.units}]" if props.units else ""
        ax.set_title(title or f"A = {props.area:.6g}{unit}, centroid ({props.cx:.5g}, {props.cy:.5g})", fontsize=10)
        ax.legend(loc="best", fontsize=8, framealpha=0.8)
        ax.grid(True, lw=0.3)
        with atomic_path(out) as tmp:
            fig.savefig(tmp, format="png", dpi=PLOT_DPI)
    finally:
        plt.close(fig)
    return out

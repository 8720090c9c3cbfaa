"""Where two models differ, as one picture: A and B from three views (isometric, front, top),
drawn to scale. A's surface is coloured by its distance to B (the deviation's own samples, each
triangle by its nearest sample), on a colour bar in the model unit with the tolerance marked; B's
faces are coloured by what the face findings say about them (no counterpart, merged, type
changed, differing in part) and A's faces with a finding are outlined in its colour; the worst point is marked on
both rows. matplotlib only (no display); the tessellation comes from OCCT (:mod:`..occ.mesh`)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..io import png_base64
from .pairs import PairReport

VIEWS = (("isometric", 25.0, -60.0), ("front (−y)", 0.0, -90.0), ("top (+z)", 90.0, -90.0))
MAX_TRIANGLES = 12000  # per model: enough to read, quick to draw
WIDTH_PX, HEIGHT_PX, DPI = 1180, 760, 100
GREY = (0.78, 0.8, 0.83)
KINDS = {  # finding → colour (B's faces, and the outline of A's)
    "no counterpart": (0.84, 0.15, 0.16),
    "merged / split": (1.0, 0.6, 0.1),
    "type changed": (0.58, 0.4, 0.74),
    "differs in part": (0.97, 0.5, 0.75),
}


def _mesh(shape, size: float, place):
    """Triangles (m, 3, 3) in the comparison's frame and unit, and their faces. ``place`` is
    (matrix, offset) from the shape's own coordinates (mm) to the comparison's."""
    from ..occ.mesh import tessellate_faces

    matrix, offset = place
    v, t, face = tessellate_faces(shape, _deflection(size, matrix), 0.35)
    v = v @ np.asarray(matrix).T + offset
    if len(t) > MAX_TRIANGLES:  # keep the largest triangles' share of each face
        keep = np.linspace(0, len(t) - 1, MAX_TRIANGLES).astype(int)
        t, face = t[keep], face[keep]
    return v[t], face


def _deflection(size: float, matrix) -> float:
    """OCCT's meshing deflection in the shape's own coordinates (mm) for 4e-3 of the part's size
    in the comparison's unit (``matrix``: the map between them)."""
    scale = float(abs(np.linalg.det(matrix))) ** (1.0 / 3.0) or 1.0
    return 4e-3 * size / scale


def _outlines(shape, kinds: dict[int, str], size: float, place) -> dict[str, list[np.ndarray]]:
    """The edges of the faces with a finding, by finding, in the comparison's frame."""
    from ..occ.mesh import face_outlines

    matrix, offset = place
    out: dict[str, list[np.ndarray]] = {}
    for kind in KINDS:
        faces = [i for i, k in kinds.items() if k == kind]
        if faces:
            out[kind] = [x @ np.asarray(matrix).T + offset for x in face_outlines(shape, faces, _deflection(size, matrix))]
    return out


def _kinds(p: PairReport) -> tuple[dict[int, str], dict[int, str]]:
    """Face findings by face: (A's faces, B's faces) → finding."""
    f = p.faces
    a: dict[int, str] = {}
    b: dict[int, str] = {}
    for i in f.partly_b:
        a[i] = "differs in part"
    for j in f.partly_a:
        b[j] = "differs in part"
    for i, js in f.split:
        a[i] = "merged / split"
        b.update({j: "merged / split" for j in js})
    for j, is_ in f.merged:
        b[j] = "merged / split"
        a.update({i: "merged / split" for i in is_})
    for i, _, j, _ in f.changed:
        a[i] = b[j] = "type changed"
    for i in f.missing_in_b:
        a[i] = "no counterpart"
    for j in f.missing_in_a:
        b[j] = "no counterpart"
    return a, b


def _shade(tri: np.ndarray) -> np.ndarray:
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    light = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    return 0.55 + 0.45 * np.abs(n @ light)


def deviation_picture(p: PairReport, shape_a, shape_b, unit: str, place_a, place_b) -> str:
    """PNG (base64) of pair ``p``: A coloured by deviation and B by its face findings, three
    views; ``place_a``/``place_b``: (matrix, offset) from each shape's coordinates to A's frame."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.patches import Patch
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    size = p.props_a.area ** 0.5 if p.props_a.area > 0 else 1.0
    tri_a, face_a = _mesh(shape_a, size, place_a)
    tri_b, face_b = _mesh(shape_b, size, place_b)
    if not len(tri_a) and not len(tri_b):
        return ""
    # A's colours: each triangle's centroid takes the distance of the nearest deviation sample
    dev = p.deviation_ab
    top = max(dev.max, p.deviation_tolerance if dev.max > p.deviation_tolerance else 0.0)
    norm = Normalize(0.0, top if top > 0 else 1.0)
    cmap = plt.get_cmap("viridis")
    if dev.cloud is not None and len(dev.cloud[0]) and len(tri_a):
        cp, cd = dev.cloud
        _, k = cKDTree(cp).query(tri_a.mean(axis=1))
        col_a = cmap(norm(cd[k]))[:, :3]
    else:
        col_a = np.tile(GREY, (len(tri_a), 1))
    kind_a, kind_b = _kinds(p)
    col_a = col_a * _shade(tri_a)[:, None] if len(tri_a) else col_a
    col_b = np.array([KINDS.get(kind_b.get(int(j), ""), GREY) for j in face_b]).reshape(-1, 3)
    col_b = col_b * _shade(tri_b)[:, None] if len(tri_b) else col_b
    outlines = _outlines(shape_a, kind_a, size, place_a)

    pts = np.concatenate([x.reshape(-1, 3) for x in (tri_a, tri_b) if len(x)])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre, span = 0.5 * (lo + hi), np.maximum(hi - lo, 1e-3 * float(np.max(hi - lo)) or 1.0)
    worst = np.array(dev.where if dev.max >= p.deviation_ba.max else p.deviation_ba.where, float)

    fig = plt.figure(figsize=(WIDTH_PX / DPI, HEIGHT_PX / DPI), dpi=DPI)
    try:
        grid = fig.add_gridspec(2, 4, width_ratios=[1, 1, 1, 0.06], left=0.01, right=0.93, top=0.93, bottom=0.03,
                                wspace=0.02, hspace=0.08)
        for row, (tri, col, label) in enumerate(((tri_a, col_a, "A: distance to B"), (tri_b, col_b, "B: face findings"))):
            for c, (name, elev, azim) in enumerate(VIEWS):
                ax = fig.add_subplot(grid[row, c], projection="3d")
                ax.set_axis_off()
                if len(tri):
                    ax.add_collection3d(Poly3DCollection(tri, facecolors=col, edgecolors="none"))
                if row == 0:  # A's faces with a finding, outlined in its colour
                    for kind, lines in outlines.items():
                        ax.add_collection3d(Line3DCollection(lines, colors=[KINDS[kind]], linewidths=1.6))
                for i in range(3):
                    getattr(ax, f"set_{'xyz'[i]}lim")(centre[i] - 0.5 * span[i], centre[i] + 0.5 * span[i])
                ax.set_box_aspect(tuple(span))  # to scale: a plate looks like a plate
                ax.view_init(elev=elev, azim=azim)
                if np.all(np.isfinite(worst)) and p.hausdorff > 0:
                    ax.scatter(*worst, marker="*", s=160, c="red", edgecolors="black", linewidths=0.6, depthshade=False)
                ax.set_title(f"{label} — {name}" if c == 0 else name, fontsize=9)
        cax = fig.add_subplot(grid[0, 3])
        bar = fig.colorbar(ScalarMappable(norm, cmap), cax=cax)
        bar.ax.tick_params(labelsize=7)
        bar.formatter.set_powerlimits((-2, 3))
        label = f"distance to B ({unit})"
        if 0.04 * norm.vmax <= p.deviation_tolerance <= norm.vmax:  # the tolerance marked where it can be read
            cax.axhline(p.deviation_tolerance, color="red", linewidth=1.5)
            label += "; red line: tolerance"
        elif p.deviation_tolerance > 0:
            label += f"; tolerance {p.deviation_tolerance:.2g}"
        bar.set_label(label, fontsize=8)
        legend = [Patch(color=KINDS[k], label=k) for k in KINDS if k in kind_a.values() or k in kind_b.values()]
        legend.append(Patch(color=GREY, label="matched within tolerance"))
        fig.legend(handles=legend, loc="lower right", fontsize=7, frameon=False, ncol=len(legend))
        fig.suptitle(f"{p.a} against {p.b}: max deviation {p.hausdorff:.3g} {unit} (red star), "
                     f"tolerance {p.deviation_tolerance:.3g} {unit}", fontsize=10)
        return png_base64(fig, DPI)
    finally:
        plt.close(fig)

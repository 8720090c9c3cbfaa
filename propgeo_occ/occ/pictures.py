"""Small shaded pictures of shapes for the reports (PNG, base64), from OCCT's tessellation
drawn by matplotlib (no display needed)."""

from __future__ import annotations

import math

import numpy as np

from ..io import png_base64

THUMB_PX = (200, 150)
MAX_THUMB_TRIANGLES = 20000


def thumbnail(shapes, size: float) -> str:
    """A small shaded picture of the shapes (PNG, base64) from a coarse tessellation."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from .mesh import tessellate

    tris = []
    for shape in shapes:
        v, t = tessellate(shape, 5e-3 * size)
        if len(t):
            tris.append(v[t])
    fig = plt.figure(figsize=(THUMB_PX[0] / 50, THUMB_PX[1] / 50), dpi=50)
    try:
        ax = fig.add_subplot(projection="3d")
        ax.set_axis_off()
        if tris:
            tri = np.concatenate(tris)
            if len(tri) > MAX_THUMB_TRIANGLES:
                tri = tri[:: math.ceil(len(tri) / MAX_THUMB_TRIANGLES)]
            n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
            shade = 0.35 + 0.65 * np.abs(n @ np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8]))
            ax.add_collection3d(Poly3DCollection(tri, facecolors=np.outer(shade, [0.35, 0.55, 0.8]), edgecolors="none"))
            lo, hi = tri.reshape(-1, 3).min(0), tri.reshape(-1, 3).max(0)
            c, r = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) or 1.0
            ax.set_xlim(c[0] - r, c[0] + r)
            ax.set_ylim(c[1] - r, c[1] + r)
            ax.set_zlim(c[2] - r, c[2] + r)
        return png_base64(fig, 50, transparent=False)
    finally:
        plt.close(fig)

"""Overlaps between the solids of one assembly or compound: boxes first (OCCT's optimal boxes,
enlarged by the bodies' tolerances), then OCCT's Boolean common of the pairs whose boxes meet,
then our RIM on the common solid (its faces converted like any other). A pair whose common is
empty, or thinner than the files' tolerance, does not overlap: solids that touch share a face."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import PropgeoError


@dataclass(frozen=True, slots=True)
class Overlap:
    """Two bodies (indices into the shapes given) that share ``volume`` (in the report's unit,
    ± ``error``); ``props``: the common solid's properties at unit density (report unit; None
    where only OCCT could integrate it); ``how``: 'RIM on OCCT's common' or 'OCCT on its common'."""

    a: int
    b: int
    volume: float
    error: float
    how: str
    props: object = None


def _box(shape, gap: float) -> np.ndarray:
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib

    box = Bnd_Box()
    BRepBndLib.AddOptimal_s(shape, box, False, False)
    if box.IsVoid():
        return np.full((2, 3), np.nan)
    lo, hi = box.CornerMin(), box.CornerMax()
    return np.array([[lo.X() - gap, lo.Y() - gap, lo.Z() - gap], [hi.X() + gap, hi.Y() + gap, hi.Z() + gap]])


def _common(a, b):
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Common

    try:
        op = BRepAlgoAPI_Common(a, b)
        if op.IsDone():
            return op.Shape()
    except Exception:  # noqa: BLE001 - OCCT's Boolean raised: the pair is named undetermined
        pass
    return None


def overlaps(shapes: list, *, f: float = 1.0, tolerance: float = 1e-7, groups: list | None = None) -> list[Overlap]:
    """Every overlapping pair of ``shapes`` (OCCT shapes in mm, placed), with the shared volume in
    the unit ``f`` (units per mm) gives; ``tolerance``: mm, a common thinner than this (a shared
    face, a touching edge) is no overlap; ``groups``: a key per shape, only pairs of one key are
    tried (None: every pair)."""
    from OCP.GProp import GProp_GProps
    from OCP.BRepGProp import BRepGProp

    from ..properties import combined, mass_properties, scaled
    from .shapes import solids_of

    boxes = np.array([_box(s, tolerance) for s in shapes]).reshape(-1, 2, 3)
    n = len(shapes)
    if n < 2:
        return []
    lo, hi = boxes[:, 0], boxes[:, 1]
    meet = np.all((lo[:, None, :] <= hi[None, :, :]) & (lo[None, :, :] <= hi[:, None, :]), axis=2)
    if groups is not None:
        g = np.array([hash(x) for x in groups])
        meet &= g[:, None] == g[None, :]
    out = []
    for i, j in zip(*np.nonzero(np.triu(meet, 1))):
        common = _common(shapes[i], shapes[j])
        if common is None:
            out.append(Overlap(int(i), int(j), float("nan"), float("nan"), "undetermined: OCCT's Boolean common failed"))
            continue
        g = GProp_GProps()
        BRepGProp.VolumeProperties_s(common, g)
        occt = g.Mass()
        size = float(np.linalg.norm(boxes[i, 1] - boxes[i, 0]))
        if abs(occt) <= tolerance * size * size:  # touching: a shared face or edge has no volume
            continue
        try:
            props = scaled(combined([mass_properties(s) for s in solids_of(common)]), f)
            volume, error, how = props.volume, props.error.volume, "RIM on OCCT's common"
        except PropgeoError:  # OCCT's adaptive rule, with the relative error it reports reaching
            g = GProp_GProps()
            reached = BRepGProp.VolumeProperties_s(common, g, 1e-9, True)
            volume, error, how, props = g.Mass() * f**3, abs(g.Mass() * reached) * f**3, "OCCT on its common", None
        out.append(Overlap(int(i), int(j), float(volume), float(error), how, props))
    return out

"""OCCT's mass properties (``BRepGProp``) in our result type, at OCCT's default settings (what
build123d's ``.volume`` and cadquery's ``.Volume()`` return) and in adaptive mode."""

from __future__ import annotations

import math

import numpy as np

from ..properties.mass import MassErrors, MassProperties, _frozen, principal_frame
from .bounds import shape_diagonal



def run_gprops(shape, eps: float | None):
    """The raw BRepGProp volume and surface calls (what a user of OCCT pays for)."""
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    vol, surf = GProp_GProps(), GProp_GProps()
    if eps is None:
        BRepGProp.VolumeProperties_s(shape, vol)
        BRepGProp.SurfaceProperties_s(shape, surf)
        return vol, surf, math.nan, math.nan
    ev = BRepGProp.VolumeProperties_s(shape, vol, eps)
    es = BRepGProp.SurfaceProperties_s(shape, surf, eps)
    return vol, surf, ev, es


def _matrix(m) -> np.ndarray:
    return np.array([[m.Value(i, j) for j in (1, 2, 3)] for i in (1, 2, 3)])


def occ_mass_properties(shape, *, eps: float | None = None, density: float = 1.0) -> MassProperties:
    """``BRepGProp`` volume and surface properties of ``shape`` (a ``TopoDS_Shape`` or a
    build123d/cadquery object).

    ``eps=None`` is OCCT's default, non-adaptive rule: it reports no error estimate (the error
    fields are NaN: not estimated). With ``eps`` (< 1e-3) the adaptive rule runs and OCCT returns
    the relative error it reached on volume and area; centroid and inertia errors are that
    relative error times the box diagonal and the largest inertia entry (OCCT estimates no more).
    """
    shape = getattr(shape, "wrapped", shape)
    vol, surf, ev, es = run_gprops(shape, eps)
    v = vol.Mass()
    c = vol.CentreOfMass()
    centroid = np.array([c.X(), c.Y(), c.Z()])
    inertia = density * _matrix(vol.MatrixOfInertia())
    shift = density * v * (centroid @ centroid * np.eye(3) - np.outer(centroid, centroid))
    vals, axes = principal_frame(inertia)
    size = shape_diagonal(shape, 0.0)
    imax = float(np.abs(inertia).max())
    errors = MassErrors(
        volume=abs(ev * v), area=abs(es * surf.Mass()), mass=abs(ev * v * density),
        centroid=_frozen(np.full(3, ev * size)), inertia=_frozen(np.full((3, 3), ev * imax)),
        principal_moments=_frozen(np.full(3, ev * imax)),
    )
    return MassProperties(
        volume=v, area=surf.Mass(), mass=density * v, centroid=_frozen(centroid),
        inertia=_frozen(inertia), inertia_origin=_frozen(inertia + shift),
        principal_moments=_frozen(vals), principal_axes=_frozen(axes),
        radii_of_gyration=_frozen(np.sqrt(np.maximum(vals, 0) / (density * v))) if v > 0 else _frozen(np.full(3, math.nan)),
        density=density, error=errors,
    )


def occt_apex(shape) -> np.ndarray:
    """The point OCCT's ``BRepGProp`` takes a shape's volume integrals about: the mean of its
    vertices as its explorer meets them (shared vertices counted each time: OCCT's
    ``roughBaryCenter``). A shape whose faces do not close gets a volume that depends on it."""
    from OCP.BRep import BRep_Tool
    from OCP.TopAbs import TopAbs_VERTEX
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    total, n = np.zeros(3), 0
    exp = TopExp_Explorer(shape, TopAbs_VERTEX)
    while exp.More():
        p = BRep_Tool.Pnt_s(TopoDS.Vertex_s(exp.Current()))
        total += (p.X(), p.Y(), p.Z())
        n += 1
        exp.Next()
    return total / n if n else total

"""The kernel-side twins of a section's solid: built by build123d and, independently, by
cadquery, from the same exact segments (lines and three-point circular arcs)."""

from __future__ import annotations

import math

from ..sections import Loop, Section


def _operation_args(operation: tuple):
    kind = operation[0]
    if kind not in ("extrude", "revolve"):
        raise ValueError(f"unknown operation {kind!r}")
    return operation


def build123d_solid(section: Section, operation: tuple):
    """``operation``: ``("extrude", length)`` or ``("revolve", point, direction, angle_deg)``.
    Returns a build123d ``Solid`` (or ``Compound`` of solids for a section of several regions)."""
    from build123d import Axis, Compound, Edge, Face, Wire, extrude, revolve

    def wire(loop: Loop):
        edges = []
        for s in loop.segments:
            a, b = (*s.start, 0.0), (*s.end, 0.0)
            if s.is_arc:
                edges.append(Edge.make_three_point_arc(a, (*s.point_at(0.5), 0.0), b))
            else:
                edges.append(Edge.make_line(a, b))
        return Wire(edges)

    solids = []
    for outer, holes in section.regions():
        face = Face(wire(outer), [wire(h) for h in holes])
        if operation[0] == "extrude":
            solids.append(extrude(face, operation[1]))
        else:
            _, p, d, angle = _operation_args(operation)
            solids.append(revolve(face, Axis((p[0], p[1], 0.0), (d[0], d[1], 0.0)), angle))
    return solids[0] if len(solids) == 1 else Compound(solids)


def cadquery_solid(section: Section, operation: tuple):
    """The same solid through cadquery's Workplane (wires sorted into outer and inner by cadquery)."""
    import cadquery as cq

    shapes = []
    for outer, holes in section.regions():
        wp = cq.Workplane("XY")
        for loop in (outer, *holes):
            s0 = loop.segments[0]
            wp = wp.moveTo(float(s0.start[0]), float(s0.start[1]))
            for s in loop.segments:
                end = (float(s.end[0]), float(s.end[1]))
                if s.is_arc:
                    mid = s.point_at(0.5)
                    wp = wp.threePointArc((float(mid[0]), float(mid[1])), end)
                else:
                    wp = wp.lineTo(*end)
            wp = wp.close()
        if operation[0] == "extrude":
            shapes.append(wp.extrude(operation[1]).val())
        else:
            _, p, d, angle = _operation_args(operation)
            n = math.hypot(*d)
            start = (float(p[0]), float(p[1]))
            end = (float(p[0] + d[0] / n), float(p[1] + d[1] / n))
            shapes.append(wp.revolve(angle, start, end).val())
    return shapes[0] if len(shapes) == 1 else cq.Compound.makeCompound(shapes)


def wrapped(shape):
    """The ``TopoDS_Shape`` behind a build123d or cadquery object (or the shape itself)."""
    return shape.wrapped if hasattr(shape, "wrapped") else shape

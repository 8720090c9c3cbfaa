"""Each validation property a file carries, next to our value and OCCT's for exactly what it is
attached to: a product's solid, an assembly occurrence, or a group of faces (a shape aspect),
whose area and area centroid are integrated over those faces alone. A property that cannot be
resolved says why instead of being compared with something else, and a product-level area that
equals a solid's area plus some face groups' (a writer counting them twice) is explained."""

from __future__ import annotations

import math
from itertools import combinations
from typing import TYPE_CHECKING

import numpy as np

from ..properties import MassProperties, surface_properties
from ..settings import TOL
from .reports import BodyReport, ValidationMatch, centroid_scale

if TYPE_CHECKING:
    from ..occ.step_read import Body
    from ..stepfile import FileProperty


def _value(p: MassProperties, kind: str):
    return tuple(float(c) for c in p.centroid) if kind == "centroid" else float(getattr(p, kind))


def _scale_value(kind, v, f):
    if kind == "centroid":
        return tuple(float(c) * f for c in v)
    return float(v) * {"volume": f**3, "area": f**2}[kind]


def _rel(kind, mine, file_value, scale: float) -> float:
    if kind == "centroid":
        return float(np.abs(np.asarray(mine, float) - np.asarray(file_value, float)).max()) / scale
    return abs(float(mine) - float(file_value)) / abs(float(file_value)) if file_value else math.inf


def _candidates(p: FileProperty, bodies, by_product, with_volume):
    target = p.target.split(":")[0].strip()
    if p.attached_to == "assembly occurrence":  # "occurrence (product)": that instance
        occurrence = target.split(" (")[0]
        cands = [x for x in bodies if x[1].mass is not None and occurrence in x[0].product.split("/")]
    else:
        cands = [x for x in by_product.get(target, []) if x[1].mass is not None]
    if not cands and len(with_volume) == 1:
        cands = with_volume
    return cands


def _group_tolerance(bodies) -> float:
    """How far a face's vertices may have moved in translation: 1e-5 of the largest body, or
    1.5 × the largest edge tolerance (ShapeFix moves vertices within it)."""
    from ..occ.bounds import shape_diagonal

    size = max((shape_diagonal(b.shape) for b, _ in bodies if b.faces), default=1.0)
    precision = max((f.tolerance for b, _ in bodies for f in b.faces), default=0.0)
    return max(1e-5 * size, 1.5 * precision)


def _face_group(p: FileProperty, bodies, f: float, eps: float, rim: bool, tol: float) -> ValidationMatch:
    """A property attached to a group of faces, compared with the RIM's and OCCT's values over
    those faces alone."""
    from ..occ.checks import occ_surface_properties
    from ..occ.face_groups import faces_compound, locate_faces

    file_value = _scale_value(p.kind, p.value, f)
    base = dict(kind=p.kind, file_value=file_value, attached_to=p.attached_to, target=p.target, entity=p.entity)
    assert p.aspect is not None
    group = locate_faces([b for b, _ in bodies], p.aspect.faces, tol)
    if isinstance(group, str):
        return ValidationMatch(note=f"face group not resolved: {group}", **base)
    body, rep = bodies[group.body]
    where = f"{len(group.faces)} of the {len(body.faces)} faces of {body.name}"
    if p.kind == "volume":
        if len(set(group.faces)) != len(body.faces) or rep.mass is None:
            return ValidationMatch(note=f"a volume attached to {where}, which bound no volume: not compared", **base)
        kw: dict = {}
        if rim:
            mine = _value(rep.mass, "volume")
            kw = {"rim": mine, "rim_rel_diff": _rel("volume", mine, file_value, 1.0)}
        if rep.occt_adaptive is not None:
            theirs = _value(rep.occt_adaptive, "volume")
            kw |= {"occt_adaptive": theirs, "occt_rel_diff": _rel("volume", theirs, file_value, 1.0)}
        return ValidationMatch(matched=where, **kw, **base)
    kw = {}
    if rim:
        sp = surface_properties(tuple(body.faces[k] for k in group.faces))
        mine = sp.area * f * f if p.kind == "area" else tuple(float(c) * f for c in sp.centroid)
        scale = max(float(np.linalg.norm(sp.centroid)), math.sqrt(sp.area)) * f
        kw = {"rim": mine, "rim_rel_diff": _rel(p.kind, mine, file_value, scale)}
    area, c = occ_surface_properties(faces_compound(group.shapes), eps)  # in the product's frame, as the file states it
    theirs = area * f * f if p.kind == "area" else tuple(float(x) * f for x in c)
    scale = max(float(np.linalg.norm(c)), math.sqrt(area)) * f
    kw |= {"occt_adaptive": theirs, "occt_rel_diff": _rel(p.kind, theirs, file_value, scale)}
    return ValidationMatch(matched=where, **kw, **base)


def match_validation(props, bodies: list[tuple[Body, BodyReport]], total, f: float, *, eps: float = TOL.occt_eps,
                     rim: bool = True) -> list[ValidationMatch]:
    """Each validation property next to our value and OCCT's for what it is attached to."""
    out = []
    by_product: dict[str, list] = {}
    for body, rep in bodies:
        by_product.setdefault(body.product.split("/")[-1].strip(), []).append((body, rep))
    with_volume = [x for x in bodies if x[1].mass is not None]
    tol = None
    for p in props:
        if p.aspect is not None and p.aspect.faces:
            tol = _group_tolerance(bodies) if tol is None else tol
            out.append(_face_group(p, bodies, f, eps, rim, tol))
            continue
        file_value = _scale_value(p.kind, p.value, f)
        if p.aspect is not None:  # an aspect with geometry we cannot turn into faces
            out.append(ValidationMatch(p.kind, file_value, p.attached_to, p.target, p.entity, p.note))
            continue
        cands = _candidates(p, bodies, by_product, with_volume)
        ours = occ = matched = None
        if cands:
            matched, ours, occ = cands[0][1].name, cands[0][1].mass, cands[0][1].occt_adaptive
        elif total is not None and p.attached_to in ("product", "shape aspect"):
            matched, ours = "file total", total
        kw: dict = {}
        if ours is not None and ours is not occ:  # RIM's value (with --engine occt there is none)
            mine = _value(ours, p.kind)
            kw = {"rim": mine, "rim_rel_diff": _rel(p.kind, mine, file_value, centroid_scale(ours))}
        if occ is not None:
            theirs = _value(occ, p.kind)
            kw |= {"occt_adaptive": theirs, "occt_rel_diff": _rel(p.kind, theirs, file_value, centroid_scale(occ))}
        out.append(ValidationMatch(p.kind, file_value, p.attached_to, p.target, p.entity, p.note, matched, **kw))
    return _explain_sums(out)


def _explain_sums(rows: list[ValidationMatch]) -> list[ValidationMatch]:
    """A body-level area that misses our value but equals it plus the areas of some face groups
    of the same product (a writer that counted those faces twice) gets that explanation."""
    groups = [(r, float(r.rim)) for r in rows if r.attached_to == "face group" and r.kind == "area"
              and isinstance(r.rim, float)]
    out = []
    for r in rows:
        if (r.kind == "area" and r.attached_to != "face group" and r.rim_rel_diff is not None
                and r.rim_rel_diff > TOL.file_values and groups and isinstance(r.rim, float)
                and isinstance(r.file_value, float)):
            body, file_area = r.rim, r.file_value
            mine = [g for g in groups if g[0].target.split(":")[0] == r.target.split(":")[0]] or groups
            for n in range(1, min(len(mine), 4) + 1):
                hit = next((c for c in combinations(mine, n)
                            if abs(body + sum(a for _, a in c) - file_area) <= TOL.file_values * abs(file_area)), None)
                if hit:
                    names = ", ".join(g.target.split(": ", 1)[-1] for g, _ in hit)
                    r = _with_note(r, f"equals this solid's area plus that of {names} (the writer counted "
                                      "those faces twice): explained, not a translation error", explained=True)
                    break
        out.append(r)
    return out


def _with_note(r: ValidationMatch, note: str, *, explained: bool) -> ValidationMatch:
    import dataclasses

    return dataclasses.replace(r, note="; ".join(n for n in (r.note, note) if n), explained=explained)

"""Each validation property a file carries, next to our value and OCCT's for exactly what it is
attached to, and its verdict.

Properties and the model meet on entity ids: a property names a product definition, an
assembly usage or a shape aspect's items (:mod:`propgeo_occ.stepfile.validation`); every body
OCCT reads carries its solid's or shell's entity, its faces' entities and its assembly usages
(:mod:`propgeo_occ.occ.step_read`). What each property is compared with:

========================== ==================================================================
attached to                compared with
========================== ==================================================================
product (part)             its bodies: volume of its solids, area of all its bodies (solids
                           and surface bodies), centroid of its solids (of its surfaces if it
                           has none), box of all; in the product's own frame
product (assembly)         the same over every body below it, in the assembly's frame; its
                           children count (OCCT's components), its notional solids centroid
assembly occurrence        the instance's bodies, in its parent's frame
solid item                 that solid
surface model              that surface body: area and area centroid
face group                 those faces alone: area and area centroid (a volume is not compared)
free curves, free points   not compared: OCCT reads no body for them (said so)
========================== ==================================================================

'independent' measures are the surfaces that are not solids' (area, centroid). A value that
cannot be compared says why. Families we do not compute (pmi, tessellated, attribute ...) are
reported as read, not judged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from itertools import combinations
from typing import TYPE_CHECKING

import numpy as np

from ..properties import surface_properties
from ..settings import TOL
from .reports import BodyReport, ValidationMatch, ValueVerdict

if TYPE_CHECKING:
    from ..occ.load import StepModel
    from ..occ.step_read import Body
    from ..stepfile import FileProperty

NOTIONAL_POINT = np.array([10.0, 10.0, 10.0])  # CAx-IF's notional solid: a point placed by each child
POINTS = ("centroid", "independent surface centroid", "notional solids centroid", "independent curve centroid",
          "independent points centroid")


@dataclass(frozen=True)
class _Instance:
    body: "Body"
    rep: BodyReport
    root: int | None
    path: tuple  # NAUO per level (None: unresolved or OCCT's own level)
    pds: tuple  # product definition per level: the root's, then each usage's child's
    owner: int | None  # the product definition the body's own geometry belongs to

    def level_of(self, pd: int | None) -> int | None:
        if pd is None:
            return None
        for k, x in enumerate(self.pds):
            if x == pd:
                return k
        return len(self.pds) - 1 if self.owner == pd else None


def _instances(model: "StepModel", rows) -> list[_Instance]:
    from ..stepfile.structure import Structure

    st = Structure(model.part21) if model.part21 is not None else None
    out = []
    for body, rep in rows:
        if st is None:
            out.append(_Instance(body, rep, None, (), (None,), None))
            continue
        root, path = st.occurrence_path(body.occurrence_names, body.occurrences, body.occurrence_ordinals)
        pds = [root]
        for n in path:
            pds.append(st.nauos[n][1] if n is not None else pds[-1] if pds[-1] is not None else None)
        owner = st.item_owner(body.entity) if body.entity is not None else pds[-1]
        out.append(_Instance(body, rep, root, path, tuple(pds), owner))
    return out


def _first_group(pairs):
    """The instances of the first occurrence of a target (pairs of (instance, level)): all
    that share the first one's usage path down to that level."""
    if not pairs:
        return []
    inst0, k0 = pairs[0]
    key = inst0.path[:k0]
    return [(i, k) for i, k in pairs if i.path[:k] == key and k == k0]


def _to_frame(frame_mm: np.ndarray, f: float):
    """x (report units, model frame) → the frame of a product placed at ``frame_mm``."""
    r, t = frame_mm[:3, :3], frame_mm[:3, 3] * f

    def to(x):
        return r.T @ (np.asarray(x, float) - t)

    return to, r


@dataclass
class _Totals:
    """The values of a set of bodies in one frame (report units); None where nothing counts."""

    volume: float | None = None
    area: float | None = None
    centroid: np.ndarray | None = None
    surface_area: float | None = None
    surface_centroid: np.ndarray | None = None
    n_solids: int = 0
    n_surfaces: int = 0
    size: float = 0.0


def _totals(group, f: float, which: str) -> _Totals:
    """Sum over a group's bodies, by ``which`` engine ("rim" or "occt")."""
    vols, vcs, areas, sareas, scs = [], [], [], [], []
    size = 0.0
    for inst, k in group:
        to, _ = _to_frame(inst.body.frames[k] if k < len(inst.body.frames) else np.eye(4), f)
        rep = inst.rep
        size = max(size, rep.size)
        if rep.kind.has_volume and (rep.rim if which == "rim" else rep.occt_best) is not None:
            m = rep.rim if which == "rim" else rep.occt_best
            v = abs(m.volume)
            vols.append(v)
            vcs.append(v * to(m.centroid))
            areas.append(m.area)
        elif not rep.kind.has_volume:
            if which == "rim" and rep.rim_surface is not None:
                a, c = rep.rim_surface.area, rep.rim_surface.centroid
            elif which == "occt" and rep.occt_surface is not None:
                a, c = rep.occt_surface[0], np.array(rep.occt_surface[1])
            else:
                continue
            sareas.append(a)
            scs.append(a * to(c))
            areas.append(a)
    t = _Totals(n_solids=len(vols), n_surfaces=len(sareas), size=size)
    if vols:
        t.volume = math.fsum(vols)
        t.centroid = np.sum(vcs, axis=0) / t.volume
    if areas:
        t.area = math.fsum(areas)
    if sareas:
        t.surface_area = math.fsum(sareas)
        t.surface_centroid = np.sum(scs, axis=0) / t.surface_area
    if t.centroid is None and t.surface_centroid is not None:
        t.centroid = t.surface_centroid
    return t


def _value_of(t: _Totals, kind: str):
    return {"volume": t.volume, "area": t.area, "centroid": t.centroid, "independent surface area": t.surface_area,
            "independent surface centroid": t.surface_centroid}.get(kind)


def _rel(kind: str, mine, file_value, size: float) -> float:
    if kind in POINTS:
        return float(np.abs(np.asarray(mine, float) - np.asarray(file_value, float)).max()) / max(size, 1e-300)
    if kind == "bounding box":
        d = np.abs(np.asarray(mine, float) - np.asarray(file_value, float)).max()
        return float(d) / max(size, 1e-300)
    if isinstance(file_value, int):
        return 0.0 if int(mine) == file_value else math.inf
    return abs(float(mine) - float(file_value)) / abs(float(file_value)) if file_value else math.inf


KNOWN = ("volume", "area", "independent surface area", "independent curve length", "bounding box",
         "number of children", "number of independent points") + POINTS


def _scaled(kind: str, v, f: float):
    if v is None or kind not in KNOWN:
        return v  # reported values stay as written
    if kind in ("number of children", "number of independent points"):
        return v
    if kind == "bounding box":
        return tuple(tuple(float(c) * f for c in corner) for corner in v)
    if kind in POINTS:
        return tuple(float(c) * f for c in v)
    dim = {"volume": 3, "area": 2, "independent surface area": 2, "independent curve length": 1}.get(kind, 0)
    return float(v) * f**dim


def _plain(v):
    if v is None:
        return None
    if isinstance(v, np.ndarray):
        return tuple(float(x) for x in v)
    return v


def _base(p: "FileProperty", f: float) -> dict:
    return dict(kind=p.kind, file_value=_scaled(p.kind, p.value, f), attached_to=p.attached_to, target=p.target,
                entity=p.entity, note=p.note)


def _verdict(m: ValidationMatch) -> ValidationMatch:
    if m.verdict is not None:
        return m
    d = m.rim_rel_diff if m.rim_rel_diff is not None else m.occt_rel_diff  # OCCT's where ours was not run
    if d is None:
        return replace(m, verdict=ValueVerdict.NOT_MATCHED)
    if d <= TOL.file_values:
        return replace(m, verdict=ValueVerdict.AGREES)
    return replace(m, verdict=ValueVerdict.EXPLAINED if m.explained else ValueVerdict.DIFFERS)


def _compare(p, base, mine, theirs, size, matched, note="") -> ValidationMatch:
    kw: dict = {}
    fv = base["file_value"]
    if mine is not None:
        kw = {"rim": _plain(mine), "rim_rel_diff": _rel(p.kind, _plain(mine), fv, size)}
    if theirs is not None:
        kw |= {"occt_adaptive": _plain(theirs), "occt_rel_diff": _rel(p.kind, _plain(theirs), fv, size)}
    b = dict(base)
    if note:
        b["note"] = "; ".join(n for n in (b["note"], note) if n)
    return ValidationMatch(matched=matched, **kw, **b)


def _not_compared(base, why: str, matched=None) -> ValidationMatch:
    b = dict(base)
    b["note"] = "; ".join(n for n in (b["note"], why) if n)
    return ValidationMatch(matched=matched, verdict=ValueVerdict.NOT_COMPARED, **b)


def _group_box(group, f: float):
    """The tight box of a group's bodies in the target's frame (report units)."""
    from ..brep import Solid
    from ..properties.bounds import tight_box

    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for inst, k in group:
        frame = inst.body.frames[k] if k < len(inst.body.frames) else np.eye(4)
        if not inst.body.faces:
            continue
        inv = np.linalg.inv(frame)
        solid = Solid(inst.body.faces, inst.body.name).transformed(inv[:3, :3] * f, inv[:3, 3] * f)
        b = tight_box(solid)
        lo, hi = np.minimum(lo, b[0]), np.maximum(hi, b[1])
    return (tuple(lo), tuple(hi)) if np.all(np.isfinite(lo)) else None


def _describe(group) -> str:
    names = [i.body.name for i, _ in group]
    return names[0] if len(names) == 1 else f"{len(names)} bodies ({names[0]} …)"


def _product_match(p, base, group, f: float, model, st) -> ValidationMatch:
    if not group:
        return _not_compared(base, "no body of this product was read")
    kind = p.kind
    rim, occ = _totals(group, f, "rim"), _totals(group, f, "occt")
    size = rim.size or occ.size
    matched = _describe(group)
    if kind == "number of children":
        inst, k = group[0]
        names = inst.body.occurrence_names[:k + 1]
        read = (model.children or {}).get(names)
        n_file = len(st.children(inst.pds[k])) if st is not None and inst.pds[k] is not None else None
        if read is None:
            return _not_compared(base, "OCCT read no assembly here", matched)
        note = f"the file holds {n_file} assembly usages under it" if n_file is not None and n_file != read else ""
        return _compare(p, base, read, None, 1.0, f"{read} components read by OCCT", note)
    if kind == "notional solids centroid":
        inst, k = group[0]
        frame = inst.body.frames[k]
        to, _ = _to_frame(frame, 1.0)
        seen, pts = set(), []
        for i, kk in group:
            if kk + 1 < len(i.body.frames) and len(i.path) > kk:
                key = i.path[:kk + 1]
                if key in seen:
                    continue
                seen.add(key)
                child = np.linalg.inv(frame) @ i.body.frames[kk + 1]
                pts.append(child[:3, :3] @ NOTIONAL_POINT + child[:3, 3])
        if not pts:
            return _not_compared(base, "no child of this assembly was read", matched)
        mine = np.mean(pts, axis=0) * f
        return _compare(p, base, mine, None, size, f"{len(pts)} children's placements",
                        "CAx-IF's notional solid: the point (10, 10, 10) placed by each child, averaged")
    if kind == "bounding box":
        box = _group_box(group, f)
        if box is None:
            return _not_compared(base, "no face to bound", matched)
        m = _compare(p, base, box, None, size, matched, "our tight box of the exact geometry")
        lo, hi = np.asarray(box[0]), np.asarray(box[1])
        flo, fhi = np.asarray(base["file_value"][0]), np.asarray(base["file_value"][1])
        slack = TOL.file_values * size
        inside = bool(np.all(flo >= lo - slack) and np.all(fhi <= hi + slack))
        limit = TOL.file_box if inside else TOL.file_values
        verdict = ValueVerdict.AGREES if m.rim_rel_diff is not None and m.rim_rel_diff <= limit else ValueVerdict.DIFFERS
        why = ("the file's box lies inside ours, short of it by what a box from edges or a tessellation misses"
               if inside else "the file's box reaches outside the geometry")
        return replace(m, verdict=verdict, note="; ".join(n for n in (m.note, why) if n))
    n_solids, n_surfaces = max(rim.n_solids, occ.n_solids), max(rim.n_surfaces, occ.n_surfaces)
    if kind == "volume" and n_solids == 0:
        return _not_compared(base, "the product holds no solid (a volume of surfaces is not compared)", matched)
    if kind in ("independent surface area", "independent surface centroid") and n_surfaces == 0:
        return _not_compared(base, "the product holds no surface body, only solids", matched)
    if kind in ("independent curve length", "independent curve centroid", "number of independent points",
                "independent points centroid"):
        return _not_compared(base, "free curves and points are not read as bodies (OCCT reads no body for them)")
    mine, theirs = _value_of(rim, kind), _value_of(occ, kind)
    note = ""
    if kind == "area" and n_surfaces and n_solids:
        note = f"the solids' area plus that of {n_surfaces} surface bodies"
    return _compare(p, base, mine, theirs, size, matched, note)


def match_validation(model: "StepModel", rows: list[tuple["Body", BodyReport]], f: float, *,
                     eps: float = TOL.occt_eps, rim: bool = True) -> list[ValidationMatch]:
    """Each validation property next to our value and OCCT's for what it is attached to (see
    the module docstring); ``f``: report units per mm."""
    from ..stepfile.structure import Structure

    st = Structure(model.part21) if model.part21 is not None else None
    insts = _instances(model, rows)
    out = []
    tol = None
    for p in model.validation:
        base = _base(p, f)
        if not p.judged:
            out.append(ValidationMatch(verdict=ValueVerdict.REPORTED, **base))
            continue
        if p.value is None:
            out.append(_not_compared(base, ""))
            continue
        if p.attached_to == "product" and p.pd is not None:
            pairs = [(i, i.level_of(p.pd)) for i in insts if i.level_of(p.pd) is not None]
            out.append(_product_match(p, base, _first_group(pairs), f, model, st))
        elif p.attached_to == "assembly occurrence" and p.nauo is not None:
            pairs = [(i, i.path.index(p.nauo)) for i in insts if p.nauo in i.path]  # the parent's level
            out.append(_product_match(p, base, _first_group(pairs), f, model, st))
        elif p.attached_to in ("solid item", "surface model"):
            wanted = set(p.items.solids)
            if st is not None:
                for sm in p.items.surface_models:
                    wanted |= set(st.surface_model_shells(sm)) | {sm}
            pairs = [(i, i.level_of(i.owner) if i.owner is not None else len(i.pds) - 1) for i in insts
                     if i.body.entity in wanted]
            if not pairs:
                out.append(_not_compared(base, "no body OCCT read is that item (its entities are not among the "
                                               "bodies')"))
                continue
            out.append(_product_match(p, base, _first_group(pairs), f, model, st))
        elif p.attached_to == "face group":
            tol = _group_tolerance(rows) if tol is None else tol
            out.append(_face_group(p, base, insts, rows, f, eps, rim, tol))
        elif p.attached_to in ("free curves", "free points"):
            out.append(_not_compared(base, f"{p.attached_to} are not read as bodies (OCCT reads no body for them)"))
        else:
            out.append(_not_compared(base, f"attached to {p.attached_to} {p.target!r}, which no body stands for"))
    return [_verdict(m) for m in _explain_sums(out)]


def _group_tolerance(rows) -> float:
    """How far a face's vertices may have moved in translation: 1e-5 of the largest body, or
    1.5 × the largest edge tolerance (ShapeFix moves vertices within it)."""
    from ..occ.bounds import shape_diagonal

    size = max((shape_diagonal(b.shape) for b, _ in rows if b.faces), default=1.0)
    precision = max((fc.tolerance for b, _ in rows for fc in b.faces), default=0.0)
    return max(1e-5 * size, 1.5 * precision)


def _face_group(p, base, insts, rows, f: float, eps: float, rim: bool, tol: float) -> ValidationMatch:
    """A property attached to a group of faces, compared with the RIM's and OCCT's values over
    those faces alone, in its product's frame: found by entity ids, or, where the file's
    entities could not be followed, by surface kind and vertices."""
    from ..occ.checks import occ_surface_properties
    from ..occ.face_groups import faces_compound, locate_faces

    wanted = set(p.items.faces)
    hit = None
    for inst in insts:
        idx = [k for k, e in enumerate(inst.body.face_entities) if e in wanted]
        if idx and len(idx) == len(wanted):
            hit = (inst, idx)
            break
    if hit is None:  # by geometry (surface family and vertex points)
        assert p.aspect is not None
        group = locate_faces([b for b, _ in rows], p.aspect.faces, tol)
        if isinstance(group, str):
            return _not_compared(base, f"face group not resolved: {group}")
        inst = next(i for i in insts if i.body is rows[group.body][0])
        hit = (inst, list(group.faces))
    inst, idx = hit
    body = inst.body
    k = inst.level_of(inst.owner) if inst.owner is not None else len(inst.pds) - 1
    to, _ = _to_frame(body.frames[k] if k is not None and k < len(body.frames) else np.eye(4), f)
    where = f"{len(idx)} of the {len(body.faces)} faces of {body.name}"
    if p.kind == "volume":
        if len(set(idx)) != len(body.faces) or inst.rep.mass is None:
            return _not_compared(base, f"a volume attached to {where}, which bound no volume", where)
        occt = inst.rep.occt_best
        return _compare(p, base, abs(inst.rep.mass.volume), abs(occt.volume) if occt is not None else None, 1.0, where)
    if p.kind not in ("area", "centroid"):
        return _not_compared(base, f"a {p.kind} of a face group is not compared", where)
    mine = None
    sp = None
    if rim:
        sp = surface_properties(tuple(body.faces[j] for j in idx))
        mine = sp.area * f * f if p.kind == "area" else to(sp.centroid * f)
    shapes = _face_shapes(body, idx)
    area, c = occ_surface_properties(faces_compound(shapes), eps)
    theirs = area * f * f if p.kind == "area" else to(np.array(c) * f)
    size = (math.sqrt(sp.area) if sp is not None else math.sqrt(area)) * f
    return _compare(p, base, mine, theirs, size, where)


def _face_shapes(body, idx):
    from ..occ.step_read import _faces

    faces = _faces(body.shape)
    return [faces[j] for j in idx]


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
                    r = replace(r, note="; ".join(n for n in (r.note, f"equals this solid's area plus that of {names} "
                                                  "(the writer counted those faces twice): explained, not a "
                                                  "translation error") if n), explained=True)
                    break
        out.append(r)
    return out

"""Mass of a file's bodies and of every node of its assembly: each body with its material's
density (the file's, or the user's map), each assembly node (the root, each sub-assembly and
part occurrence) the sum of the bodies under it as placed, with estimates carried through the sum;
the inertia about each node's centre of mass and about the file's origin, and the file's total
about any point and axes the user gives; overlaps between solids found and, if asked, taken out
of the totals."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import PropgeoError
from ..properties import MassProperties, combined
from ..properties.frames import FrameInertia, inertia_about, with_density
from ..properties.mass import _frozen, principal_frame
from .materials import MASS_KG, Material, MaterialMap, assign
from ..text import indexed
from .serial import massive_dict

if TYPE_CHECKING:
    from ..occ.load import StepModel

# auto: the solids of one product (a multi-body part, a compound) are checked for overlaps, an
# assembly's parts against each other only when asked (report, subtract): parts that touch are the
# norm there, and each touching pair costs OCCT a Boolean common (0.1-0.3 s)
OVERLAPS = ("auto", "report", "subtract", "off")


@dataclass(frozen=True, slots=True)
class BodyMass:
    """A body's material and its mass properties with it (None: no density known)."""

    material: Material | None
    props: MassProperties | None

    def to_dict(self) -> dict:
        out: dict = {"material": self.material.to_dict() if self.material else None}
        if self.props is not None:
            out["mass"] = self.props.mass
            out["centre_of_mass"] = self.props.centroid.tolist()
            out["mass_properties"] = massive_dict(self.props)
        return out


@dataclass(frozen=True, slots=True)
class AssemblyNode:
    """One node of the assembly tree: ``path`` its occurrence names from the root (the label
    reads them joined by '/'), ``depth`` 0 for the root; ``props`` the sum over the bodies under it
    that have a density (None: none has); ``missing``: the bodies under it without one (then its
    mass is incomplete and says so)."""

    label: str
    depth: int
    bodies: int
    props: MassProperties | None
    missing: tuple[str, ...] = ()

    @property
    def complete(self) -> bool:
        return not self.missing

    def to_dict(self, total: float | None) -> dict:
        p = self.props
        return {"node": self.label, "depth": self.depth, "bodies": self.bodies, "complete": self.complete,
                "missing_density": list(self.missing),
                "mass": p.mass if p else None, "share_of_total_mass": (p.mass / total) if p and total else None,
                "centre_of_mass": p.centroid.tolist() if p else None,
                "inertia_about_centre_of_mass": p.inertia.tolist() if p else None,
                "inertia_about_origin": p.inertia_origin.tolist() if p else None,
                "mass_properties": massive_dict(p) if p else None}


@dataclass(frozen=True, slots=True)
class OverlapReport:
    a: str
    b: str
    volume: float
    error: float
    mass: float | None  # the overlap's mass counted twice in the sum: at the second body's density
    how: str

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True, slots=True)
class MassReport:
    """Everything about mass in one file: units, per body, the assembly's nodes (root first), the
    overlaps and whether they were taken out, and the total about the user's frame."""

    mass_unit: str
    length_unit: str
    bodies: tuple[BodyMass, ...]
    nodes: tuple[AssemblyNode, ...]
    overlaps: tuple[OverlapReport, ...] = ()
    overlaps_subtracted: bool = False
    about: FrameInertia | None = None

    @property
    def total(self) -> AssemblyNode | None:
        return self.nodes[0] if self.nodes else None

    def to_dict(self) -> dict:
        total = self.total.props.mass if self.total and self.total.props else None
        return {"mass_unit": self.mass_unit, "inertia_unit": f"{self.mass_unit}·{self.length_unit}^2",
                "density_unit": "kg/m^3",
                "complete": bool(self.total and self.total.complete),
                "assembly": [n.to_dict(total) for n in self.nodes],
                "overlaps": [o.to_dict() for o in self.overlaps], "overlaps_subtracted": self.overlaps_subtracted,
                "about": self.about.to_dict() if self.about is not None else None}


def density_in_units(kg_m3: float, mm_per_unit: float, mass_unit: str) -> float:
    """A density in kg/m³ as mass units per report length unit cubed."""
    return kg_m3 * (mm_per_unit * 1e-3) ** 3 / MASS_KG[mass_unit]


def _file_materials(model: StepModel, bodies) -> list:
    """The file's material per body (FileMaterial or None): on its solid item, else its product."""
    if model.part21 is None:
        return [None] * len(bodies)
    from ..stepfile.materials import file_materials
    from ..stepfile.structure import Structure

    found = file_materials(model.part21)
    if not found:
        return [None] * len(bodies)
    by_item = {m.item: m for m in found if m.item is not None}
    by_pd = {m.pd: m for m in found if m.item is None and m.pd is not None}
    st = Structure(model.part21)
    out = []
    for b in bodies:
        m = by_item.get(b.entity) if b.entity is not None else None
        if m is None and b.entity is not None:
            owner = st.item_owner(b.entity)
            m = by_pd.get(owner) if owner is not None else None
        if m is None and len(by_pd) == 1 and len(bodies) == 1:  # one part, one material
            m = next(iter(by_pd.values()))
        out.append(m)
    return out


def _node_keys(body) -> list[tuple]:
    """The assembly nodes a body lies under, root first: each a tuple of (usage name, ordinal)."""
    names = tuple(body.occurrence_names) or (body.product,)
    ords = (0,) + tuple(body.occurrence_ordinals)
    ords = ords + (0,) * (len(names) - len(ords))
    pairs = tuple(zip(names, ords))
    return [pairs[: k + 1] for k in range(len(pairs))]


def _labels(keys: list[tuple]) -> dict[tuple, str]:
    return dict(zip(keys, indexed(["/".join(n for n, _ in k) for k in keys])))


def subtracted(total: MassProperties, part: MassProperties) -> MassProperties:
    """``total`` without ``part`` (a region counted twice): mass, centroid and the inertia about
    the new centroid; the estimates add."""
    m = total.mass - part.mass
    if not m > 0:
        raise PropgeoError("an overlap as heavy as the bodies it is part of")
    c = (total.mass * total.centroid - part.mass * part.centroid) / m
    i_origin = np.asarray(total.inertia_origin) - np.asarray(part.inertia_origin)
    inertia = i_origin - m * ((c @ c) * np.eye(3) - np.outer(c, c))
    vals, axes = principal_frame(inertia)
    e = dataclasses.replace(total.error, mass=total.error.mass + part.error.mass,
                            volume=total.error.volume + part.error.volume,
                            centroid=_frozen(np.asarray(total.error.centroid) + np.asarray(part.error.centroid) * part.mass / m),
                            inertia=_frozen(np.asarray(total.error.inertia) + np.asarray(part.error.inertia)),
                            principal_moments=_frozen(np.asarray(total.error.principal_moments)
                                                      + np.asarray(part.error.principal_moments)))
    return dataclasses.replace(total, mass=m, volume=total.volume - part.volume, centroid=_frozen(c),
                               inertia=_frozen(inertia), inertia_origin=_frozen(i_origin), principal_moments=_frozen(vals),
                               principal_axes=_frozen(axes), radii_of_gyration=_frozen(np.sqrt(np.maximum(vals, 0) / m)),
                               error=e)


def mass_report(model: StepModel, rows: list[tuple], *, materials: MaterialMap | None = None, mass_unit: str = "kg",
                about=None, overlaps: str = "auto") -> MassReport:
    """The mass of every body and node of ``model`` from the analysed ``rows`` ((Body,
    BodyReport), props in the report's unit); ``about``: (point, axes or None) for the total."""
    if mass_unit not in MASS_KG:
        raise PropgeoError(f"mass unit {mass_unit!r}: one of {', '.join(MASS_KG)}")
    if overlaps not in OVERLAPS:
        raise PropgeoError(f"overlaps: one of {', '.join(OVERLAPS)}, got {overlaps!r}")
    bodies = [b for b, _ in rows]
    mats = assign([(b.product, "/".join(b.occurrence_names) or b.product) for b in bodies],
                  _file_materials(model, bodies), materials)
    mm = model.unit[1]
    masses = []
    for (body, rep), mat in zip(rows, mats):
        props = rep.mass
        if props is not None and mat is not None and mat.density is not None:
            masses.append(BodyMass(mat, with_density(props, density_in_units(mat.density, mm, mass_unit))))
        else:
            masses.append(BodyMass(mat, None))
    keys: dict[tuple, list[int]] = {}
    for k, body in enumerate(bodies):
        for key in _node_keys(body):
            keys.setdefault(key, []).append(k)
    roots = {key[:1] for key in keys}
    # one root for the file: several free shapes (or none) sum under the file's own node
    file_key: tuple = (("file", 0),)
    order = ([file_key] if len(roots) != 1 else []) + sorted(keys, key=lambda k: (len(k), min(keys[k])))
    if len(roots) != 1:
        keys[file_key] = list(range(len(bodies)))
    labels = _labels(list(keys))
    if len(roots) != 1:
        labels[file_key] = "(the file)"
    nodes = []
    for key in order:
        idx = keys[key]
        have = [p for p in (masses[i].props for i in idx) if p is not None]
        missing = tuple(bodies[i].name for i in idx if masses[i].props is None and rows[i][1].mass is not None)
        nodes.append(AssemblyNode(labels[key], 0 if key == file_key else len(key) - (1 if len(roots) == 1 else 0),
                                  len(idx), combined(have) if have else None, missing))
    found = _overlaps(model, rows, masses, within_products=overlaps == "auto") if overlaps != "off" else []
    total = nodes[0].props if nodes else None
    take_out = overlaps == "subtract" and bool(found) and total is not None
    if take_out and total is not None:
        for o, part in found:
            if part is not None:
                total = subtracted(total, part)
        nodes[0] = dataclasses.replace(nodes[0], props=total)
    frame = None
    if about is not None and nodes and nodes[0].props is not None:
        point, axes = about
        frame = inertia_about(nodes[0].props, point, axes)
    return MassReport(mass_unit, model.unit[0], tuple(masses), tuple(nodes), tuple(o for o, _ in found),
                      bool(take_out), frame)


def _owner(st, body):
    """The product a body's geometry belongs to (its PRODUCT_DEFINITION; else its occurrence)."""
    pd = st.item_owner(body.entity) if st is not None and body.entity is not None else None
    return ("pd", pd) if pd is not None else (body.occurrence_names, body.occurrence_ordinals)


def _overlaps(model: StepModel, rows, masses, within_products: bool) -> list[tuple[OverlapReport, MassProperties | None]]:
    """Overlapping solids (OCCT's common, then RIM), with the mass of each overlap at the second
    body's density (what the sum counts twice); ``within_products``: only solids of one product
    occurrence against each other."""
    solid = [k for k, (b, rep) in enumerate(rows) if b.kind in ("solid", "closed shell") and rep.mass is not None]
    if len(solid) < 2:
        return []
    from ..occ.overlap import overlaps as find

    f = 1.0 / model.unit[1]
    out = []
    st = None
    if within_products and model.part21 is not None:
        from ..stepfile.structure import Structure

        st = Structure(model.part21)
    groups = [_owner(st, rows[k][0]) for k in solid] if within_products else None
    for o in find([rows[k][0].shape for k in solid], f=f, groups=groups):
        a, b = solid[o.a], solid[o.b]
        mb = masses[b].props
        part = with_density(o.props, mb.density) if (isinstance(o.props, MassProperties) and mb is not None) else None
        mass = part.mass if part is not None else (o.volume * mb.density if mb is not None else None)
        out.append((OverlapReport(rows[a][0].name, rows[b][0].name, o.volume, o.error, mass, o.how), part))
    return out

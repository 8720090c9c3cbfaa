"""``propgeo stamp``: geometric validation properties computed by the RIM, added to a user's
STEP file as Part 21 entities appended to its DATA section, so the rest of the file stays
byte for byte as it was (rewriting through OCCT would renumber and rewrite every entity).

Following the CAx-IF Recommended Practices for Geometric and Assembly Validation Properties,
each product gets, on its PRODUCT_DEFINITION_SHAPE, a PROPERTY_DEFINITION('geometric validation
property', 'volume' | 'surface area' | 'centroid') with a PROPERTY_DEFINITION_REPRESENTATION to
a REPRESENTATION in the context of the product's shape representation, holding a
MEASURE_REPRESENTATION_ITEM (VOLUME_MEASURE / AREA_MEASURE with a DERIVED_UNIT of the
context's length unit) or a CARTESIAN_POINT('centre point', ...). Parts get their values in
their own coordinates; an assembly (the root product) gets the values of all its solids in the
assembly's frame, and the root assembly its assembly validation properties too: its number of
children (COUNT_MEASURE) and its notional solids centroid. Values are in the file's length unit.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import PropgeoError
from ..io import atomic_path
from ..properties import MassProperties, combined, mass_properties
from ..stepfile.part21 import Part21, Ref, check_references, read_part21
from ..stepfile.writer import DataEdit, real, string
from ..stepfile.validation import validation_properties


@dataclass(frozen=True, slots=True)
class Stamped:
    product: str
    kind: str  # "part" or "assembly"
    volume: float
    area: float
    centroid: tuple[float, float, float]
    entities: tuple[int, ...]


@dataclass(frozen=True, slots=True)
class StampReport:
    source: str
    target: str
    unit: str
    stamped: tuple[Stamped, ...]
    replaced: int
    skipped: tuple[str, ...]


def _products(p21: Part21) -> dict[int, tuple[int, str, str]]:
    """PRODUCT_DEFINITION_SHAPE id → (PRODUCT_DEFINITION id, product id, product name) for the
    shapes that stand for a product definition."""
    out = {}
    for i in p21.of_type("PRODUCT_DEFINITION_SHAPE"):
        args = p21.get(i).get("PRODUCT_DEFINITION_SHAPE")
        if not args or not isinstance(args[2], Ref):
            continue
        pd = p21.get(args[2]).get("PRODUCT_DEFINITION")
        if not pd or not isinstance(pd[2], Ref):
            continue
        form = p21.get(pd[2])
        f = form.get("PRODUCT_DEFINITION_FORMATION") or form.get("PRODUCT_DEFINITION_FORMATION_WITH_SPECIFIED_SOURCE")
        prod = p21.get(f[2]).get("PRODUCT") if f and isinstance(f[2], Ref) else None
        if prod:
            out[i] = (args[2].id, str(prod[0] or ""), str(prod[1] or ""))
    return out


def _children(p21: Part21) -> tuple[set[int], set[int]]:
    """(product definitions used as a child of an assembly, those that have children)."""
    child, parent = set(), set()
    for i in p21.of_type("NEXT_ASSEMBLY_USAGE_OCCURRENCE"):
        args = p21.get(i).get("NEXT_ASSEMBLY_USAGE_OCCURRENCE")
        if args and isinstance(args[3], Ref) and isinstance(args[4], Ref):
            parent.add(args[3].id)
            child.add(args[4].id)
    return child, parent


def _child_count(p21: Part21, pd: int) -> int:
    """The assembly usages whose parent is ``pd`` (its direct children)."""
    n = 0
    for i in p21.of_type("NEXT_ASSEMBLY_USAGE_OCCURRENCE"):
        args = p21.get(i).get("NEXT_ASSEMBLY_USAGE_OCCURRENCE")
        n += bool(args and isinstance(args[3], Ref) and args[3].id == pd)
    return n


def _notional_centroid(bodies) -> np.ndarray | None:
    """CAx-IF's notional solids centroid of the root (mm): the point (10, 10, 10) placed by each
    direct child, averaged, in the root's frame (as propgeo reads it back)."""
    from .matching import NOTIONAL_POINT

    seen, pts = set(), []
    for b in bodies:
        if len(b.frames) < 2 or not b.occurrences:
            continue
        key = (b.occurrences[0], b.occurrence_names[1] if len(b.occurrence_names) > 1 else "")
        if key in seen:
            continue
        seen.add(key)
        child = np.linalg.inv(b.frames[0]) @ b.frames[1]
        pts.append(child[:3, :3] @ NOTIONAL_POINT + child[:3, 3])
    return np.mean(pts, axis=0) if pts else None


def _context(p21: Part21, pds: int) -> int | None:
    """The representation context of the product's shape representation."""
    for i in p21.of_type("SHAPE_DEFINITION_REPRESENTATION"):
        args = p21.get(i).get("SHAPE_DEFINITION_REPRESENTATION")
        if args and isinstance(args[0], Ref) and args[0].id == pds and isinstance(args[1], Ref):
            rep = p21.get(args[1])
            key = next((k for k in rep if k.endswith("REPRESENTATION")), None)
            if key and len(rep[key]) > 2 and isinstance(rep[key][2], Ref):
                return rep[key][2].id
    return None


def _length_unit(p21: Part21, ctx: int) -> int | None:
    rec = p21.get(ctx)
    units = rec.get("GLOBAL_UNIT_ASSIGNED_CONTEXT")
    for u in (units[0] if units else ()):
        if isinstance(u, Ref) and "LENGTH_UNIT" in p21.get(u):
            return u.id
    return None


def _check_output(tmp, dst: Path, stamped) -> None:
    """Read what we wrote back, with our reader and OCCT's, before it is renamed into place:
    every reference defined, no cycle, and each stamped value read back as written."""
    from ..occ.step_io import occt_reads

    try:
        back = read_part21(tmp)
        check_references(back)
        values = [e for e in validation_properties(back) if e.family == "geometric"]
    except PropgeoError as exc:
        raise PropgeoError(f"{dst}: the stamped file does not read back ({exc}); nothing written") from None
    ours = {i for st in stamped for i in st.entities}
    found = {e.entity for e in values if e.entity in ours}
    if len(found) != 3 * len(stamped):
        raise PropgeoError(f"{dst}: the stamped file reads back {len(found)} of our {3 * len(stamped)} property "
                           "definitions; nothing written")
    if not occt_reads(tmp):
        raise PropgeoError(f"{dst}: OCCT's reader refuses the stamped file; nothing written")


def _local(point: np.ndarray, placement: np.ndarray | None, f: float) -> np.ndarray:
    """A point of the assembly frame in its part's own frame (the placement, in mm, undone),
    in the file's unit ``f`` per mm. Volume and area do not change under a placement."""
    if placement is None:
        return point
    return np.linalg.solve(placement[:3, :3], point - placement[:3, 3] * f)


def stamp_step(src: str | Path, dst: str | Path, *, replace: bool = False) -> StampReport:
    """Write ``dst``: ``src`` with RIM volume, area and centroid validation properties appended
    for every product (parts in their own frame, the root assembly in its frame).

    Raises
    ------
    StepReadError : ``src`` cannot be read
    PropgeoError : ``src`` already has validation properties (and not ``replace``), or has no
        product whose solids could be computed
    """
    from ..occ.load import body_solid, load_step

    src, dst = Path(src), Path(dst)
    model = load_step(src)
    p21 = model.part21 if model.part21 is not None else read_part21(src)  # the reading load_step made
    existing = [e for e in validation_properties(p21) if e.family in ("geometric", "assembly")]
    if existing and not replace:
        n_defs = len({e.entity for e in existing})
        fams = " and ".join(sorted({e.family for e in existing}))
        raise PropgeoError(f"{src}: already carries {n_defs} {fams} validation propert{'y' if n_defs == 1 else 'ies'} "
                           f"({len(existing)} value{'' if len(existing) == 1 else 's'}): --replace to replace them")
    f = 1.0 / model.unit[1]  # mm → the file's unit
    products = _products(p21)
    child, parent = _children(p21)
    roots = [pds for pds, (pd, _, _) in products.items() if pd not in child]
    by_part: dict[str, list[tuple[int, np.ndarray | None]]] = {}
    props: list[MassProperties] = []  # one quadrature per solid, used by its part and the assembly
    skipped = []
    for b in model.bodies:
        solid = body_solid(b, f)
        if isinstance(solid, str):
            skipped.append(f"{b.name}: not stamped ({solid})")
            continue
        by_part.setdefault(b.product.split("/")[-1], []).append((len(props), b.placement))
        props.append(mass_properties(solid))
    if not props:
        raise PropgeoError(f"{src}: no solid whose properties could be computed")
    values: list[tuple[int, str, str, float, float, np.ndarray]] = []
    assemblies: dict[int, tuple[int, np.ndarray]] = {}  # root assembly's pds → (children, notional solids centroid)
    names = Counter(pname for _, _, pname in products.values())
    for pds, (pd, pid, pname) in sorted(products.items()):
        if pd in parent:  # an assembly: only the root one, in its frame
            if pds in roots:
                total = combined(props)
                values.append((pds, pname or pid, "assembly", total.volume, total.area, total.centroid))
                notional = _notional_centroid(model.bodies)
                if notional is not None:
                    assemblies[pds] = (_child_count(p21, pd), notional * f)
            continue
        parts = by_part.get(pname) or by_part.get(pid)
        if not parts:
            if pds in roots and len(roots) == 1:
                parts = [(i, None) for i in range(len(props))]  # a single part whose XCAF name differs
            else:
                skipped.append(f"product {pname or pid!r}: no solid found for it")
                continue
        if names[pname] > 1:
            skipped.append(f"product {pname!r}: its name is not unique in the file")
            continue
        first = parts[0][1]  # one instance of the part: the solids placed as the first one
        same = [i for i, pl in parts if (pl is None and first is None) or
                (pl is not None and first is not None and np.array_equal(pl, first))]
        part = combined([props[i] for i in same])
        values.append((pds, pname or pid, "part", part.volume, part.area, _local(part.centroid, first, f)))
    if not values:
        raise PropgeoError(f"{src}: no product to stamp ({'; '.join(skipped)})")
    edit = DataEdit(p21, 16 * len(values) + 8 * len(assemblies))  # 16 per product, 8 more per assembly
    if existing and replace:
        for i in p21.of_type("PROPERTY_DEFINITION_REPRESENTATION"):
            args = p21.get(i).get("PROPERTY_DEFINITION_REPRESENTATION")
            if args and isinstance(args[0], Ref) and args[0].id in {e.entity for e in existing}:
                edit.drop.add(i)
                rep = p21.get(args[1])
                key = next((k for k in rep if k.endswith("REPRESENTATION")), None)
                edit.drop.add(args[1].id)
                for item in (rep[key][1] if key else ()):
                    if isinstance(item, Ref):
                        edit.drop.add(item.id)
        edit.drop |= {e.entity for e in existing}
    stamped = []
    for pds, name, kind, volume, area, centroid in values:
        ctx = _context(p21, pds)
        unit = _length_unit(p21, ctx) if ctx is not None else None
        if ctx is None or unit is None:
            skipped.append(f"product {name!r}: no representation context with a length unit")
            continue
        start = len(edit.ids)
        add = edit.add
        def prop(family: str, label: str, item: int, rep_name: str | None = None) -> None:
            """PROPERTY_DEFINITION(family, label) on the product, with its representation of ``item``."""
            pd_ = add(f"PROPERTY_DEFINITION({string(family + ' validation property')},{string(label)},#{pds})")
            rep_id = add(f"REPRESENTATION({string(rep_name or label)},(#{item}),#{ctx})")
            add(f"PROPERTY_DEFINITION_REPRESENTATION(#{pd_},#{rep_id})")

        for label, measure, power, value in (("volume", "VOLUME_MEASURE", 3, volume),
                                             ("surface area", "AREA_MEASURE", 2, area)):
            element = add(f"DERIVED_UNIT_ELEMENT(#{unit},{real(power)})")
            du = add(f"DERIVED_UNIT((#{element}))")
            prop("geometric", label, add(f"MEASURE_REPRESENTATION_ITEM({string(label + ' measure')},{measure}({real(value)}),#{du})"))
        point = lambda xyz: add("CARTESIAN_POINT('centre point',(" + ",".join(real(c) for c in xyz) + "))")  # noqa: E731
        prop("geometric", "centroid", point(centroid))
        if pds in assemblies:  # CAx-IF's assembly validation properties
            n, notional = assemblies[pds]
            prop("assembly", "number of children", add(f"VALUE_REPRESENTATION_ITEM('number of children',COUNT_MEASURE({int(n)}))"))
            prop("assembly", "notional solids centroid", point(notional))
        cx, cy, cz = (float(c) + 0.0 for c in centroid)  # + 0.0: no -0
        ids = tuple(edit.ids[start:])
        stamped.append(Stamped(name, kind, volume, area, (cx, cy, cz), ids))
    text = src.read_bytes().decode("latin-1")  # the file's own text, edited byte for byte
    out, removed = edit.applied(text, "geometric validation properties computed by propgeo (RIM)", src)
    with atomic_path(dst, suffix=dst.suffix or ".step") as tmp:  # bytes: the file's own encoding kept
        Path(tmp).write_bytes(out.encode("latin-1"))
        _check_output(tmp, dst, stamped)
    return StampReport(str(src), str(dst), model.unit[0], tuple(stamped), removed, tuple(skipped))

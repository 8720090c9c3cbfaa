"""CAx-IF validation properties and length units, read from the Part 21 text, as the
Recommended Practices for Geometric and Assembly Validation Properties define them.

Chain: ``PROPERTY_DEFINITION('<family> validation property', description, #definition)`` ←
``PROPERTY_DEFINITION_REPRESENTATION(#pd, #rep)`` → ``REPRESENTATION(name, (items), #context)``.

* **Families**: geometric, assembly, and (reported as read, not judged) pmi, tessellated,
  attribute, composite, FEA validation properties; ``geometric_validation_property`` (older
  editions) is the same name.
* **What it is attached to** (``definition``): a PRODUCT_DEFINITION_SHAPE of a product (its
  whole shape) or of an assembly usage (an instance in its parent); a PRODUCT_DEFINITION (the
  assembly's child count); a SHAPE_ASPECT standing for geometric items, named through
  GEOMETRIC_ITEM_SPECIFIC_USAGE or given a shape through a PROPERTY_DEFINITION and a
  SHAPE_DEFINITION_REPRESENTATION: solids ('solid item'), surface models and open shells
  ('surface model', a body of its own), faces ('face group'), curves and points. An aspect that
  names no geometry is its product's shape.
* **Values** by item name (any representation name, '' included, one item or several):
  'volume measure'; 'surface area measure' and 'wetted area measure' (the solids' area);
  'centre point' (the solids' centroid; under 'notional solids centroid', the assembly's
  notional centroid); 'independent surface area measure' and 'surface centre point' (the
  surfaces that are not solids'); 'curve length measure' and 'curve centre point' (free
  curves); 'number of independent points' and 'independent points centre point' (free points);
  two 'bounding box corner point's; 'number of children'. Unnamed items take their meaning from
  the representation's name ('volume', 'surface area', 'centroid', ...); an unnamed point in an
  unnamed representation means nothing and is said to.
* **Units**: a measure's own unit (``SI_UNIT`` with prefixes, ``CONVERSION_BASED_UNIT``,
  ``DERIVED_UNIT``, AP242's ``AREA_UNIT`` / ``VOLUME_UNIT``), else the representation context's
  length unit; points take the context's. All values are returned in mm-based units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..settings import LENGTH_UNITS
from .aspects import AspectFaces, face_ref
from .part21 import Enum, Part21, Part21Error, Ref, Typed, label
from .structure import Items, Structure

SI_PREFIX = {  # ISO 10303-41 si_prefix, all of it
    None: 1.0, "EXA": 1e18, "PETA": 1e15, "TERA": 1e12, "GIGA": 1e9, "MEGA": 1e6, "KILO": 1e3,
    "HECTO": 1e2, "DECA": 1e1, "DECI": 1e-1, "CENTI": 1e-2, "MILLI": 1e-3, "MICRO": 1e-6,
    "NANO": 1e-9, "PICO": 1e-12, "FEMTO": 1e-15, "ATTO": 1e-18,
}
SI_LENGTH_POWER = {"METRE": 1, "SQUARE_METRE": 2, "CUBIC_METRE": 3}
SI_NAMES = frozenset({  # ISO 10303-41 si_unit_name
    "METRE", "GRAM", "SECOND", "AMPERE", "KELVIN", "MOLE", "CANDELA", "RADIAN", "STERADIAN", "HERTZ",
    "NEWTON", "PASCAL", "JOULE", "WATT", "COULOMB", "VOLT", "FARAD", "OHM", "SIEMENS", "WEBER", "TESLA",
    "HENRY", "DEGREE_CELSIUS", "LUMEN", "LUX", "BECQUEREL", "GRAY", "SIEVERT", "SQUARE_METRE", "CUBIC_METRE"})
LENGTH_RANGE_MM = (1e-6, 1e9)  # a length unit outside this (a nanometre to a thousand kilometres) is refused


class UnitError(Part21Error):
    """A unit the file declares is not a valid one (unknown name or prefix, a conversion factor
    that is not positive and finite, a length unit outside LENGTH_RANGE_MM)."""


def _norm(s) -> str:
    return str(s or "").strip().lower().replace("_", " ")


def unit_factor(p21: Part21, ref, depth: int = 0) -> tuple[float, int]:
    """(factor, power): the unit equals ``factor`` mm^power (power 0: not a length-based unit)."""
    if depth > 20 or ref is None:
        return 1.0, 0
    rec = p21.get(ref)
    ident = ref.id if isinstance(ref, Ref) else ref
    if "SI_UNIT" in rec:
        args = rec["SI_UNIT"]
        if not args:
            raise UnitError(f"{p21.path}: entity #{ident}: SI_UNIT without a name")
        prefix, name = args[-2:] if len(args) >= 2 else (None, args[-1])
        pname = prefix.value if isinstance(prefix, Enum) else None
        uname = name.value if isinstance(name, Enum) else str(name)
        if pname not in SI_PREFIX:
            raise UnitError(f"{p21.path}: entity #{ident}: .{pname}. is not an SI prefix")
        if uname not in SI_NAMES:
            raise UnitError(f"{p21.path}: entity #{ident}: .{uname}. is not an SI unit name")
        power = SI_LENGTH_POWER.get(uname)
        if power is None:
            return 1.0, 0
        return (SI_PREFIX[pname] * 1000.0) ** power, power
    if "CONVERSION_BASED_UNIT" in rec:
        args = rec["CONVERSION_BASED_UNIT"]
        measure = p21.get(args[1]) if len(args) > 1 else {}
        for key in measure:
            if key.endswith("MEASURE_WITH_UNIT"):
                if len(measure[key]) < 2:
                    raise UnitError(f"{p21.path}: entity #{args[1].id}: {key} needs a value and a unit")
                value, unit = measure[key][0], measure[key][1]
                v = value.args[0] if isinstance(value, Typed) and value.args else value
                if not isinstance(v, float) or not math.isfinite(v) or v <= 0:
                    raise UnitError(f"{p21.path}: entity #{args[1].id}: the conversion factor {v!r} of unit "
                                    f"{args[0]!r} must be a positive finite number")
                f, power = unit_factor(p21, unit, depth + 1)
                return v * f, power
        return 1.0, 0
    for key in ("DERIVED_UNIT", "AREA_UNIT", "VOLUME_UNIT"):
        if key in rec and rec[key] and isinstance(rec[key][0], tuple):
            factor, power = 1.0, 0
            for el in rec[key][0]:
                e = p21.get(el).get("DERIVED_UNIT_ELEMENT")
                if not e:
                    continue
                f, pw = unit_factor(p21, e[0], depth + 1)
                factor *= f ** e[1]
                power += int(round(pw * e[1]))
            return factor, power
    return 1.0, 0


def context_length_factor(p21: Part21, ctx) -> float | None:
    """mm per length unit of a representation context (GLOBAL_UNIT_ASSIGNED_CONTEXT)."""
    rec = p21.get(ctx)
    units = rec.get("GLOBAL_UNIT_ASSIGNED_CONTEXT")
    if not units:
        return None
    for u in units[0]:
        f, power = unit_factor(p21, u)
        if power == 1:
            lo, hi = LENGTH_RANGE_MM
            if not lo <= f <= hi:
                raise UnitError(f"{p21.path}: entity #{u.id if isinstance(u, Ref) else u}: a length unit of {f:g} mm "
                                f"is outside [{lo:g}, {hi:g}] mm")
            return f
    return None


def length_unit(p21: Part21) -> tuple[str, float]:
    """The file's length unit (name, mm per unit), from its shape representation contexts."""
    contexts = p21.of_type("GLOBAL_UNIT_ASSIGNED_CONTEXT")
    if len(contexts) > 1:  # the first in the file's order
        known = set(contexts)
        contexts = [i for i in p21.raw if i in known]
    for i in contexts:
        f = context_length_factor(p21, i)
        if f is not None:
            name = next((n for n, k in LENGTH_UNITS.items() if abs(k - f) <= 1e-9 * k), f"{f:g} mm")
            return name, f
    return "mm", 1.0


FAMILIES = ("geometric", "assembly", "pmi", "tessellated", "attribute", "composite", "fea")
JUDGED = ("geometric", "assembly")  # the families we compute and compare; the rest are reported

# item names → what they measure
MEASURES = {"volume measure": "volume", "surface area measure": "area", "wetted area measure": "area",
            "independent surface area measure": "independent surface area",
            "curve length measure": "independent curve length"}
POINTS = {"centre point": "centroid", "center point": "centroid", "surface centre point": "independent surface centroid",
          "curve centre point": "independent curve centroid",
          "independent points centre point": "independent points centroid",
          "bounding box corner point": "bounding box"}
COUNTS = {"number of independent points": "number of independent points", "number of children": "number of children"}
# representation names → what their (unnamed) items measure
REPRESENTATIONS = {"volume": "volume", "surface area": "area", "centroid": "centroid",
                   "independent surface area": "independent surface area",
                   "independent surface centroid": "independent surface centroid",
                   "independent curve length": "independent curve length",
                   "independent curve centroid": "independent curve centroid",
                   "number of independent points": "number of independent points",
                   "independent points centroid": "independent points centroid",
                   "bounding box": "bounding box", "number of children": "number of children",
                   "notional solids centroid": "notional solids centroid"}
DIMENSION = {"volume": 3, "area": 2, "independent surface area": 2, "independent curve length": 1}


@dataclass(frozen=True, slots=True)
class FileProperty:
    """One validation property as the file states it, converted to mm-based units.

    kind : what it measures ("volume", "area", "centroid", "independent surface area",
        "independent surface centroid", "independent curve length", "independent curve
        centroid", "number of independent points", "independent points centroid", "bounding
        box", "number of children", "notional solids centroid"), or for the families we only
        report, the item's name as written
    value : float (mm³, mm², mm), a (3,) tuple (mm), a box ((3,), (3,)) or a count
    family : "geometric", "assembly", "pmi", "tessellated", "attribute", ...
    attached_to : "product", "assembly occurrence", "solid item", "surface model", "face group",
        "free curves", "free points", or "shape aspect" (an aspect whose geometry is unreadable)
    target : the product or item it belongs to, in words
    entity : the PROPERTY_DEFINITION id
    pd : the PRODUCT_DEFINITION it belongs to (for an aspect, its product's); None: unknown
    nauo : the NEXT_ASSEMBLY_USAGE_OCCURRENCE of an instance property
    items : the geometric items of an aspect (entity ids by class)
    aspect : a face group's faces (surface kind and vertices, for when entity ids are missing)
    """

    kind: str
    value: object
    attached_to: str
    target: str
    entity: int
    note: str = ""
    aspect: AspectFaces | None = None
    family: str = "geometric"
    pd: int | None = None
    nauo: int | None = None
    items: Items = Items()

    @property
    def judged(self) -> bool:
        return self.family in JUDGED


def _family(name) -> str | None:
    n = _norm(name)
    if n == "semantic text":
        return "pmi"
    for f in FAMILIES:
        if n == f"{f} validation property":
            return f
    return None


def _target(st: Structure, ref, mm: float) -> dict:
    """Where a property definition's ``definition`` points: attachment, names, ids."""
    p21 = st.p21
    if not isinstance(ref, Ref):
        return dict(attached_to="unknown", target="")
    rec = p21.get(ref)
    if "PRODUCT_DEFINITION_SHAPE" in rec:
        d = st.pds_definition(ref.id)
        drec = p21.get(d) if d is not None else {}
        if "NEXT_ASSEMBLY_USAGE_OCCURRENCE" in drec:
            parent, child, name = st.nauos.get(d, (None, None, f"#{d}"))
            return dict(attached_to="assembly occurrence", target=f"{name} ({st.product_name(child) if child else '?'})",
                        pd=child, nauo=d)
        if "PRODUCT_DEFINITION" in drec:
            return dict(attached_to="product", target=st.product_name(d), pd=d)
        return dict(attached_to="unknown", target=f"#{ref.id}")
    if "PRODUCT_DEFINITION" in rec:
        return dict(attached_to="product", target=st.product_name(ref.id), pd=ref.id)
    if any(k.endswith("SHAPE_ASPECT") or k in ("DATUM_FEATURE", "DATUM") for k in rec):
        pd = st.aspect_pd(ref.id)
        product = st.product_name(pd) if pd is not None else "?"
        aname = label(rec) or f"#{ref.id}"
        items, how = st.aspect_items(ref.id)
        if items.empty:  # by CAx-IF practice an aspect without geometry is its product's shape
            return dict(attached_to="product", target=product, pd=pd)
        if items.solids and not (items.faces or items.curves or items.points):
            names = [str(label(p21.get(i)) or f"#{i}") for i in items.solids]
            extra = dict(attached_to="solid item", target=f"{product}: {', '.join(names)}")
        elif items.surface_models and not (items.solids or items.faces or items.curves or items.points):
            extra = dict(attached_to="surface model", target=f"{product}: shape aspect {aname!r} (surface model)")
        elif items.faces and not (items.curves or items.points):
            faces = list(items.faces) + [f for s in items.solids + items.surface_models for f in st.solid_faces(s)]
            aspect = AspectFaces(tuple(face_ref(p21, f, mm) for f in dict.fromkeys(faces)))
            extra = dict(attached_to="face group", target=f"{product}: shape aspect {aname!r} ({len(aspect.faces)} faces)",
                         aspect=aspect)
        elif items.curves and not (items.solids or items.surface_models or items.faces):
            extra = dict(attached_to="free curves", target=f"{product}: shape aspect {aname!r}")
        elif items.points and not (items.solids or items.surface_models or items.faces):
            extra = dict(attached_to="free points", target=f"{product}: shape aspect {aname!r}")
        else:
            extra = dict(attached_to="shape aspect", target=f"{product}: shape aspect {aname!r}",
                         note=f"shape aspect {aname!r} mixes kinds of geometry (found by {how})")
        return dict(pd=pd, items=items, **extra)
    kind = next(iter(rec), "unknown").lower().replace("_", " ")
    name = label(rec)
    return dict(attached_to=kind, target=str(name or f"#{ref.id}"))


def validation_properties(p21: Part21) -> list[FileProperty]:
    """Every validation property of the file (see the module docstring), in mm units."""
    st = Structure(p21)
    pdr: dict[int, list] = {}
    for i in p21.of_type("PROPERTY_DEFINITION_REPRESENTATION"):
        args = p21.get(i).get("PROPERTY_DEFINITION_REPRESENTATION")
        if args and isinstance(args[0], Ref):
            pdr.setdefault(args[0].id, []).append(args[1])
    mm = length_unit(p21)[1]
    out = []
    for i in p21.of_type("PROPERTY_DEFINITION"):
        args = p21.get(i).get("PROPERTY_DEFINITION")
        family = _family(args[0]) if args else None
        if family is None and args and _family(args[1]) is not None:
            family = _family(args[1])  # the family written into the description instead
        if family is None:
            continue
        where = _target(st, args[2] if len(args) > 2 else None, mm)
        base_note = where.pop("note", "")
        for rep_ref in pdr.get(i, []):
            rep = p21.get(rep_ref)
            key = next((k for k in rep if k.endswith("REPRESENTATION")), None)
            if key is None:
                continue
            rname, items, ctx = (list(rep[key]) + [None, None, None])[:3]
            for kind, value, note in _values(p21, _norm(rname), items or (), ctx, family):
                out.append(FileProperty(kind, value, entity=i, family=family,
                                        note="; ".join(n for n in (note, base_note) if n), **where))
    return out


def _name(item: dict) -> str:
    return _norm(label(item))


def _values(p21: Part21, rname: str, items, ctx, family: str):
    """(kind, value, note) of every item of a representation (bounding box corners gathered)."""
    corners, out = [], []
    named = set()  # kinds some item of this representation names explicitly
    for ref in items:
        item = p21.get(ref)
        n = _name(item)
        named |= {k for k in (POINTS.get(n), MEASURES.get(n), COUNTS.get(n)) if k}
    for ref in items:
        item = p21.get(ref)
        if not item:
            continue
        iname = _name(item)
        if family not in JUDGED:
            v = _reported_value(p21, item, ctx)
            if v is not None:
                out.append((iname or rname or "value", v, "reported as written, not judged"))
            continue
        if "CARTESIAN_POINT" in item:
            kind = POINTS.get(iname) or (REPRESENTATIONS.get(rname) if rname and (not iname or iname == rname)
                                         or iname == "centroid" else None)
            if kind is not None and iname not in POINTS and kind in named:
                continue  # an unnamed point beside the one the practice names: not the value
            if rname == "notional solids centroid" and kind == "centroid":
                kind = "notional solids centroid"
            if kind is None:
                if not iname and not rname:
                    out.append(("unnamed point", None, "a point without a name in a representation without one: "
                                "the practice gives it no meaning, so it is not read"))
                continue
            lf = context_length_factor(p21, ctx)
            note = "" if lf is not None else "no length unit in the context: mm assumed"
            point = tuple(float(c) * (lf or 1.0) for c in item["CARTESIAN_POINT"][1])
            if kind == "bounding box":
                corners.append(point)
            else:
                out.append((kind, point, note))
            continue
        count = _count(item)
        if count is not None:
            kind = COUNTS.get(iname) or REPRESENTATIONS.get(rname)
            if kind in ("number of independent points", "number of children"):
                out.append((kind, count, ""))
            continue
        m = _measure(p21, item, ctx)
        if m is None:
            continue
        mname, value, note, unit_ok = m
        kind = MEASURES.get(iname)
        if kind is None and not iname:
            kind = REPRESENTATIONS.get(rname)
            if kind is None and mname in ("VOLUME_MEASURE", "AREA_MEASURE"):
                kind = "volume" if mname == "VOLUME_MEASURE" else "area"
            if kind in named:
                continue
        if kind not in DIMENSION:
            continue
        v, unote = _in_mm(p21, value, kind, m, ctx)
        out.append((kind, v, "; ".join(x for x in (note, unote) if x)))
    if corners:
        if len(corners) == 2:
            c = [tuple(min(a, b) for a, b in zip(*corners)), tuple(max(a, b) for a, b in zip(*corners))]
            out.append(("bounding box", (c[0], c[1]), ""))
        else:
            out.append(("bounding box", None, f"{len(corners)} bounding box corner points (two are needed): not read"))
    return [o for o in out if o[1] is not None or o[0] in ("unnamed point", "bounding box")]


def _count(item: dict):
    for key in ("VALUE_REPRESENTATION_ITEM", "INTEGER_REPRESENTATION_ITEM"):
        if key in item:
            args = _item_args(item, key)
            v = args[1] if len(args) > 1 else None
            if isinstance(v, Typed):
                v = v.args[0] if v.args else None
            try:
                return int(round(float(v)))
            except (TypeError, ValueError):
                return None
    return None


def _reported_value(p21: Part21, item: dict, ctx):
    """A reported family's value as written: a count, a measure with its unit name, a point."""
    c = _count(item)
    if c is not None:
        return c
    if "CARTESIAN_POINT" in item:
        return tuple(float(x) for x in item["CARTESIAN_POINT"][1])
    for key in ("MEASURE_REPRESENTATION_ITEM", "VALUE_REPRESENTATION_ITEM"):
        args = _item_args(item, key) if key in item else ()
        if len(args) > 1 and isinstance(args[1], Typed):
            try:
                return float(args[1].args[0])
            except (TypeError, ValueError, IndexError):
                return None
    if "DESCRIPTIVE_REPRESENTATION_ITEM" in item:
        return str(item["DESCRIPTIVE_REPRESENTATION_ITEM"][1])
    return None


def _item_args(item: dict, key: str) -> tuple:
    """The attributes (name, value, unit ...) of a measure or value item: as written for a simple
    instance; for a complex one such as ``(LENGTH_MEASURE_WITH_UNIT() MEASURE_REPRESENTATION_ITEM()
    MEASURE_WITH_UNIT(AREA_MEASURE(6.),#9) REPRESENTATION_ITEM('surface area measure'))``, the name
    from its REPRESENTATION_ITEM partial and the value and unit from its MEASURE_WITH_UNIT one."""
    args = item.get(key, ())
    if args or len(item) == 1:
        return args
    return (label(item), *item.get("MEASURE_WITH_UNIT", ()))


def _measure(p21: Part21, item: dict, ctx):
    """(measure type, value, note, unit) of a measure item, or None."""
    for key in ("MEASURE_REPRESENTATION_ITEM", "VALUE_REPRESENTATION_ITEM"):
        if key in item:
            args = _item_args(item, key)
            measure = args[1] if len(args) > 1 else None
            if not isinstance(measure, Typed) or not measure.args:
                return None
            return measure.name, float(measure.args[0]), "", args[2] if len(args) > 2 else None
    return None


def _in_mm(p21: Part21, value: float, kind: str, m, ctx) -> tuple[float, str]:
    want = DIMENSION[kind]
    f, power = unit_factor(p21, m[3])
    if power != want:  # no usable unit on the item: the context's length unit
        lf = context_length_factor(p21, ctx) or 1.0
        return value * lf**want, "unit taken from the representation context"
    return value * f, ""


def format_value(v, digits: int = 10) -> str:
    """A file value as text: a number, a point ``(x, y, z)`` or a box ``(lo) .. (hi)`` (tuples or
    the lists they become in JSON)."""
    if isinstance(v, (tuple, list)) and v and isinstance(v[0], (tuple, list)):
        return " .. ".join(format_value(c, digits) for c in v)
    if isinstance(v, (tuple, list)):
        return "(" + ", ".join(f"{float(x) + 0.0:.{digits}g}" for x in v) + ")"  # + 0.0: no -0
    if isinstance(v, float):
        return f"{v + 0.0:.{digits + 2}g}"
    return str(v)


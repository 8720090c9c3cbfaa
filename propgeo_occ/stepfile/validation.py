"""CAx-IF geometric validation properties and length units, read from the Part 21 text.

Property chain: ``PROPERTY_DEFINITION('geometric validation property', name, #definition)``
← ``PROPERTY_DEFINITION_REPRESENTATION(#pd, #rep)`` → ``REPRESENTATION('volume' | 'surface
area' | 'centroid', (items), #context)``. Values: ``MEASURE_REPRESENTATION_ITEM(..,
VOLUME_MEASURE(v) | AREA_MEASURE(a), #unit)`` and the point named ``'centre point'`` (never
"the last point": some writers add others). Units: ``SI_UNIT`` with prefixes,
``CONVERSION_BASED_UNIT`` (inch ...), ``DERIVED_UNIT`` and AP242's ``AREA_UNIT`` /
``VOLUME_UNIT``; the centroid takes the length unit of its representation's context. What a
value is attached to is followed through ``PRODUCT_DEFINITION_SHAPE`` / ``SHAPE_ASPECT`` /
``GEOMETRIC_ITEM_SPECIFIC_USAGE`` / ``NEXT_ASSEMBLY_USAGE_OCCURRENCE`` to a product or item name.
All values are returned in mm-based units.
"""

from __future__ import annotations

from dataclasses import dataclass

from .aspects import AspectFaces, aspect_faces, aspect_index
from .part21 import Enum, Part21, Ref, Typed

SI_PREFIX = {
    None: 1.0, "EXA": 1e18, "PETA": 1e15, "TERA": 1e12, "GIGA": 1e9, "MEGA": 1e6, "KILO": 1e3,
    "HECTO": 1e2, "DECA": 1e1, "DECI": 1e-1, "CENTI": 1e-2, "MILLI": 1e-3, "MICRO": 1e-6,
    "NANO": 1e-9, "PICO": 1e-12,
}
SI_LENGTH_POWER = {"METRE": 1, "SQUARE_METRE": 2, "CUBIC_METRE": 3}


def _norm(s) -> str:
    return str(s or "").strip().lower().replace("_", " ")


def unit_factor(p21: Part21, ref, depth: int = 0) -> tuple[float, int]:
    """(factor, power): the unit equals ``factor`` mm^power (power 0: not a length-based unit)."""
    if depth > 20 or ref is None:
        return 1.0, 0
    rec = p21.get(ref)
    if "SI_UNIT" in rec:
        prefix, name = rec["SI_UNIT"][-2:] if len(rec["SI_UNIT"]) >= 2 else (None, rec["SI_UNIT"][-1])
        pname = prefix.value if isinstance(prefix, Enum) else None
        uname = name.value if isinstance(name, Enum) else str(name)
        power = SI_LENGTH_POWER.get(uname)
        if power is None:
            return 1.0, 0
        return (SI_PREFIX.get(pname, 1.0) * 1000.0) ** power, power
    if "CONVERSION_BASED_UNIT" in rec:
        args = rec["CONVERSION_BASED_UNIT"]
        measure = p21.get(args[1]) if len(args) > 1 else {}
        for key in measure:
            if key.endswith("MEASURE_WITH_UNIT"):
                value, unit = measure[key][0], measure[key][1]
                v = value.args[0] if isinstance(value, Typed) else float(value)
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
            return f
    return None


def length_unit(p21: Part21) -> tuple[str, float]:
    """The file's length unit (name, mm per unit), from its shape representation contexts."""
    names = {1.0: "mm", 10.0: "cm", 1000.0: "m", 25.4: "in", 304.8: "ft", 1e-3: "um"}
    for i, body in p21.raw.items():
        if "GLOBAL_UNIT_ASSIGNED_CONTEXT" in body.upper():
            f = context_length_factor(p21, i)
            if f is not None:
                name = next((n for k, n in names.items() if abs(k - f) <= 1e-9 * k), f"{f:g} mm")
                return name, f
    return "mm", 1.0


@dataclass(frozen=True, slots=True)
class FileProperty:
    """One validation property as the file states it, converted to mm-based units."""

    kind: str  # "volume" | "area" | "centroid"
    value: object  # float (mm³, mm²) or (3,) tuple (mm)
    attached_to: str  # "product", "shape aspect", "solid item", "assembly occurrence", ...
    target: str  # the product / item name it belongs to
    entity: int  # the PROPERTY_DEFINITION id
    note: str = ""
    aspect: AspectFaces | None = None  # a shape aspect's faces (or why it has none); None: no aspect geometry


def _product_name(p21: Part21, ref, depth=0) -> tuple[str, str]:
    """Follow a property definition's target to (attachment kind, name)."""
    rec = p21.get(ref)
    if depth > 12 or not rec:
        return "unknown", ""
    if "PRODUCT_DEFINITION_SHAPE" in rec:
        return _product_name(p21, rec["PRODUCT_DEFINITION_SHAPE"][2], depth + 1)
    aspect = next((k for k in rec if k.endswith("SHAPE_ASPECT")), None)
    if aspect:
        kind, name = _product_name(p21, rec[aspect][2], depth + 1)
        return "shape aspect", name
    if "NEXT_ASSEMBLY_USAGE_OCCURRENCE" in rec:
        args = rec["NEXT_ASSEMBLY_USAGE_OCCURRENCE"]
        _, child = _product_name(p21, args[4], depth + 1)
        return "assembly occurrence", f"{args[1] or args[0]} ({child})"
    if "PRODUCT_DEFINITION" in rec:
        form = p21.get(rec["PRODUCT_DEFINITION"][2]).get("PRODUCT_DEFINITION_FORMATION") or \
            p21.get(rec["PRODUCT_DEFINITION"][2]).get("PRODUCT_DEFINITION_FORMATION_WITH_SPECIFIED_SOURCE")
        prod = p21.get(form[2]).get("PRODUCT") if form else None
        return "product", (prod[1] or prod[0]) if prod else ""
    for key, args in rec.items():
        if args and isinstance(args[0], str):
            return key.lower().replace("_", " "), args[0]
    return "unknown", ""


def validation_properties(p21: Part21) -> list[FileProperty]:
    """Every geometric validation property of the file (volume, area, centroid), in mm units."""
    pdr = {}
    for i in p21.of_type("PROPERTY_DEFINITION_REPRESENTATION"):
        args = p21.get(i).get("PROPERTY_DEFINITION_REPRESENTATION")
        if args and isinstance(args[0], Ref):
            pdr.setdefault(args[0].id, []).append(args[1])
    index = None
    mm = length_unit(p21)[1]
    out = []
    for i in p21.of_type("PROPERTY_DEFINITION"):
        args = p21.get(i).get("PROPERTY_DEFINITION")
        if not args or _norm(args[0]) != "geometric validation property":
            continue
        attached, target = _product_name(p21, args[2])
        aspect, extra = None, ""
        if isinstance(args[2], Ref) and _is_aspect(p21.get(args[2])):
            index = aspect_index(p21) if index is None else index
            aspect = aspect_faces(p21, args[2].id, mm, index)
            name = next(iter(p21.get(args[2]).values()))[0] or f"#{args[2].id}"
            if aspect.faces and aspect.solids:
                attached, target = "solid item", f"{target}: {', '.join(aspect.solids)}"
            elif aspect.faces:
                attached, target = "face group", f"{target}: shape aspect {name!r} ({len(aspect.faces)} faces)"
            elif args[2].id in index[0] or args[2].id in index[1]:
                extra = f"shape aspect {name!r} cannot be resolved to faces: {aspect.problem}"
            else:  # no geometric item usage: by CAx-IF practice the aspect is its product's solid
                aspect = None
        for rep_ref in pdr.get(i, []):
            rep = p21.get(rep_ref)
            key = next((k for k in rep if k.endswith("REPRESENTATION")), None)
            if key is None:
                continue
            rname, items, ctx = (list(rep[key]) + [None, None, None])[:3]
            kind = _norm(rname)
            for item_ref in items or ():
                item = p21.get(item_ref)
                prop = _item_value(p21, item, kind, ctx)
                if prop is not None:
                    k, v, note = prop
                    note = "; ".join(n for n in (note, extra) if n)
                    out.append(FileProperty(k, v, attached, target, i, note, aspect))
    return out


def _is_aspect(rec: dict) -> bool:
    """SHAPE_ASPECT or one of its subtypes (composite, datum feature ...)."""
    return any(k.endswith("SHAPE_ASPECT") or k in ("DATUM_FEATURE", "DATUM", "COMPOSITE_GROUP_SHAPE_ASPECT")
               for k in rec)


def _item_value(p21: Part21, item: dict, kind: str, ctx):
    for key in ("MEASURE_REPRESENTATION_ITEM", "VALUE_REPRESENTATION_ITEM"):
        if key in item:
            args = item[key]
            measure = args[1] if len(args) > 1 else None
            if not isinstance(measure, Typed):
                return None
            value = float(measure.args[0])
            unit = args[2] if len(args) > 2 else None
            f, power = unit_factor(p21, unit)
            mname = measure.name
            want = {"VOLUME_MEASURE": ("volume", 3), "AREA_MEASURE": ("area", 2)}.get(mname)
            if want is None:
                return None
            if power != want[1]:  # no usable unit on the item: the context's length unit
                lf = context_length_factor(p21, ctx) or 1.0
                f, note = lf ** want[1], "unit taken from the representation context"
            else:
                note = ""
            return want[0], value * f, note
    if "CARTESIAN_POINT" in item and "centroid" in kind:
        args = item["CARTESIAN_POINT"]
        if _norm(args[0]) not in ("centre point", "center point"):
            return None
        lf = context_length_factor(p21, ctx)
        note = "" if lf is not None else "no length unit in the context: mm assumed"
        return "centroid", tuple(float(c) * (lf or 1.0) for c in args[1]), note
    return None

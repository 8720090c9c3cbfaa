"""The materials a STEP file carries, as the exporters write them:

* ``PROPERTY_DEFINITION('material property', 'density' | 'density of part' | 'material name', X)``
  (also spelt ``material_property``) with a ``PROPERTY_DEFINITION_REPRESENTATION`` to a
  ``REPRESENTATION('density', (MEASURE_REPRESENTATION_ITEM(name, POSITIVE_RATIO_MEASURE(v) or v,
  unit)), ctx)`` or a ``REPRESENTATION('material name', (DESCRIPTIVE_REPRESENTATION_ITEM(name,
  description)), ctx)``; AP242's ``MATERIAL_PROPERTY`` and ``MATERIAL_PROPERTY_REPRESENTATION`` alike;
* AP242's ``MATERIAL_DESIGNATION(name, (definitions))``: a name for each definition.

X, where the material is attached: a ``PRODUCT_DEFINITION`` (a raw-material product made into parts
by ``MAKE_FROM_USAGE_OPTION`` gives its material to those parts), its ``PRODUCT_DEFINITION_SHAPE``, a
shape aspect of it, or a representation item (a solid). The density's unit is a derived unit of
any SI or conversion-based mass and length units (kg/m³, g/cm³, lb/in³ ...), read by dimension;
one that is not mass / length³ or does not resolve is the body's named problem, never a silent 1."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .part21 import MALFORMED, Enum, Part21, Ref, Typed, label
from .structure import Structure
from .validation import SI_PREFIX, UnitError, _norm

MATERIAL_PROPERTY = ("material property",)
DENSITY_NAMES = ("density", "density of part", "mass density")
NAME_NAMES = ("material name", "material", "material designation")


@dataclass(frozen=True, slots=True)
class FileMaterial:
    """A material the file attaches to a product definition (``pd``) or a solid item (``item``).

    name : the material's name ('ABS Plastic'; None when only a density is given)
    density : kg/m³ (None: none given, or ``problem`` says why it cannot be read)
    source : the entities it comes from, for the report
    """

    pd: int | None
    item: int | None
    name: str | None
    density: float | None
    source: str
    problem: str = ""


def _si(p21: Part21, ref, depth: int = 0) -> tuple[float, int, int]:
    """(factor, mass power, length power): the unit is ``factor`` kg^m · m^l."""
    if depth > 20 or not isinstance(ref, Ref):
        raise UnitError(f"{p21.path}: the density has no unit ({ref!r})")
    rec = p21.get(ref)
    if "SI_UNIT" in rec:
        args = rec["SI_UNIT"]
        prefix, name = (args[-2:] if len(args) >= 2 else (None, args[-1])) if args else (None, None)
        pname = prefix.value if isinstance(prefix, Enum) else None
        uname = name.value if isinstance(name, Enum) else str(name)
        if pname not in SI_PREFIX:
            raise UnitError(f"{p21.path}: entity #{ref.id}: .{pname}. is not an SI prefix")
        p = SI_PREFIX[pname]
        dims = {"GRAM": (1e-3 * p, 1, 0), "METRE": (p, 0, 1), "SQUARE_METRE": (p**2, 0, 2), "CUBIC_METRE": (p**3, 0, 3)}
        if uname not in dims:
            raise UnitError(f"{p21.path}: entity #{ref.id}: .{uname}. is no unit of mass or length")
        return dims[uname]
    if "CONVERSION_BASED_UNIT" in rec:
        args = rec["CONVERSION_BASED_UNIT"]
        measure = p21.get(args[1]) if len(args) > 1 and isinstance(args[1], Ref) else {}
        for key, margs in measure.items():
            if key.endswith("MEASURE_WITH_UNIT") and len(margs) >= 2:
                v = margs[0].args[0] if isinstance(margs[0], Typed) and margs[0].args else margs[0]
                if not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                    raise UnitError(f"{p21.path}: entity #{args[1].id}: the conversion factor {v!r} of {args[0]!r} "
                                    "must be a positive finite number")
                f, m, l_ = _si(p21, margs[1], depth + 1)
                return float(v) * f, m, l_
        raise UnitError(f"{p21.path}: entity #{ref.id}: conversion-based unit {args[0] if args else ''!r} without "
                        "its measure")
    if "DERIVED_UNIT" in rec and rec["DERIVED_UNIT"] and isinstance(rec["DERIVED_UNIT"][0], tuple):
        factor, mass, length = 1.0, 0.0, 0.0
        for el in rec["DERIVED_UNIT"][0]:
            e = p21.get(el).get("DERIVED_UNIT_ELEMENT") if isinstance(el, Ref) else None
            if not e or len(e) < 2 or not isinstance(e[1], (int, float)):
                raise UnitError(f"{p21.path}: entity #{ref.id}: a derived unit element that is not (unit, exponent)")
            f, m, l_ = _si(p21, e[0], depth + 1)
            factor *= f ** float(e[1])
            mass += m * float(e[1])
            length += l_ * float(e[1])
        if mass != round(mass) or length != round(length):
            raise UnitError(f"{p21.path}: entity #{ref.id}: a unit with fractional powers")
        return factor, int(round(mass)), int(round(length))
    kind = next(iter(rec), "nothing")
    raise UnitError(f"{p21.path}: entity #{ref.id}: {kind} is no unit of mass or length")


def density_factor(p21: Part21, unit) -> float:
    """kg/m³ per unit of a density (a derived unit of mass / length³), or UnitError naming it."""
    f, m, l_ = _si(p21, unit)
    if (m, l_) != (1, -3):
        where = f"entity #{unit.id}" if isinstance(unit, Ref) else "its unit"
        raise UnitError(f"{p21.path}: {where}: the density's unit is mass^{m} · length^{l_}, not mass / length³")
    return f


def _density(p21: Part21, items) -> tuple[float | None, str]:
    for it in items or ():
        rec = p21.get(it) if isinstance(it, Ref) else {}
        a = rec.get("MEASURE_REPRESENTATION_ITEM")
        if not a or len(a) < 3:
            continue
        value = a[1].args[0] if isinstance(a[1], Typed) and a[1].args else a[1]
        if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            return None, f"{p21.path}: entity #{it.id}: the density {value!r} is not a positive number"
        try:
            return float(value) * density_factor(p21, a[2]), ""
        except UnitError as exc:
            return None, str(exc)
    return None, ""


def _name(p21: Part21, items) -> str | None:
    for it in items or ():
        rec = p21.get(it) if isinstance(it, Ref) else {}
        a = rec.get("DESCRIPTIVE_REPRESENTATION_ITEM")
        if a:
            text = str(a[0] or "").strip() or str(a[1] if len(a) > 1 else "").strip()
            if text:
                return text
    return None


def _targets(st: Structure, ref, made_from: dict[int, list[int]]) -> list[tuple[int | None, int | None]]:
    """(product definition, solid item) pairs a material attached at ``ref`` applies to."""
    p21 = st.p21
    if not isinstance(ref, Ref):
        return []
    rec = p21.get(ref)
    if "PRODUCT_DEFINITION_SHAPE" in rec:
        d = st.pds_definition(ref.id)
        if d is None:
            return []
        drec = p21.get(d)
        if "NEXT_ASSEMBLY_USAGE_OCCURRENCE" in drec:
            child = st.nauos.get(d, (None, None, ""))[1]
            return [(child, None)] if child is not None else []
        return _targets(st, Ref(d), made_from)
    if "PRODUCT_DEFINITION" in rec or any(k.endswith("PRODUCT_DEFINITION") for k in rec):
        return [(pd, None) for pd in made_from.get(ref.id, [ref.id])]
    if any(k.endswith("SHAPE_ASPECT") for k in rec):
        pd = st.aspect_pd(ref.id)
        items, _ = st.aspect_items(ref.id)
        if items.solids:
            return [(pd, s) for s in items.solids]
        return [(pd, None)] if pd is not None else []
    if any(k in rec for k in ("MANIFOLD_SOLID_BREP", "BREP_WITH_VOIDS", "SHELL_BASED_SURFACE_MODEL")):
        return [(st.item_owner(ref.id), ref.id)]
    return []


def file_materials(p21: Part21) -> list[FileMaterial]:
    """Every material of the file, one per place it is attached (name and density together)."""
    st = Structure(p21)
    made_from: dict[int, list[int]] = {}  # raw material's PD → the PDs made from it
    for i in p21.of_type("MAKE_FROM_USAGE_OPTION"):
        a = p21.get(i).get("MAKE_FROM_USAGE_OPTION") or ()
        if len(a) >= 5 and isinstance(a[3], Ref) and isinstance(a[4], Ref):
            made_from.setdefault(a[4].id, []).append(a[3].id)
    reps: dict[int, list] = {}
    for kind in ("PROPERTY_DEFINITION_REPRESENTATION", "MATERIAL_PROPERTY_REPRESENTATION"):
        for i in p21.of_type(kind):
            a = p21.get(i).get(kind) or ()
            if len(a) >= 2 and isinstance(a[0], Ref):
                reps.setdefault(a[0].id, []).append(a[1])
    found: dict[tuple, dict] = {}

    def at(target) -> dict:
        return found.setdefault(target, {"name": None, "density": None, "problem": "", "source": []})

    for kind in ("PROPERTY_DEFINITION", "MATERIAL_PROPERTY"):
        for i in p21.of_type(kind):
            try:
                a = p21.get(i).get(kind) or p21.get(i).get("PROPERTY_DEFINITION") or ()
                name, what = _norm(a[0] if a else ""), _norm(a[1] if len(a) > 1 else "")
                if kind == "PROPERTY_DEFINITION" and name not in MATERIAL_PROPERTY:
                    continue
                targets = _targets(st, a[2] if len(a) > 2 else None, made_from)
                for rep_ref in reps.get(i, []):
                    rep = p21.get(rep_ref)
                    rkey = next((k for k in rep if k.endswith("REPRESENTATION")), None)
                    if rkey is None:
                        continue
                    rname = _norm(rep[rkey][0]) if rep[rkey] else ""
                    items = rep[rkey][1] if len(rep[rkey]) > 1 else ()
                    for t in targets:
                        m = at(t)
                        if rname in DENSITY_NAMES or what in DENSITY_NAMES:
                            d, problem = _density(p21, items)
                            m["density"] = d if d is not None else m["density"]
                            m["problem"] = problem or m["problem"]
                            m["source"].append(f"#{i} {kind}({a[0]!r}, {a[1]!r})")
                        elif rname in NAME_NAMES or what in NAME_NAMES:
                            m["name"] = _name(p21, items) or m["name"]
                            m["source"].append(f"#{i} {kind}({a[0]!r}, {a[1]!r})")
            except MALFORMED:
                continue
    for i in p21.of_type("MATERIAL_DESIGNATION"):
        a = p21.get(i).get("MATERIAL_DESIGNATION") or ()
        if not a:
            continue
        defs = a[1] if len(a) > 1 and isinstance(a[1], tuple) else (a[1],) if len(a) > 1 else ()
        for d in defs:
            for t in _targets(st, d, made_from):
                m = at(t)
                m["name"] = m["name"] or str(a[0])
                m["source"].append(f"#{i} MATERIAL_DESIGNATION({a[0]!r})")
    return [FileMaterial(pd, item, m["name"], m["density"], "; ".join(dict.fromkeys(m["source"])), m["problem"])
            for (pd, item), m in found.items()]


__all__ = ["FileMaterial", "density_factor", "file_materials", "label"]

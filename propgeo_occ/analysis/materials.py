"""Which material each body is made of: the file's own (:mod:`~propgeo_occ.stepfile.materials`),
then a material map the user gives (``--materials FILE``: TOML or CSV; from the API a mapping or a
callable), which overrides the file or, with ``fill``, only fills what the file lacks.

A map assigns densities by product name, by occurrence path (a glob over
``root/usage/.../product``) or by material name, each with its unit::

    density_unit = "g/cm^3"          # the default unit of the numbers below (default kg/m^3)

    [products]                       # product name or occurrence path (glob) -> density
    "bolt" = 7.85
    "nut-bolt-assembly_*/nut_*" = { density = 8.0, name = "brass" }

    [materials]                      # the file's material name -> density
    "ABS Plastic" = "1.05 g/cm^3"    # a number with its own unit

A CSV map has the columns ``match, density, unit, name`` (``match``: ``product:GLOB``,
``material:NAME``, or a glob of the product or occurrence path); ``unit`` and ``name`` may be empty.
Rules are tried in the order written: occurrence paths and products first, then material names."""

from __future__ import annotations

import csv
import fnmatch
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from ..errors import PropgeoError

MASS_KG = {"kg": 1.0, "g": 1e-3, "t": 1e3, "lb": 0.45359237, "oz": 0.028349523125}
LENGTH_M = {"m": 1.0, "dm": 0.1, "cm": 1e-2, "mm": 1e-3, "in": 0.0254, "ft": 0.3048, "um": 1e-6}
MASS_UNITS = ("kg", "g", "lb")


class MaterialError(PropgeoError):
    """A material map that cannot be read (named with its file and line or key)."""


def density_unit(text: str) -> float:
    """kg/m³ per unit of ``text``: ``kg/m^3``, ``g/cm^3``, ``lb/in^3``, ``kg/m3``, ``g/cc``."""
    t = text.strip().replace("³", "^3").replace(" ", "").lower()
    if t in ("g/cc", "g/ml"):
        t = "g/cm^3"
    m = re.fullmatch(r"([a-z]+)/([a-z]+)\^?3", t)
    if not m or m.group(1) not in MASS_KG or m.group(2) not in LENGTH_M:
        raise MaterialError(f"{text!r} is not a density unit (mass/length^3 with mass in {', '.join(MASS_KG)} "
                            f"and length in {', '.join(LENGTH_M)})")
    return MASS_KG[m.group(1)] / LENGTH_M[m.group(2)] ** 3


def _density(value, unit: float, where: str) -> float:
    """kg/m³ of a map entry: a number (in ``unit``), ``"7.85 g/cm^3"``, or {density, unit}."""
    if isinstance(value, Mapping):
        if "density" not in value:
            raise MaterialError(f"{where}: a table needs a 'density'")
        u = density_unit(value["unit"]) if value.get("unit") else unit
        return _density(value["density"], u, where)
    if isinstance(value, str):
        parts = value.strip().split(None, 1)
        try:
            number = float(parts[0])
        except (ValueError, IndexError):
            raise MaterialError(f"{where}: {value!r} is not a density") from None
        return _density(number, density_unit(parts[1]) if len(parts) > 1 else unit, where)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0 or value == float("inf"):
        raise MaterialError(f"{where}: the density {value!r} must be a positive finite number")
    return float(value) * unit


@dataclass(frozen=True, slots=True)
class Rule:
    kind: str  # "product" (name or occurrence path glob) or "material" (name)
    pattern: str
    density: float  # kg/m³
    name: str | None
    where: str  # the map's file and key or line


@dataclass(frozen=True, slots=True)
class Material:
    """The material a body is made of. density: kg/m³ (None: unknown, ``problem`` says why when
    the file gave one we cannot read); source: 'file' or 'map'; detail: the entities or the rule."""

    name: str | None
    density: float | None
    source: str
    detail: str = ""
    problem: str = ""

    def to_dict(self) -> dict:
        return {"name": self.name, "density": self.density, "density_unit": "kg/m^3", "source": self.source,
                "detail": self.detail, **({"problem": self.problem} if self.problem else {})}


@dataclass(frozen=True)
class MaterialMap:
    """Rules from a file or a mapping; or a callable ``(product, path, material_name) -> density
    in kg/m³ or None``. ``fill``: apply only to bodies the file gives no density."""

    rules: tuple[Rule, ...] = ()
    call: Callable | None = None
    fill: bool = False
    source: str = ""

    def lookup(self, product: str, path: str, material: str | None) -> Material | None:
        if self.call is not None:
            d = self.call(product, path, material)
            if d is None:
                return None
            return Material(material, _density(d, 1.0, "the material callable"), "map", "the material callable")
        for r in self.rules:
            if r.kind == "product" and (fnmatch.fnmatchcase(product, r.pattern) or fnmatch.fnmatchcase(path, r.pattern)):
                return Material(r.name or material, r.density, "map", r.where)
        for r in self.rules:
            if r.kind == "material" and material is not None and material.strip().lower() == r.pattern.strip().lower():
                return Material(r.name or material, r.density, "map", r.where)
        return None


def _rules_from(data: Mapping, where: str) -> tuple[Rule, ...]:
    unit = density_unit(data["density_unit"]) if data.get("density_unit") else 1.0
    unknown = set(data) - {"density_unit", "products", "materials"}
    if unknown:
        raise MaterialError(f"{where}: unknown keys {sorted(unknown)} (known: density_unit, products, materials)")
    rules = []
    for kind, key in (("product", "products"), ("material", "materials")):
        table = data.get(key) or {}
        if not isinstance(table, Mapping):
            raise MaterialError(f"{where}: [{key}] must be a table of name = density")
        for pattern, value in table.items():
            name = value.get("name") if isinstance(value, Mapping) else None
            rules.append(Rule(kind, str(pattern), _density(value, unit, f"{where}: [{key}] {pattern!r}"), name,
                              f"{where}: [{key}] {pattern!r}"))
    return tuple(rules)


def load_material_map(source, *, fill: bool = False) -> MaterialMap:
    """A map from a TOML or CSV file, a mapping (as the TOML's tables), or a callable."""
    if callable(source):
        return MaterialMap(call=source, fill=fill, source="a callable")
    if isinstance(source, Mapping):
        return MaterialMap(_rules_from(source, "the material mapping"), fill=fill, source="a mapping")
    path = Path(source)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise MaterialError(f"{path}: cannot read the material map ({getattr(exc, 'strerror', None) or exc})") from None
    if path.suffix.lower() == ".csv":
        return MaterialMap(_csv_rules(path, text), fill=fill, source=str(path))
    import tomllib

    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise MaterialError(f"{path}: not a TOML material map ({exc})") from None
    return MaterialMap(_rules_from(data, str(path)), fill=fill, source=str(path))


def _csv_rules(path: Path, text: str) -> tuple[Rule, ...]:
    rows = list(csv.DictReader(text.splitlines()))
    if not rows or not {"match", "density"} <= set(rows[0]):
        raise MaterialError(f"{path}: a CSV material map needs the columns match, density (and unit, name)")
    rules = []
    for k, r in enumerate(rows, start=2):
        where = f"{path}: line {k}"
        match = (r.get("match") or "").strip()
        kind, _, pattern = match.partition(":") if match.split(":", 1)[0] in ("product", "material") else ("product", "", match)
        if not pattern:
            raise MaterialError(f"{where}: an empty match")
        unit = density_unit(r["unit"]) if (r.get("unit") or "").strip() else 1.0
        try:
            value = float(r["density"])
        except (TypeError, ValueError):
            raise MaterialError(f"{where}: the density {r.get('density')!r} is not a number") from None
        rules.append(Rule(kind, pattern, _density(value, unit, where), (r.get("name") or "").strip() or None, where))
    return tuple(rules)


def assign(products: list[tuple[str, str]], file_materials: list, materials: MaterialMap | None) -> list[Material | None]:
    """A material per body: ``products`` (product name, occurrence path) per body,
    ``file_materials`` the file's material per body (stepfile FileMaterial or None)."""
    out: list[Material | None] = []
    for (product, path), fm in zip(products, file_materials):
        own = None
        if fm is not None:
            own = Material(fm.name, fm.density, "file", fm.source, fm.problem)
        if materials is not None and not (materials.fill and own is not None and own.density is not None):
            mapped = materials.lookup(product, path, own.name if own is not None else None)
            if mapped is not None:
                own = mapped
        out.append(own)
    return out

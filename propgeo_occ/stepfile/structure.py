"""The product structure of a STEP file, read from its entity graph: products and their
definitions, assembly usages (NEXT_ASSEMBLY_USAGE_OCCURRENCE), which product a geometric item
(a solid, a shell, a surface model) belongs to, and what a shape aspect stands for.

The validation properties (:mod:`.validation`) name their targets by these entities; the model
OCCT reads carries the entity ids of its bodies and faces (:mod:`propgeo_occ.occ.step_read`), so
the two meet on ids, never on names or coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

from .part21 import Part21, Ref, attributes

SOLID_TYPES = ("MANIFOLD_SOLID_BREP", "BREP_WITH_VOIDS", "FACETED_BREP")
SURFACE_MODEL_TYPES = ("SHELL_BASED_SURFACE_MODEL", "FACE_BASED_SURFACE_MODEL")
SHELL_TYPES = ("OPEN_SHELL", "CLOSED_SHELL", "CONNECTED_FACE_SET")
FACE_TYPES = ("ADVANCED_FACE", "FACE_SURFACE")
CURVE_TYPES = ("GEOMETRIC_CURVE_SET", "GEOMETRIC_SET", "EDGE_CURVE", "TRIMMED_CURVE", "B_SPLINE_CURVE_WITH_KNOTS",
               "POLYLINE", "LINE", "CIRCLE", "COMPOSITE_CURVE", "SHELL_BASED_WIREFRAME_MODEL", "EDGE_BASED_WIREFRAME_MODEL")
POINT_TYPES = ("CARTESIAN_POINT", "POINT_ON_CURVE", "POINT_ON_SURFACE", "VERTEX_POINT")
ASPECT_TYPES = ("SHAPE_ASPECT", "COMPOSITE_SHAPE_ASPECT", "COMPOSITE_GROUP_SHAPE_ASPECT", "DATUM_FEATURE", "DATUM",
                "DIMENSIONAL_LOCATION_WITH_PATH", "CONTINUOUS_SHAPE_ASPECT", "ALL_AROUND_SHAPE_ASPECT",
                "BETWEEN_SHAPE_ASPECT", "CENTRE_OF_SYMMETRY", "DATUM_TARGET", "PLACED_DATUM_TARGET_FEATURE")


def _kind(rec: dict, names) -> str | None:
    return next((k for k in rec if k in names), None)


@dataclass(frozen=True, slots=True)
class Items:
    """What a shape aspect (or a representation) stands for: geometric items by class."""

    solids: tuple[int, ...] = ()
    surface_models: tuple[int, ...] = ()  # surface models and open shells (a body of its own)
    faces: tuple[int, ...] = ()
    curves: tuple[int, ...] = ()
    points: tuple[int, ...] = ()
    other: tuple[int, ...] = ()

    @property
    def empty(self) -> bool:
        return not (self.solids or self.surface_models or self.faces or self.curves or self.points or self.other)

    def merged(self, o: "Items") -> "Items":
        return Items(*(tuple(dict.fromkeys(a + b)) for a, b in zip(
            (self.solids, self.surface_models, self.faces, self.curves, self.points, self.other),
            (o.solids, o.surface_models, o.faces, o.curves, o.points, o.other))))


class Structure:
    """Lazy indexes over one Part 21 file."""

    def __init__(self, p21: Part21):
        self.p21 = p21

    # --- reverse references -----------------------------------------------------------------
    def users(self, ident: int, types) -> list[int]:
        """Instances of one of ``types`` that reference ``ident``."""
        out = []
        for r in self.p21.referrers(ident):
            if _kind(self.p21.get(r), types):
                out.append(r)
        return out

    # --- products ---------------------------------------------------------------------------
    def product_name(self, pd: int) -> str:
        """The PRODUCT name (else its id) of a PRODUCT_DEFINITION."""
        rec = self.p21.get(pd).get("PRODUCT_DEFINITION")
        if not rec or not isinstance(rec[2], Ref):
            return f"#{pd}"
        form = self.p21.get(rec[2])
        f = form.get("PRODUCT_DEFINITION_FORMATION") or form.get("PRODUCT_DEFINITION_FORMATION_WITH_SPECIFIED_SOURCE")
        prod = self.p21.get(f[2]).get("PRODUCT") if f and isinstance(f[2], Ref) else None
        return str((prod[1] or prod[0]) if prod else f"#{pd}")

    def pds_definition(self, pds: int) -> int | None:
        """What a PRODUCT_DEFINITION_SHAPE defines (a PRODUCT_DEFINITION or a NAUO)."""
        args = self.p21.get(pds).get("PRODUCT_DEFINITION_SHAPE")
        return args[2].id if args and isinstance(args[2], Ref) else None

    @cached_property
    def nauos(self) -> dict[int, tuple[int, int, str]]:
        """NAUO id → (relating PD, related PD, its name)."""
        out = {}
        for i in self.p21.of_type("NEXT_ASSEMBLY_USAGE_OCCURRENCE"):
            a = self.p21.get(i).get("NEXT_ASSEMBLY_USAGE_OCCURRENCE")
            if a and len(a) >= 5 and isinstance(a[3], Ref) and isinstance(a[4], Ref):
                out[i] = (a[3].id, a[4].id, str(a[1] or a[0] or f"#{i}"))  # (relating, related, name)
        return out

    def children(self, pd: int) -> list[int]:
        """The NAUOs whose relating product definition is ``pd`` (its direct children)."""
        return [n for n, (parent, _, _) in self.nauos.items() if parent == pd]

    @cached_property
    def roots(self) -> list[int]:
        """Product definitions that are used in no assembly."""
        used = {child for _, child, _ in self.nauos.values()}
        pds = [i for i in self.p21.of_type("PRODUCT_DEFINITION") if "PRODUCT_DEFINITION" in self.p21.get(i)]
        return [i for i in pds if i not in used]

    def occurrence_path(self, names: tuple[str, ...], known: tuple = (), ordinals: tuple = ()) -> tuple[int | None, tuple]:
        """(root PD, the NAUO of each level) of an instance OCCT names by ``names`` (the root
        product's name, then each usage's). A usage is the NAUO under the current product
        whose id, name or description is the level's name; among same-named ones the one
        OCCT's transfer remembered (``known``, per level) or else the ``ordinals``-th in file
        order (OCCT lists an assembly's components in file order). A level that names no
        usage (OCCT's own sub-shape of a part) is None and keeps the product."""
        roots = self.roots
        root = roots[0] if len(roots) == 1 else next(
            (r for r in roots if self.product_name(r) == (names[0] if names else None)), None)
        path: list[int | None] = []
        pd = root
        for k, name in enumerate(names[1:]):
            hint = known[k] if k < len(known) and known[k] in self.nauos else None
            if pd is None:
                path.append(hint)
                pd = self.nauos[hint][1] if hint is not None else None
                continue
            under = self.children(pd)
            cands = [n for n in under if name in self._nauo_names(n)]
            if hint is not None and hint in under:
                cands = [hint]
            elif len(cands) > 1:
                j = ordinals[k] if k < len(ordinals) else None
                cands = [sorted(cands)[j]] if j is not None and j < len(cands) else []
            if not cands:
                path.append(None)
                if under and hint is None and not any(name in self._nauo_names(n) for n in under):
                    continue  # OCCT's own level (a part's sub-shape): same product
                pd = None
                continue
            path.append(cands[0])
            pd = self.nauos[cands[0]][1]
        return root, tuple(path)

    def _nauo_names(self, n: int) -> tuple[str, ...]:
        a = self.p21.get(n).get("NEXT_ASSEMBLY_USAGE_OCCURRENCE") or ()
        return tuple(str(x) for x in a[:3] if x)

    @cached_property
    def _shape_owner(self) -> dict[int, int]:
        """shape representation id → the PRODUCT_DEFINITION it is the shape of (through
        SHAPE_DEFINITION_REPRESENTATION and, for representations related to another,
        SHAPE_REPRESENTATION_RELATIONSHIP)."""
        owner: dict[int, int] = {}
        for i in self.p21.of_type("SHAPE_DEFINITION_REPRESENTATION"):
            a = self.p21.get(i).get("SHAPE_DEFINITION_REPRESENTATION")
            if not a or not isinstance(a[0], Ref) or not isinstance(a[1], Ref):
                continue
            target = self.pds_definition(a[0].id)
            if target is not None and "PRODUCT_DEFINITION" in self.p21.get(target):
                owner[a[1].id] = target
        # representations related to an owned one (the CAD system's B-rep representation
        # beside the product's shape representation), followed transitively
        links: list[tuple[int, int]] = []
        related = set(self.p21.of_type("SHAPE_REPRESENTATION_RELATIONSHIP"))
        related.update(self.p21.of_type("REPRESENTATION_RELATIONSHIP"))
        for i in sorted(related):  # the relationships among representations
            rec = self.p21.get(i)
            if "REPRESENTATION_RELATIONSHIP_WITH_TRANSFORMATION" in rec:
                continue  # an assembly placement between two products' shapes: no ownership
            for k, a in rec.items():
                if k in ("SHAPE_REPRESENTATION_RELATIONSHIP", "REPRESENTATION_RELATIONSHIP") and len(a) >= 4 \
                        and isinstance(a[2], Ref) and isinstance(a[3], Ref):
                    links.append((a[2].id, a[3].id))
        changed = True
        while changed and links:
            changed = False
            for r1, r2 in links:
                for x, y in ((r1, r2), (r2, r1)):
                    if x in owner and y not in owner:
                        owner[y] = owner[x]
                        changed = True
        return owner

    def item_owner(self, item: int) -> int | None:
        """The PRODUCT_DEFINITION a geometric item (solid, shell, surface model) is the shape of."""
        for rep in self.p21.referrers(item):
            pd = self._shape_owner.get(rep)
            if pd is not None:
                return pd
        return None

    # --- what an aspect or representation stands for -----------------------------------------
    def classify(self, ids, depth: int = 0) -> Items:
        """Geometric items by class; a representation or a set stands for its items."""
        out = Items()
        for i in ids:
            rec = self.p21.get(i)
            if not rec or depth > 6:
                continue
            if _kind(rec, SOLID_TYPES):
                out = out.merged(Items(solids=(i,)))
            elif _kind(rec, SURFACE_MODEL_TYPES) or "OPEN_SHELL" in rec:
                out = out.merged(Items(surface_models=(i,)))
            elif "CLOSED_SHELL" in rec:
                out = out.merged(Items(surface_models=(i,)))
            elif _kind(rec, FACE_TYPES):
                out = out.merged(Items(faces=(i,)))
            elif _kind(rec, CURVE_TYPES):
                out = out.merged(Items(curves=(i,)))
            elif _kind(rec, POINT_TYPES):
                out = out.merged(Items(points=(i,)))
            else:
                rep = next((k for k in rec if k.endswith("REPRESENTATION")), None)
                if rep and len(rec[rep]) >= 2 and isinstance(rec[rep][1], tuple):
                    out = out.merged(self.classify([r.id for r in rec[rep][1] if isinstance(r, Ref)], depth + 1))
                elif "AXIS2_PLACEMENT_3D" not in rec:
                    out = out.merged(Items(other=(i,)))
        return out

    @cached_property
    def _gisu(self) -> dict[int, list[int]]:
        items: dict[int, list[int]] = {}
        for i in self.p21.of_type("GEOMETRIC_ITEM_SPECIFIC_USAGE"):
            a = self.p21.get(i).get("GEOMETRIC_ITEM_SPECIFIC_USAGE")
            if a and len(a) >= 5 and isinstance(a[2], Ref) and isinstance(a[4], Ref):
                items.setdefault(a[2].id, []).append(a[4].id)
        for i in self.p21.of_type("ITEM_IDENTIFIED_REPRESENTATION_USAGE"):
            a = self.p21.get(i).get("ITEM_IDENTIFIED_REPRESENTATION_USAGE")
            if a and len(a) >= 5 and isinstance(a[2], Ref):
                its = a[4] if isinstance(a[4], tuple) else (a[4],)
                items.setdefault(a[2].id, []).extend(r.id for r in its if isinstance(r, Ref))
        return items

    @cached_property
    def _members(self) -> dict[int, list[int]]:
        out: dict[int, list[int]] = {}
        for i in self.p21.of_type("SHAPE_ASPECT_RELATIONSHIP"):
            a = self.p21.get(i).get("SHAPE_ASPECT_RELATIONSHIP")
            if a and len(a) >= 4 and isinstance(a[2], Ref) and isinstance(a[3], Ref):
                out.setdefault(a[2].id, []).append(a[3].id)
        return out

    def aspect_pd(self, aspect: int) -> int | None:
        """The PRODUCT_DEFINITION an aspect belongs to (its of_shape's definition)."""
        rec = self.p21.get(aspect)
        if not (_kind(rec, ASPECT_TYPES) or any(k.endswith("SHAPE_ASPECT") for k in rec)):
            return None
        # a complex aspect (COMPOSITE_SHAPE_ASPECT() DATUM_FEATURE() SHAPE_ASPECT(...)) carries its
        # attributes on the SHAPE_ASPECT partial, wherever that stands
        args = attributes(rec, "SHAPE_ASPECT")
        if len(args) < 3 or not isinstance(args[2], Ref):
            return None
        target = self.pds_definition(args[2].id)
        return target if target is not None and "PRODUCT_DEFINITION" in self.p21.get(target) else None

    def aspect_items(self, aspect: int) -> tuple[Items, str]:
        """(items, how they were found) of a shape aspect: the items named through
        GEOMETRIC_ITEM_SPECIFIC_USAGE (or ITEM_IDENTIFIED_REPRESENTATION_USAGE), its members'
        (composite aspects), and the representations given to it through a PROPERTY_DEFINITION
        and a SHAPE_DEFINITION_REPRESENTATION (CAx-IF's 'shape for solid data with which
        properties are associated')."""
        seen, todo, ids, how = set(), [aspect], [], []
        while todo:
            a = todo.pop()
            if a in seen:
                continue
            seen.add(a)
            todo += self._members.get(a, [])
            if self._gisu.get(a):
                ids += self._gisu[a]
                how.append("item usage")
            for pd in self.users(a, ("PROPERTY_DEFINITION",)):
                if "validation property" in str(self.p21.get(pd)["PROPERTY_DEFINITION"][0]).lower().replace("_", " "):
                    continue  # the validation properties themselves, not the aspect's shape
                for sdr in self.users(pd, ("SHAPE_DEFINITION_REPRESENTATION",)):
                    args = self.p21.get(sdr)["SHAPE_DEFINITION_REPRESENTATION"]
                    if len(args) >= 2 and isinstance(args[1], Ref):
                        ids.append(args[1].id)
                        how.append("shape definition representation")
        return self.classify(ids), " and ".join(dict.fromkeys(how))

    def surface_model_shells(self, sm: int) -> list[int]:
        """The shells of a surface model (OCCT reads a surface model as its shells)."""
        rec = self.p21.get(sm)
        k = _kind(rec, SURFACE_MODEL_TYPES)
        if not k:
            return [sm]
        return [r.id for r in rec[k][1] if isinstance(r, Ref)] if len(rec[k]) > 1 else []

    def solid_faces(self, solid: int) -> list[int]:
        """The face ids of a solid, shell or surface model."""
        rec = self.p21.get(solid)
        if _kind(rec, FACE_TYPES):
            return [solid]
        shell = _kind(rec, SHELL_TYPES)
        if shell:
            return [f.id for f in rec[shell][1] if isinstance(f, Ref)]
        out = []
        if "MANIFOLD_SOLID_BREP" in rec:
            out += self.solid_faces(rec["MANIFOLD_SOLID_BREP"][1].id)
        if "BREP_WITH_VOIDS" in rec:
            for r in (rec["BREP_WITH_VOIDS"][1], *rec["BREP_WITH_VOIDS"][2]):
                out += self.solid_faces(r.id)
        k = _kind(rec, SURFACE_MODEL_TYPES)
        if k:
            for r in rec[k][1]:
                out += self.solid_faces(r.id)
        return out


def label_strings(p21: Part21) -> dict[int, tuple[str, ...]]:
    """The string parameters (id, name, description) of the products and assembly usages whose
    decoded text is not plain ASCII: the ones OCCT may decode otherwise when it names its labels."""
    out: dict[int, tuple[str, ...]] = {}
    for kind in ("PRODUCT", "NEXT_ASSEMBLY_USAGE_OCCURRENCE"):
        for i in p21.of_type(kind):
            args = p21.get(i).get(kind) or ()
            strings = tuple(a if isinstance(a, str) else "" for a in args[:3])
            if not all(x.isascii() for x in strings):
                out[i] = strings
    return out


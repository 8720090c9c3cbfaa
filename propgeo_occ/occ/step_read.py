"""Reading a STEP file into bodies: every solid, closed shell, open shell and free face of
every product, placed by its assembly locations, with product names; faces converted to our
trimmed NURBS faces. OCCT reads the geometry (in mm); our Part 21 reader supplies the file's
length unit and its validation properties."""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np


from ..errors import PropgeoError
from ..text import indexed
from ..brep import Solid, TrimmedFace
from .face_convert import face_as_trimmed
from .bounds import shape_diagonal
from .step_io import StepReadError, occt_text, quiet_occt, raise_if_out_of_memory, readable_by_occt

if TYPE_CHECKING:
    from OCP.TopoDS import TopoDS_Shape


@dataclass(frozen=True)
class Body:
    """One solid, shell or set of free faces of a product.

    kind: "solid", "closed shell" (no solid: treated as one), "open shell", "free faces".
    faces: our trimmed faces (mm); shape: the OCCT shape (mm), for OCCT's own numbers.
    diagnostics: problems met while converting (a face that could not be read ...).
    """

    name: str
    product: str
    kind: str
    faces: tuple[TrimmedFace, ...]
    shape: "TopoDS_Shape"
    diagnostics: tuple[str, ...] = ()
    approximated_faces: int = 0
    placement: np.ndarray | None = None  # (4, 4) the assembly placement applied (None: none); mm
    # what the file's entities say this body is (None where the file's entities could not be
    # followed): its solid / shell / surface model, each face's entity (conversion order), the
    # assembly usages (NAUO ids) from the root down to its product, and the placement of each
    # of those levels' products in the model (4 × 4, mm; the root's first)
    entity: int | None = None
    face_entities: tuple[int | None, ...] = ()
    occurrences: tuple[int | None, ...] = ()
    frames: tuple[np.ndarray, ...] = ()
    occurrence_names: tuple[str, ...] = ()  # the root product's name, then each usage's (as OCCT names them)
    occurrence_ordinals: tuple[int, ...] = ()  # per usage: how many same-named siblings come before it
    # the shape definition and part this body instances ("" when converted on its own): bodies
    # with one definition are one body moved by their placements
    definition: str = ""

    @property
    def has_volume(self) -> bool:
        return self.kind in ("solid", "closed shell")


def _label_name(label, names: dict[str, str] | None = None) -> str:
    """A label's name, as ISO 10303-21 decodes it (``names``: OCCT's decoding → ours)."""
    from OCP.TDataStd import TDataStd_Name

    if not label.IsAttribute(TDataStd_Name.GetID_s()):
        return ""
    attr = TDataStd_Name()
    label.FindAttribute(TDataStd_Name.GetID_s(), attr)
    name = attr.Get().ToExtString()
    return names.get(name, name) if names else name


def decoded_names(reader, ids: list[int] | None, strings: dict[int, tuple[str, ...]] | None) -> dict[str, str]:
    """OCCT's text of the names it gives labels → the same names as ISO 10303-21 decodes them.
    OCCT reads undeclared 8-bit bytes in a string as UTF-8 (a Latin-1 'é' becomes another
    character); ``strings`` holds our decoding of the string parameters of the instances that
    name labels (products, assembly usages), by id. Only the strings that differ, and only where
    one of OCCT's texts stands for one of ours."""
    from OCP.TCollection import TCollection_ExtendedString

    if not ids or not strings:
        return {}
    model = reader.StepModel()
    if model.NbEntities() != len(ids):
        return {}
    found: dict[str, set[str]] = {}
    for k, ident in enumerate(ids):
        ours = strings.get(ident)
        if ours is None:
            continue
        ent = model.Value(k + 1)  # OCCT's model holds the instances in file order
        for getter, mine in zip(("Id", "Name", "Description"), ours):
            get = getattr(ent, getter, None)
            text = get() if get is not None else None
            if text is None or not mine:
                continue
            theirs = TCollection_ExtendedString(text.String(), True).ToExtString()
            if theirs != mine:
                found.setdefault(theirs, set()).add(mine)
    return {theirs: next(iter(mine)) for theirs, mine in found.items() if len(mine) == 1}


_EDGE_KEYS = itertools.count(1)  # edge keys unique across conversions, so faces of several bodies never share one


def edge_keys(shape):
    """``edge -> int`` for the edges of ``shape``: equal for every use of one edge (same
    TShape and location), distinct from the keys of any other conversion."""
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp
    from OCP.TopTools import TopTools_IndexedMapOfShape

    emap = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_EDGE, emap)
    base = next(_EDGE_KEYS) << 32
    return lambda edge: base + emap.FindIndex(edge)


def _convert_faces(shape, body_name: str, size: float, numbered: bool = False):
    """The faces of ``shape`` converted (``numbered``: as (explorer number, face) pairs) and the
    problems met."""
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    faces, problems = [], []
    key = edge_keys(shape)
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    k = 0
    while exp.More():
        k += 1
        where = f"face {k} of {body_name}"
        try:
            face = face_as_trimmed(TopoDS.Face_s(exp.Current()), name=where, size=size, edge_key=key)
            faces.append((k, face) if numbered else face)
        except PropgeoError as exc:
            problems.append(str(exc))
        except Exception as exc:  # OCCT raises Standard_Failure subclasses
            raise_if_out_of_memory(exc, where)
            problems.append(f"{where}: OCCT failed to convert it ({type(exc).__name__}: {exc})")
        exp.Next()
    return tuple(faces), tuple(problems)


class EntityIndex:
    """OCCT's shapes back to the file's entity ids: its transfer keeps, for each shape it made,
    the entity it made it from, and its model holds the entities in file order, as our Part 21
    reader does (so the k-th entity is ``ids[k]``). Without that correspondence (a count that
    differs), every lookup gives None."""

    def __init__(self, reader, ids: list[int] | None):
        self.tr = reader.WS().TransferReader()
        model = reader.StepModel()
        self.ids = ids if ids is not None and model.NbEntities() == len(ids) else None
        self._model = model
        self._by_hash: dict | None = None

    def _results(self) -> dict:
        """The shapes the transfer made from representation items (faces, shells, solids ...),
        by their hash (TShape and location: orientation aside), with the entity's number in the
        model, in the transfer's order: one pass over the transfer (STEPConstruct.FindShape,
        ~1 µs an entity), where OCCT's EntityFromShapeResult walks all of it for each shape."""
        if self._by_hash is None:
            from OCP.STEPConstruct import STEPConstruct
            from OCP.StepRepr import StepRepr_RepresentationItem

            tp, m = self.tr.TransientProcess(), self._model
            # the model's entities by identity (pybind gives one wrapper per entity while it
            # lives; the model's own Number() gives 0 through OCP)
            self._number = {m.Value(i): i for i in range(1, m.NbEntities() + 1)}
            out: dict = {}
            for j in range(1, tp.NbMapped() + 1):
                ent = tp.Mapped(j)
                if isinstance(ent, StepRepr_RepresentationItem):
                    shape = STEPConstruct.FindShape_s(tp, ent)
                    if not shape.IsNull():
                        out.setdefault(hash(shape), []).append((shape, self._number.get(ent, 0)))
            self._by_hash = out
        return self._by_hash

    def of(self, shape) -> int | None:
        """The file id of the entity ``shape`` was made from, as OCCT's
        ``EntityFromShapeResult(shape, 1)`` finds it: a face from the map of representation
        items (the first result equal to it, same orientation too, else the last that is the
        same shape); a body or an assembly component (a few a file, and possibly made from a
        representation rather than an item) is asked of OCCT."""
        from OCP.TopAbs import TopAbs_FACE

        if self.ids is None or shape is None or shape.IsNull():
            return None
        try:
            k = None
            if shape.ShapeType() == TopAbs_FACE:  # many: from the map (bodies, few, as OCCT says)
                found = self._results().get(hash(shape), ())
                k = next((n for sh, n in found if sh.IsEqual(shape)), None)
                if k is None:
                    k = next((n for sh, n in reversed(found) if sh.IsSame(shape)), None)
            if k is None:
                self._results()
                ent = self.tr.EntityFromShapeResult(shape, 1)
                k = self._number.get(ent) if ent is not None else None
        except Exception:  # OCCT raises Standard_Failure subclasses
            return None
        return self.ids[k - 1] if k else None


def _parts(shape) -> list[tuple[str, object]]:
    """The bodies of a shape, in order: its solids, its shells outside solids (closed or open),
    and its faces outside shells together as one compound of free faces."""
    from OCP.BRep import BRep_Builder, BRep_Tool
    from OCP.TopAbs import TopAbs_FACE, TopAbs_SHELL, TopAbs_SOLID
    from OCP.TopoDS import TopoDS_Compound

    parts = [("solid", s) for s in _explore(shape, TopAbs_SOLID)]
    parts += [("closed shell" if BRep_Tool.IsClosed_s(s) else "open shell", s)
              for s in _explore(shape, TopAbs_SHELL, TopAbs_SOLID)]
    free = _explore(shape, TopAbs_FACE, TopAbs_SHELL)
    if free:
        comp = TopoDS_Compound()
        b = BRep_Builder()
        b.MakeCompound(comp)
        for f in free:
            b.Add(comp, f)
        parts.append(("free faces", comp))
    return parts


def _explore(shape, what, avoid=None) -> list:
    from OCP.TopExp import TopExp_Explorer

    exp = TopExp_Explorer(shape, what) if avoid is None else TopExp_Explorer(shape, what, avoid)
    out = []
    while exp.More():
        out.append(exp.Current())
        exp.Next()
    return out


@dataclass
class _Definition:
    """One shape definition of an assembly converted once, in its own frame: per part (in
    :func:`_parts` order) the converted faces with their explorer numbers, the problems, and the
    name they were converted under (every instance renames them to its own)."""

    size: float
    parts: list[tuple[tuple[tuple[int, TrimmedFace], ...], tuple[str, ...], str]]


def _part_names(parts, product: str) -> list[str]:
    """The bodies' names of a shape's parts: the product, the kind and its count."""
    count: dict[str, int] = {}
    names = []
    for kind, _ in parts:
        count[kind] = count.get(kind, 0) + 1
        names.append(f"{product or 'unnamed'} {kind} {count[kind]}")
    return names


def _instance_faces(part, name: str, matrix: np.ndarray | None) -> tuple[tuple[TrimmedFace, ...], tuple[str, ...]]:
    """A definition's converted part as one instance has it: moved by its placement (exact, on
    control points), named after the instance, its edges keyed apart from every other instance."""
    numbered, problems, first = part
    faces = tuple(f for _, f in numbered)
    if matrix is not None and faces:
        faces = Solid(faces, name).transformed(matrix[:3, :3], matrix[:3, 3]).faces
    base = next(_EDGE_KEYS) << 32
    faces = tuple(dataclasses.replace(f, name=f"face {k} of {name}",
                                      coedges=tuple(dataclasses.replace(c, edge=base + (c.edge & 0xFFFFFFFF)) for c in f.coedges))
                  for (k, _), f in zip(numbered, faces))
    return faces, tuple(x.replace(first, name) for x in problems)


def _bodies_of(shape, product: str, out: list, placement: np.ndarray | None = None, index: EntityIndex | None = None,
               origin=None, occurrences: tuple = (), frames: tuple = (), names: tuple = (), ordinals: tuple = (),
               definitions: dict | None = None, key: str | None = None) -> None:
    """The bodies of ``shape`` (``origin``: the same shape without the assembly placement). With
    ``definitions`` and ``key``, a definition met before is not converted again: its faces are
    moved to this instance (a rigid placement; any other converts afresh)."""
    rigid = placement is None or (np.allclose(placement[:3, :3] @ placement[:3, :3].T, np.eye(3), atol=1e-12)
                                  and np.linalg.det(placement[:3, :3]) > 0)
    reuse = definitions is not None and key is not None and origin is not None and rigid
    definition = definitions.get(key) if reuse else None
    size = definition.size if definition is not None else shape_diagonal(shape)
    parts = _parts(shape)
    part_names = _part_names(parts, product)
    local = _located_parts(origin, len(parts)) if index is not None and origin is not None else [None] * len(parts)
    if reuse and definition is None:
        own = _parts(origin)
        if len(own) == len(parts):
            definition = definitions[key] = _Definition(size, [
                (*_convert_faces(sub, name, size, numbered=True), name) for (_, sub), name in zip(own, part_names)])
    for j, ((kind, sub), here, name) in enumerate(zip(parts, local, part_names)):
        if definition is not None:
            faces, problems = _instance_faces(definition.parts[j], name, placement)
        else:
            faces, problems = _convert_faces(sub, name, size)
        approx = sum(1 for f in faces if f.approximated > 0)
        entity, face_ids = None, ()
        if here is not None:  # a compound of free faces is ours, not the file's: no entity
            entity = index.of(here) if kind != "free faces" else None
            face_ids = tuple(index.of(f) for f in _faces(here))
        out.append(Body(name, product, kind, faces, sub, problems, approx, placement, entity, face_ids,
                        occurrences, frames, names, ordinals, f"{key}#{j}" if definition is not None else ""))


def _faces(shape) -> list:
    from OCP.TopAbs import TopAbs_FACE

    return _explore(shape, TopAbs_FACE)


def _located_parts(shape, n: int) -> list:
    """The same parts as :func:`_bodies_of` finds, of the shape as OCCT's transfer made it (no
    assembly placement applied), in the same order: the shapes whose entities it remembers."""
    parts = [sub for _, sub in _parts(shape)]
    return parts if len(parts) == n else [None] * n


def _walk(tool, label, loc, path: list[str], out: list, index: EntityIndex | None = None,
          occurrences: tuple = (), frames: tuple = (), children: dict | None = None, depth: int = 0,
          names: tuple = (), ordinals: tuple = (), decoded: dict | None = None, definitions: dict | None = None) -> None:
    from OCP.TDF import TDF_Label, TDF_LabelSequence
    from OCP.XCAFDoc import XCAFDoc_ShapeTool

    if depth > 64:
        raise StepReadError("the assembly structure is nested more than 64 levels deep (a cycle?)")
    name = _label_name(label, decoded)
    frames = frames + (_matrix(loc) if _matrix(loc) is not None else np.eye(4),)
    names = names or (name,)
    if XCAFDoc_ShapeTool.IsAssembly_s(label):
        comps = TDF_LabelSequence()
        XCAFDoc_ShapeTool.GetComponents_s(label, comps, False)
        if children is not None:
            children.setdefault(names, comps.Length())
        seen: dict[str, int] = {}
        for i in range(1, comps.Length() + 1):
            comp = comps.Value(i)
            cname = _label_name(comp, decoded)
            seen[cname] = seen.get(cname, -1) + 1
            ref = TDF_Label()
            XCAFDoc_ShapeTool.GetReferredShape_s(comp, ref)
            child_loc = loc.Multiplied(XCAFDoc_ShapeTool.GetLocation_s(comp))
            nauo = index.of(XCAFDoc_ShapeTool.GetShape_s(comp)) if index is not None else None
            _walk(tool, ref, child_loc, path + [cname or name], out, index, occurrences + (nauo,),
                  frames, children, depth + 1, names + (cname,), ordinals + (seen[cname],), decoded, definitions)
        return
    shape = XCAFDoc_ShapeTool.GetShape_s(label)
    if shape.IsNull():
        return
    product = "/".join(p for p in path[1:] + [name] if p) or name
    from OCP.TCollection import TCollection_AsciiString
    from OCP.TDF import TDF_Tool

    entry = TCollection_AsciiString()
    TDF_Tool.Entry_s(label, entry)
    _bodies_of(shape.Moved(loc), product, out, _matrix(loc), index, shape, occurrences, frames, names, ordinals,
               definitions, entry.ToCString())


def _matrix(loc) -> np.ndarray | None:
    """A TopLoc_Location as a 4×4 matrix (None for the identity)."""
    if loc.IsIdentity():
        return None
    t = loc.Transformation()
    m = np.eye(4)
    for i in range(3):
        for j in range(4):
            m[i, j] = t.Value(i + 1, j + 1)
    return m


def read_bodies(path: str | Path, ids: list[int] | None = None, children: dict | None = None,
                strings: dict[int, tuple[str, ...]] | None = None) -> list[Body]:
    """All bodies of a STEP file (OCCT geometry in mm). ``ids``: the file's entity ids in file
    order (our Part 21 reader's), which lets each body carry its entities; ``children``: filled
    with each assembly's component count as OCCT read it, keyed by its occurrence names (the
    root's name, then the usages' down to it); ``strings``: our decoding of the names of
    products and usages by id (:func:`decoded_names`), so that names read as the file has them."""
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.STEPCAFControl import STEPCAFControl_Reader
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDF import TDF_LabelSequence
    from OCP.TDocStd import TDocStd_Document
    from OCP.TopLoc import TopLoc_Location
    from OCP.XCAFApp import XCAFApp_Application
    from OCP.XCAFDoc import XCAFDoc_DocumentTool

    path = Path(path)
    doc = TDocStd_Document(TCollection_ExtendedString("MDTV-XCAF"))
    XCAFApp_Application.GetApplication_s().InitDocument(doc)
    with quiet_occt() as console, readable_by_occt(path) as given:
        reader = STEPCAFControl_Reader()
        reader.SetNameMode(True)
        reader.SetPropsMode(False)  # we read validation properties ourselves
        try:
            status = reader.ReadFile(str(given))
        except Exception as exc:
            raise_if_out_of_memory(exc, str(path))
            raise StepReadError(f"{path}: OCCT cannot parse it ({occt_text(exc)})") from None
        if status != IFSelect_RetDone:
            why = console.reason()
            raise StepReadError(f"{path}: OCCT cannot read this file as STEP" + (f" ({why})" if why else ""))
        try:
            ok = reader.Transfer(doc)
        except Exception as exc:
            raise_if_out_of_memory(exc, str(path))
            raise StepReadError(f"{path}: OCCT failed while transferring the shapes ({occt_text(exc)})") from None
        if not ok:
            raise StepReadError(f"{path}: the file holds no geometry (OCCT found no shape to transfer)")
    tool = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    labels = TDF_LabelSequence()
    tool.GetFreeShapes(labels)
    out: list[Body] = []
    index = EntityIndex(reader.Reader(), ids) if ids is not None else None
    decoded = decoded_names(reader.Reader(), ids, strings)
    definitions: dict[str, _Definition] = {}  # one conversion per shape definition, whatever its instances
    for i in range(1, labels.Length() + 1):
        _walk(tool, labels.Value(i), TopLoc_Location(), [], out, index, (), (), children, decoded=decoded,
              definitions=definitions)
    return unique_names(out)


def unique_names(bodies: list[Body]) -> list[Body]:
    """Every body named apart: instances of one part whose occurrence paths read the same (the
    same usage name under two parents of one name) get their instance index, ``... solid 1 #2``,
    in their faces' names and notes too, so that every report, the store and stamp tell them apart."""
    out = []
    for b, name in zip(bodies, indexed([b.name for b in bodies])):
        if name == b.name:
            out.append(b)
            continue
        faces = tuple(dataclasses.replace(f, name=f.name[: -len(b.name)] + name) if f.name.endswith(f" of {b.name}") else f
                      for f in b.faces)
        out.append(dataclasses.replace(b, name=name, faces=faces,
                                       diagnostics=tuple(d.replace(b.name, name) for d in b.diagnostics)))
    return out

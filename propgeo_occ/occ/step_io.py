"""STEP export with CAx-IF geometric validation properties, and a plain re-import.

OCCT writes the validation properties from ``XCAFDoc_Volume`` / ``XCAFDoc_Area`` /
``XCAFDoc_Centroid`` attributes on the shape's label (it computes none itself). Two OCCT 7.9
behaviours are handled here:

* Volume and area are written with explicit millimetre-based units, whatever the file's length
  unit, so they are passed in mm³ and mm².
* The centroid is written into the model's geometric context, whose length unit is the file's
  (``write.step.unit``), but without conversion: OCCT writes the mm value as if it were in file
  units. We therefore hand OCCT the centroid divided by the file unit's size in mm, so that the
  file states the right point (in inches for an inch file).

Every write goes to a temporary file in the target folder and is renamed into place, so an
existing file is never left half-written.
"""

from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import StepReadError, StepWriteError
from ..io import atomic_path
from ..settings import LENGTH_UNITS

UNIT_MM = LENGTH_UNITS  # the one units table (settings.py)
_OCCT_UNIT = {"mm": "MM", "cm": "CM", "m": "M", "in": "INCH", "inch": "INCH", "ft": "FT", "um": "UM"}  # write.step.unit


@dataclass(frozen=True, slots=True)
class ValidationProperties:
    """Geometric validation properties, in mm-based units: volume mm³, area mm², centroid mm."""

    volume: float
    area: float
    centroid: np.ndarray

    def scaled(self, factor: float) -> "ValidationProperties":
        """The same properties for a model whose lengths are multiplied by ``factor``."""
        return ValidationProperties(self.volume * factor**3, self.area * factor**2, np.asarray(self.centroid) * factor)


def raise_if_out_of_memory(exc: BaseException, where: str) -> None:
    """Raise :class:`MemoryError` naming ``where`` when ``exc`` is an allocation failure inside
    OCCT (std::bad_alloc, which pybind11 makes a MemoryError, or Standard_OutOfMemory): the
    environment failed, not the file, and a batch retries it."""
    if isinstance(exc, MemoryError) or type(exc).__name__ == "Standard_OutOfMemory" or "bad_alloc" in str(exc):
        raise MemoryError(f"{where}: out of memory inside OCCT ({type(exc).__name__})") from None


OCCT_HEADER_STRING = 16_000  # OCCT's STEP scanner fails on a longer string in the header (16384: its buffer)


@contextlib.contextmanager
def readable_by_occt(path: Path):
    """``path``, or, when its header holds a string longer than OCCT's scanner takes (a valid
    file: Part 21 sets no limit), a temporary copy whose long header strings are cut to that
    length (the header names and describes the file: nothing OCCT reads geometry from; the
    file schema is never that long). Our own reading keeps the strings whole."""
    import re
    import shutil
    import tempfile

    with open(path, "rb") as f:
        head = f.read(1 << 20)
        m = re.search(rb"\bDATA\s*(\([^;]*\))?\s*;", head)
        while m is None and len(head) % (1 << 20) == 0 and head:  # a header over 1 MB: read on to DATA
            more = f.read(1 << 20)
            if not more:
                break
            head += more
            m = re.search(rb"\bDATA\s*(\([^;]*\))?\s*;", head)
    if m is None:
        yield path
        return
    header = head[:m.start()]
    long_string = re.compile(rb"'(?:[^']|''){%d,}'" % OCCT_HEADER_STRING)
    if not long_string.search(header):
        yield path
        return
    cut = long_string.sub(lambda s: s.group(0)[:OCCT_HEADER_STRING].rstrip(b"'") + b"'", header)
    with tempfile.TemporaryDirectory(prefix="propgeo-occt-") as tmp:
        copy = Path(tmp) / Path(path).name
        with open(path, "rb") as src, open(copy, "wb") as dst:
            dst.write(cut)
            src.seek(m.start())
            shutil.copyfileobj(src, dst, 1 << 20)
        yield copy


def unit_factor(unit: str) -> float:
    """Size of ``unit`` in millimetres."""
    try:
        return UNIT_MM[unit.lower()]
    except KeyError:
        raise StepWriteError(f"unknown length unit {unit!r}; use one of {', '.join(UNIT_MM)}") from None


class OcctConsole:
    """What OCCT printed on its C stdout and stderr inside :func:`quiet_occt` (the STEP parser's
    syntax errors, its fail messages), read back as plain text for our one-line errors."""

    def __init__(self, fd: int):
        self._fd = fd
        self._kept: str | None = None  # the text, once the capture has ended

    def text(self) -> str:
        if self._kept is not None:
            return self._kept
        _flush_c_stdio()
        os.lseek(self._fd, 0, os.SEEK_SET)
        raw = b""
        while chunk := os.read(self._fd, 65536):
            raw += chunk
        os.lseek(self._fd, 0, os.SEEK_END)
        return raw.decode("utf-8", "replace")

    def reason(self) -> str:
        """OCCT's first error line without its colour codes and asterisks, or ''."""
        import re

        for line in self.text().splitlines():
            line = re.sub(r"\x1b\[[0-9;]*m", "", line).strip(" *\t")
            if "ERR" in line or "Fail" in line or "rror" in line:
                return occt_text(re.sub(r"^ERR\s*StepFile\s*:\s*", "", line))
        return ""


def occt_text(text: str) -> str:
    """OCCT's message as we print it: without the memory address it starts with
    (``0x55d1c2a3 : Standard_Failure: ...``), its dots and surrounding blanks."""
    import re

    return re.sub(r"0x[0-9a-fA-F]+\s*:\s*", "", str(text)).strip(" .\t")


def _flush_c_stdio() -> None:
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)  # C stdio buffers still holding OCCT's text
    except (ValueError, OSError, AttributeError):
        pass


@contextlib.contextmanager
def quiet_occt():
    """Silence OCCT's console for the duration: its messenger down to failures, and whatever it
    still prints on its C stdout or stderr (the STEP parser's coloured syntax errors) kept off
    the terminal, in a temporary file the caller can read (``as console``: ``console.reason()``
    for our one-line error). ``PROPGEO_DEBUG=1`` (the CLI's ``--debug``) shows it on stderr."""
    import sys
    import tempfile

    from OCP.Message import Message, Message_Gravity

    printers = list(Message.DefaultMessenger_s().Printers())
    levels = [p.GetTraceLevel() for p in printers]
    for p in printers:
        p.SetTraceLevel(Message_Gravity.Message_Fail)
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    log = tempfile.TemporaryFile()
    console = OcctConsole(log.fileno())
    try:
        os.dup2(log.fileno(), 1)
        os.dup2(log.fileno(), 2)
        yield console
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        _flush_c_stdio()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        os.close(saved[0])
        os.close(saved[1])
        for p, lvl in zip(printers, levels):
            p.SetTraceLevel(lvl)
        console._kept = console.text()
        log.close()
        if os.environ.get("PROPGEO_DEBUG") and console._kept:
            sys.stderr.write(f"propgeo: debug: OCCT said:\n{console._kept}")


@contextlib.contextmanager
def _static(name: str, value: str | int):
    """Set an OCCT interface parameter for the duration (after the STEP controller that
    declares it is initialised: before that, setting it silently does nothing). ``value``: a
    string, or an int for the integer and enumerated parameters."""
    from OCP.Interface import Interface_Static
    from OCP.STEPCAFControl import STEPCAFControl_Controller
    from OCP.STEPControl import STEPControl_Controller

    STEPControl_Controller.Init_s()
    STEPCAFControl_Controller.Init_s()  # declares the write.stepcaf.* parameters
    if isinstance(value, int):
        get, put = Interface_Static.IVal_s, Interface_Static.SetIVal_s
    else:
        get, put = Interface_Static.CVal_s, Interface_Static.SetCVal_s
    old = get(name)
    if not put(name, value) or get(name) != value:
        raise StepWriteError(f"OCCT refused the setting {name} = {value}")
    try:
        yield
    finally:
        put(name, old)


@contextlib.contextmanager
def writer_settings(unit: str = "MM"):
    """OCCT's STEP writer settings are process-global, and build123d's and cadquery's exporters
    change some and leave them changed (no p-curves, sub-shape names): pin every one a written
    file's content depends on, and restore them after. ``unit``: OCCT's name (MM, INCH ...)."""
    with contextlib.ExitStack() as stack:
        for name, value in (("write.step.unit", unit), ("write.step.schema", "AP214IS"),
                            ("write.surfacecurve.mode", 1), ("write.precision.mode", 0),
                            ("write.stepcaf.subshapes.name", 0)):
            stack.enter_context(_static(name, value))
        yield


class _NoGeometry(Exception):
    """OCCT wrote a file without faces (see write_step)."""


def write_step(
    shape,
    path: str | Path,
    *,
    name: str = "propgeo solid",
    props: ValidationProperties | None = None,
    unit: str = "mm",
    _retry: bool = False,
) -> Path:
    """Write ``shape`` (model coordinates in mm) to ``path`` as AP214 STEP in ``unit``,
    with ``props`` (mm-based) as geometric validation properties on the shape's product."""
    from OCP.gp import gp_Pnt
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.STEPCAFControl import STEPCAFControl_Writer
    from OCP.STEPControl import STEPControl_AsIs
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDataStd import TDataStd_Name
    from OCP.TDocStd import TDocStd_Document
    from OCP.XCAFApp import XCAFApp_Application
    from OCP.XCAFDoc import XCAFDoc_Area, XCAFDoc_Centroid, XCAFDoc_DocumentTool, XCAFDoc_Volume

    shape = getattr(shape, "wrapped", shape)
    path = Path(path)
    factor = unit_factor(unit)
    doc = TDocStd_Document(TCollection_ExtendedString("MDTV-XCAF"))
    XCAFApp_Application.GetApplication_s().InitDocument(doc)
    label = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main()).AddShape(shape, False)
    TDataStd_Name.Set_s(label, TCollection_ExtendedString(name))
    if props is not None:
        XCAFDoc_Volume.Set_s(label, float(props.volume))
        XCAFDoc_Area.Set_s(label, float(props.area))
        c = np.asarray(props.centroid, dtype=float) / factor  # OCCT writes it unconverted
        XCAFDoc_Centroid.Set_s(label, gp_Pnt(*c))
    try:
        with atomic_path(path, suffix=path.suffix or ".step") as tmp:
            with quiet_occt(), writer_settings(_OCCT_UNIT[unit.lower()]):
                writer = STEPCAFControl_Writer()
                writer.SetPropsMode(props is not None)
                writer.SetNameMode(True)
                if not writer.Transfer(doc, STEPControl_AsIs):
                    raise StepWriteError(f"OCCT could not transfer {name!r} to STEP")
                if writer.Write(str(tmp)) != IFSelect_RetDone:
                    raise StepWriteError(f"OCCT could not write {path}")
            if "FACE(" not in tmp.read_text(encoding="latin-1"):
                raise _NoGeometry
    except _NoGeometry:
        # OCCT 7.9 silently writes nothing for a face without wires (build123d's one-face
        # torus has none); let ShapeFix give it its boundary (same geometry) and retry.
        if not _retry:
            return write_step(_with_wires(shape), path, name=name, props=props, unit=unit, _retry=True)
        raise StepWriteError(f"OCCT wrote no geometry for {name!r}") from None
    return path


def _with_wires(shape):
    from OCP.ShapeFix import ShapeFix_Shape

    fix = ShapeFix_Shape(shape)
    fix.Perform()
    return fix.Shape()


@dataclass(frozen=True, slots=True)
class StepContents:
    """A STEP file read by OCCT: the shape (in mm) and, per free shape label, the validation
    properties OCCT's own reader found (mm-based; see issue notes for its limits)."""

    shape: object
    properties: tuple[ValidationProperties | None, ...]


def occt_reads(path: str | Path) -> bool:
    """Whether OCCT's STEP reader parses ``path`` (the file's syntax and entities, no transfer)."""
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.STEPControl import STEPControl_Reader

    with quiet_occt(), readable_by_occt(Path(path)) as given:
        return STEPControl_Reader().ReadFile(str(given)) == IFSelect_RetDone


def read_step(path: str | Path) -> StepContents:
    """Read a STEP file with OCCT's XCAF reader (validation properties on)."""
    from OCP.gp import gp_Pnt
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.STEPCAFControl import STEPCAFControl_Reader
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDF import TDF_LabelSequence
    from OCP.TDocStd import TDocStd_Document
    from OCP.XCAFApp import XCAFApp_Application
    from OCP.XCAFDoc import XCAFDoc_Area, XCAFDoc_Centroid, XCAFDoc_DocumentTool, XCAFDoc_Volume

    path = Path(path)
    if not path.is_file():
        raise StepReadError(f"{path}: no such file")
    doc = TDocStd_Document(TCollection_ExtendedString("MDTV-XCAF"))
    XCAFApp_Application.GetApplication_s().InitDocument(doc)
    with quiet_occt(), readable_by_occt(path) as given:
        reader = STEPCAFControl_Reader()
        reader.SetPropsMode(True)
        reader.SetNameMode(True)
        if reader.ReadFile(str(given)) != IFSelect_RetDone:
            raise StepReadError(f"{path}: OCCT cannot read this file as STEP")
        if not reader.Transfer(doc):
            raise StepReadError(f"{path}: the file holds no geometry (OCCT found no shape to transfer)")
    tool = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    labels = TDF_LabelSequence()
    tool.GetFreeShapes(labels)
    shapes, props = [], []
    for i in range(1, labels.Length() + 1):
        lab = labels.Value(i)
        shapes.append(tool.GetShape_s(lab))
        # Test IsAttribute before FindAttribute: a missing attribute has crashed OCCT here.
        if not lab.IsAttribute(XCAFDoc_Volume.GetID_s()):
            props.append(None)
            continue
        vol, area, cen = XCAFDoc_Volume(), XCAFDoc_Area(), XCAFDoc_Centroid()
        lab.FindAttribute(XCAFDoc_Volume.GetID_s(), vol)
        a = lab.FindAttribute(XCAFDoc_Area.GetID_s(), area) if lab.IsAttribute(XCAFDoc_Area.GetID_s()) else False
        c = lab.FindAttribute(XCAFDoc_Centroid.GetID_s(), cen) if lab.IsAttribute(XCAFDoc_Centroid.GetID_s()) else False
        p = cen.Get() if c else gp_Pnt(np.nan, np.nan, np.nan)
        props.append(ValidationProperties(vol.Get(), area.Get() if a else np.nan, np.array([p.X(), p.Y(), p.Z()])))
    if not shapes:
        raise StepReadError(f"{path}: the file holds no shape")
    shape = shapes[0]
    if len(shapes) > 1:
        from OCP.BRep import BRep_Builder
        from OCP.TopoDS import TopoDS_Compound

        shape = TopoDS_Compound()
        b = BRep_Builder()
        b.MakeCompound(shape)
        for s in shapes:
            b.Add(shape, s)
    return StepContents(shape, tuple(props))


WARM_MODULES = ("TopoDS", "TopAbs", "TopExp", "BRep", "gp", "XCAFDoc", "TopLoc", "STEPCAFControl", "IFSelect", "Geom",
                "BRepGProp", "BRepBuilderAPI", "XCAFApp", "TDocStd", "TDF", "TCollection", "TColStd", "ShapeFix",
                "STEPControl", "GeomAbs", "GProp", "BRepLib", "BRepAdaptor", "TDataStd", "GeomConvert", "GCPnts",
                "BRepTools", "BRepCheck", "TopTools", "TColgp", "ShapeAnalysis", "Message", "Interface", "Bnd",
                "BRepMesh", "BRepExtrema", "BRepBndLib", "BRepAlgoAPI")


def warm_occt() -> None:
    """Load the OCP modules a task uses (a batch worker does this before its first file)."""
    import importlib

    for name in WARM_MODULES:
        importlib.import_module(f"OCP.{name}")

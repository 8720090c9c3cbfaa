"""The only door to OCCT: OCP, build123d and cadquery are imported here and nowhere else.

* :mod:`.twin` builds a :class:`~propgeo_occ.Section` as an OCCT solid with build123d and with
  cadquery (the kernel-side twins of our native solid);
* :mod:`.gprop` runs OCCT's ``BRepGProp`` at default settings and in adaptive mode;
* :mod:`.to_occ` turns a native trimmed-NURBS solid into a sewn, valid OCCT solid;
* :mod:`.step_io` writes and reads STEP with CAx-IF geometric validation properties.
"""


def occt_version() -> str:
    """The OCP build's version (it carries OCCT's, e.g. 7.9.3.1 for OCCT 7.9.3)."""
    import OCP

    return str(getattr(OCP, "__version__", "unknown"))

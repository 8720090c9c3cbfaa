"""Reading STEP (ISO 10303-21) text ourselves: the entity graph, length units, and the CAx-IF
geometric validation properties. Pure Python; no OCCT."""

from .part21 import Part21, Part21Error, read_part21
from .validation import FileProperty, length_unit, validation_properties

__all__ = ["FileProperty", "Part21", "Part21Error", "length_unit", "read_part21", "validation_properties"]

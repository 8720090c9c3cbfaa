"""Solids from sections: the extrude and revolve builders (the B-rep model is :mod:`propgeo_occ.brep`)."""

from .extrude import extrude
from .revolve import revolve

__all__ = ["extrude", "revolve"]

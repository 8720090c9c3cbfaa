"""Plane sections: the paper's points + signed-radius segments, validated and oriented."""

from .section import Loop, Section
from .segments import Segment

__all__ = ["Loop", "Section", "Segment"]

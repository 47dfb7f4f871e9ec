"""Geometry of extrusions: Laplacians, harmonic maps, the generic extrusion,
face selection, extrusion records. Functions take and return arrays."""

from .validity import geometric_check

__all__ = ["geometric_check"]

"""Geometry of extrusions: Laplacians, harmonic maps, the generic extrusion,
face selection, extrusion records, surface distances and the geometric check.
Functions take and return arrays (numpy and scipy only).

Modules (arrays are validated by :mod:`teemesh.arrays`): :mod:`~teemesh.geometry.laplacian`, :mod:`~teemesh.geometry.solver` (the
Dirichlet solve), :mod:`~teemesh.geometry.harmonic` (the patch maps),
:mod:`~teemesh.geometry.generic` (the generic extrusion's ids),
:mod:`~teemesh.geometry.polygon` (2-D loop predicates),
:mod:`~teemesh.geometry.selection` (the selection rule),
:mod:`~teemesh.geometry.patches`, :mod:`~teemesh.geometry.records`,
:mod:`~teemesh.geometry.distance`, :mod:`~teemesh.geometry.validity`.
"""

from .distance import chamfer, hausdorff, sample_surface
from .generic import N_IDS, RINGS, generic_points, ids_to_points, quantize_loop, window, zoom_points
from .harmonic import PatchMap, circle_boundary, combinatorial_map, harmonic_map, parametrize_disk, parametrize_patch
from .laplacian import (
    boundary_loop, cotangent_laplacian, mean_value_laplacian, quad_cotangent_laplacian, triangulate_quads,
    uniform_laplacian,
)
from .polygon import check_loop, first_crossings
from .records import (
    ExtrusionRecord, RecordError, apply_extrusion, load_records, record_extrusion, records_checksum, save_records,
)
from .selection import largest_filled_component, points_in_loop, select_faces, selection_boundary_uv
from .solver import HarmonicSolver
from .validity import geometric_check

__all__ = [
    "triangulate_quads", "cotangent_laplacian", "quad_cotangent_laplacian", "mean_value_laplacian",
    "uniform_laplacian", "boundary_loop",
    "HarmonicSolver", "PatchMap", "circle_boundary", "harmonic_map", "parametrize_patch", "parametrize_disk",
    "combinatorial_map",
    "RINGS", "N_IDS", "generic_points", "ids_to_points", "quantize_loop", "window", "zoom_points",
    "check_loop", "first_crossings", "points_in_loop",
    "select_faces", "largest_filled_component", "selection_boundary_uv",
    "ExtrusionRecord", "RecordError", "record_extrusion", "apply_extrusion", "records_checksum",
    "save_records", "load_records",
    "sample_surface", "chamfer", "hausdorff",
    "geometric_check",
]

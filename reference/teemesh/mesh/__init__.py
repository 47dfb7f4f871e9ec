"""The quad-mesh engine: halfedge arrays, face loops, FEQ validation,
extrusion and collapse, subdivision, I/O."""

from .extrude import CollapseResult, ExtrusionResult, collapse, extrude, patch_boundary
from .feq import VIOLATION_KINDS, FEQReport, Violation, check_feq, require_feq
from .halfedge import QuadMesh
from .io import read_mesh, write_mesh
from .loops import FaceLoop, FaceLoops, face_loops, loop_sides
from .shapes import cube, grid_box, grow, pillow
from .subdivide import catmull_clark

__all__ = [
    "QuadMesh", "FaceLoop", "FaceLoops", "face_loops", "loop_sides",
    "VIOLATION_KINDS", "Violation", "FEQReport", "check_feq", "require_feq",
    "ExtrusionResult", "CollapseResult", "extrude", "collapse", "patch_boundary",
    "catmull_clark", "cube", "grid_box", "grow", "pillow", "read_mesh", "write_mesh",
]

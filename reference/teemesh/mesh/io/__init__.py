"""Mesh file I/O: Wavefront OBJ, OFF and ASCII PLY, in pure NumPy.

Every reader returns ``(V, F)`` with ``V`` an ``(n, 3)`` float64 array of
vertex positions and ``F`` an ``(m, k)`` int64 array of 0-based vertex
indices, ``k`` being the largest face degree; rows of smaller faces are padded
at the end with ``-1``.  A file without faces gives ``F`` of shape ``(0, 3)``.

Every problem with a file -- missing, unreadable, not text, malformed, NaN or
infinite coordinates, bad indices -- raises :class:`teemesh.errors.MeshIOError`
carrying the path and, when one line is to blame, its 1-based number.

Writers produce deterministic bytes (same arrays, same file) and write
atomically (:func:`teemesh._files.atomic_write`).  Coordinates are written with
``repr(float)``, so reading a written file gives bit-identical coordinates.

One module per format (:mod:`.obj`, :mod:`.off`, :mod:`.ply`), what the
readers share in :mod:`.parse` and what the writers share in :mod:`.emit`;
:mod:`.formats` picks the format from the file suffix.
"""

from .formats import read_mesh, write_mesh
from .obj import read_obj, write_obj
from .off import read_off, write_off
from .parse import MAX_FACE_CORNERS, SUPPORTED_FORMATS
from .ply import read_ply, write_ply

__all__ = [
    "SUPPORTED_FORMATS",
    "MAX_FACE_CORNERS",
    "read_mesh",
    "write_mesh",
    "read_obj",
    "read_off",
    "read_ply",
    "write_obj",
    "write_off",
    "write_ply",
]

"""Reading and writing a mesh in the format its file suffix names."""

from __future__ import annotations

import numpy as np

from teemesh.errors import MeshIOError

from .obj import read_obj, write_obj
from .off import read_off, write_off
from .parse import FORMATS_HINT, file_suffix, fspath
from .ply import read_ply, write_ply

__all__ = ["read_mesh", "write_mesh"]

_READERS = {".obj": read_obj, ".off": read_off, ".ply": read_ply}
_WRITERS = {".obj": write_obj, ".off": write_off, ".ply": write_ply}


def _unsupported(path: str) -> MeshIOError:
    suffix = file_suffix(path)
    what = f"unsupported file extension {suffix!r}" if suffix else "file name has no extension"
    return MeshIOError(what, path=path, hint=FORMATS_HINT)


def read_mesh(path) -> tuple[np.ndarray, np.ndarray]:
    """Read a mesh, choosing the format from the (case-insensitive) suffix.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.obj``, ``.off`` or ``.ply`` file.

    Returns
    -------
    V : ndarray, shape (n, 3), float64
    F : ndarray, shape (m, k), int64
        0-based, ``k`` the largest face degree, smaller faces padded with -1.

    Raises
    ------
    MeshIOError
        Unknown suffix, unreadable file or malformed content (with the line).
    """
    p = fspath(path)
    reader = _READERS.get(file_suffix(p))
    if reader is None:
        raise _unsupported(p)
    return reader(p)


def write_mesh(path, V, F, *, overwrite: bool = False) -> None:
    """Write a mesh, choosing the format from the (case-insensitive) suffix.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.obj``, ``.off`` or ``.ply`` file name.
    V : array_like, shape (n, 3), float
        Finite vertex positions.
    F : array_like, shape (m, k), int
        0-based vertex indices; -1 entries at the end of a row are padding.
    overwrite : bool, default False
        Replace an existing file; otherwise an existing file is an error.

    Raises
    ------
    MeshIOError
    """
    p = fspath(path)
    writer = _WRITERS.get(file_suffix(p))
    if writer is None:
        raise _unsupported(p)
    writer(p, V, F, overwrite=overwrite)

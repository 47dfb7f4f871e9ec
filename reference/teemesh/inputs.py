"""One reading discipline for every input file.

Every file a user names (a mesh, a program, a codebook, a seed mesh, a JSON
document of a folder, a prepared token file, a checkpoint) is read through
:func:`read_regular`: opened non-blocking (a FIFO never hangs the reader), checked
with ``fstat`` to be a regular file (no devices, FIFOs, sockets or folders), and
read up to a byte cap of its kind (:data:`INPUT_LIMITS`). Paths listed inside a
folder's own files (``index.json``, status files) go through :func:`contained`,
which refuses absolute paths and paths leaving the folder. NPZ archives are read
by :func:`read_npz`: only the expected entries, each checked against its
declared size, dtype and shape before a byte of it is decompressed.

The caps are module defaults (the README's table of limits); a caller may pass
its own. Every refusal is a :class:`InputFileError` (``TM-INPUT``) unless the
caller names its own error class.
"""

from __future__ import annotations

import io
import json
import os
import stat
import zipfile
import zlib
from pathlib import Path

from .errors import FileError

__all__ = ["INPUT_LIMITS", "NPZ_ENTRY_LIMIT", "NPZ_TOTAL_LIMIT", "InputFileError", "nonblocking_opener",
           "check_regular", "read_checked", "open_regular", "read_regular", "read_json", "parse_json", "contained",
           "read_npz"]

MiB = 1 << 20

#: Default byte cap per kind of input file.
INPUT_LIMITS = {
    "mesh": 256 * MiB,          # OBJ / OFF / PLY text
    "program": 16 * MiB,        # a TEE file (tee.limits.Limits.max_file_bytes)
    "codebook": 256 * MiB,      # an NPZ or JSON codebook
    "json": 64 * MiB,           # manifest.json, index.json, meta.json, status and model JSON
    "tokens": 4096 * MiB,       # PREP/train.bin, PREP/val.bin
    "checkpoint": 8192 * MiB,   # MODEL/checkpoint.pt
    "model": 65536 * MiB,       # a .gguf base model
}
#: Largest uncompressed NPZ entry, and all entries together, in bytes.
NPZ_ENTRY_LIMIT = 256 * MiB
NPZ_TOTAL_LIMIT = 1024 * MiB

# The loaders turn these into a coded error: a hostile document may nest deeply,
# hold huge integers or ask for more memory than there is.
_RESOURCE_ERRORS = (RecursionError, OverflowError, MemoryError)


class InputFileError(FileError):
    """An input file that is not a readable regular file within its limits (``path``, ``detail``)."""

    code = "TM-INPUT"


def _limit(kind: str, limit: int | None) -> int:
    return INPUT_LIMITS[kind] if limit is None else int(limit)


def nonblocking_opener(path, flags):
    """``opener`` for :func:`open`: never blocks on a FIFO, never takes a terminal."""
    return os.open(path, flags | os.O_NONBLOCK | os.O_NOCTTY)


def check_regular(fh, path, kind: str, *, limit: int | None = None, error=InputFileError) -> None:
    """Check an open file (opened with :func:`nonblocking_opener`) with ``fstat``: a
    regular file of at most the cap; then make it blocking again.

    Raises
    ------
    error
        A directory, device, FIFO or socket, or a file larger than the cap.
    """
    cap = _limit(kind, limit)
    st = os.fstat(fh.fileno())
    if stat.S_ISDIR(st.st_mode):
        raise error("is a directory, not a file", path=path)
    if not stat.S_ISREG(st.st_mode):
        raise error("not a regular file (a device, FIFO or socket); refusing to read it", path=path,
                    hint="give the path of an ordinary file")
    if st.st_size > cap:
        raise error(f"{kind} file of {st.st_size} bytes is larger than the limit of {cap} bytes", path=path,
                    hint="see the table of limits in the README")
    os.set_blocking(fh.fileno(), True)


def read_checked(fh, path, kind: str, *, limit: int | None = None, error=InputFileError) -> bytes:
    """:func:`check_regular`, then at most the cap of bytes (a file grown past it is refused)."""
    cap = _limit(kind, limit)
    check_regular(fh, path, kind, limit=cap, error=error)
    try:
        data = fh.read(cap + 1)
    except MemoryError:
        raise error(f"not enough memory to read the {kind} file", path=path) from None
    if len(data) > cap:
        raise error(f"{kind} file is larger than the limit of {cap} bytes", path=path,
                    hint="see the table of limits in the README")
    return data


def open_regular(path, kind: str, *, limit: int | None = None, error=InputFileError):
    """Open ``path`` for reading as a regular file of at most ``limit`` bytes.

    Parameters
    ----------
    path : str or os.PathLike
    kind : str
        A key of :data:`INPUT_LIMITS` (the default cap and the word used in messages).
    limit : int, optional
        Byte cap instead of the kind's default.
    error : type
        Exception class raised, called as ``error(message, path=..., hint=...)``.

    Returns
    -------
    file object
        Binary, blocking again after the checks; the caller closes it.

    Raises
    ------
    error
        Missing, unreadable, not a regular file, or larger than the cap.
    """
    fh, p = _open(path, error)
    try:
        check_regular(fh, p, kind, limit=limit, error=error)
    except BaseException:
        fh.close()
        raise
    return fh


def _open(path, error):
    """``(binary file opened with nonblocking_opener, path as str)``; open errors become ``error``."""
    try:
        p = os.fspath(path)
    except TypeError:
        raise error(f"expected a file path, got {type(path).__name__}", path=None) from None
    try:
        return open(p, "rb", opener=nonblocking_opener), p
    except FileNotFoundError:
        raise error("no such file", path=p, hint="check the path and the working directory") from None
    except IsADirectoryError:
        raise error("is a directory, not a file", path=p) from None
    except PermissionError:
        raise error("permission denied", path=p, hint="check that the file is readable") from None
    except (OSError, ValueError) as exc:
        raise error(f"cannot open: {getattr(exc, 'strerror', None) or exc}", path=p) from None


def read_regular(path, kind: str, *, limit: int | None = None, error=InputFileError) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes (opened and checked as by
    :func:`open_regular`; a file that grows past the cap while it is read is refused too)."""
    fh, p = _open(path, error)
    with fh:
        try:
            return read_checked(fh, p, kind, limit=limit, error=error)
        except OSError as exc:
            raise error(f"cannot read: {exc.strerror or exc}", path=p) from None


def parse_json(data: bytes, path=None, *, error=InputFileError):
    """Parse UTF-8 JSON bytes; malformed, too deep or too large documents raise ``error``."""
    try:
        return json.loads(data.decode("utf-8"))
    except UnicodeDecodeError:
        raise error("not UTF-8 text", path=path) from None
    except json.JSONDecodeError as exc:
        raise error(f"malformed JSON: {exc}", path=path) from None
    except ValueError as exc:                     # e.g. an integer of more than 4300 digits
        raise error(f"unreadable JSON: {exc}", path=path) from None
    except _RESOURCE_ERRORS as exc:
        raise error(f"JSON document too deep or too large ({type(exc).__name__})", path=path) from None


def read_json(path, *, kind: str = "json", limit: int | None = None, error=InputFileError):
    """:func:`read_regular` then :func:`parse_json`."""
    return parse_json(read_regular(path, kind, limit=limit, error=error), os.fspath(path), error=error)


def contained(root, name, *, error=InputFileError, listed_in=None) -> Path:
    """``root / name`` for a relative ``name`` that stays inside ``root``.

    Parameters
    ----------
    root : path-like
        The folder the name is listed in.
    name : str
        A path from a file of that folder (``index.json``, a status file).
    listed_in : path-like, optional
        The listing file, named in the message.

    Raises
    ------
    error
        ``name`` is not a string, is empty, absolute, or leaves ``root``
        (``..`` or a symbolic link pointing outside).
    """
    where = listed_in if listed_in is not None else root
    if not isinstance(name, str) or not name or "\x00" in name:
        raise error(f"bad file entry {name!r}", path=where)
    rel = Path(name)
    if rel.is_absolute() or rel.drive:
        raise error(f"entry {name!r} is an absolute path; only paths inside the folder are read", path=where)
    base = Path(root).resolve()
    target = (base / rel).resolve()
    if target != base and base not in target.parents:
        raise error(f"entry {name!r} leaves the folder {base}; refusing to read it", path=where)
    return Path(root) / rel


def read_npz(path, expected: dict, *, kind: str = "codebook", limit: int | None = None,
             entry_limit: int = NPZ_ENTRY_LIMIT, total_limit: int = NPZ_TOTAL_LIMIT, data: bytes | None = None) -> dict:
    """Read the expected arrays of an NPZ archive, and nothing else.

    Each entry's declared uncompressed size is checked against ``entry_limit``
    (and the sum against ``total_limit``) before it is decompressed, its
    ``.npy`` header (dtype, shape) before its data; pickled objects are never
    loaded. Entries not in ``expected`` are not read.

    Parameters
    ----------
    path : path-like
    expected : dict
        ``name -> dtype kinds`` (a string of ``numpy.dtype.kind`` letters, e.g.
        ``"f"``, ``"iu"``, ``"U"``); every name must be present.
    kind, limit : as in :func:`read_regular` (the archive's own byte cap)
    entry_limit, total_limit : int
        Caps on the uncompressed entries, in bytes.
    data : bytes, optional
        The archive's bytes, already read (by :func:`read_regular`) from ``path``, which then only
        names it in messages.

    Returns
    -------
    dict of ndarray
        Little-endian or native arrays, as stored.

    Raises
    ------
    InputFileError
    """
    p = os.fspath(path)
    try:
        source = open_regular(p, kind, limit=limit) if data is None else io.BytesIO(data)
        with source as fh, zipfile.ZipFile(fh) as zf:
            infos = {i.filename: i for i in zf.infolist()}
            missing = [n for n in expected if n + ".npy" not in infos]
            if missing:
                raise InputFileError(f"not a complete archive: no entry {missing[0]!r}", path=p)
            total = 0
            for name in expected:
                size = infos[name + ".npy"].file_size
                total += size
                if size > entry_limit or total > total_limit:
                    raise InputFileError(f"entry {name!r} of {size} bytes exceeds the NPZ limits "
                                f"({entry_limit} bytes per entry, {total_limit} in all)", path=p)
            return {name: _read_npy(zf, infos[name + ".npy"], kinds, p) for name, kinds in expected.items()}
    except InputFileError:
        raise
    except (zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error, EOFError, OSError, ValueError, KeyError,
            NotImplementedError) as exc:
        raise InputFileError(f"not a readable NPZ archive: {type(exc).__name__}: {exc}", path=p) from None
    except _RESOURCE_ERRORS as exc:
        raise InputFileError(f"NPZ archive too large to read ({type(exc).__name__})", path=p) from None


def _read_npy(zf: zipfile.ZipFile, info: zipfile.ZipInfo, kinds: str, path: str):
    """One ``.npy`` entry (an ndarray), its header checked against the entry's size before the data is read."""
    import numpy as np            # here: reading a TEE file through this module needs no NumPy

    name = info.filename[:-4]
    with zf.open(info) as fp:
        version = np.lib.format.read_magic(fp)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(fp)
        elif version in ((2, 0), (3, 0)):
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(fp)
        else:
            raise InputFileError(f"entry {name!r}: unsupported .npy version {version}", path=path)
        if dtype.hasobject or dtype.kind not in kinds or dtype.fields is not None or dtype.subdtype is not None:
            raise InputFileError(f"entry {name!r} has dtype {dtype}, expected kind {'/'.join(kinds)}", path=path)
        if any(int(n) < 0 for n in shape):
            raise InputFileError(f"entry {name!r} has a negative shape {shape}", path=path)
        count = 1
        for n in shape:
            count *= int(n)
        nbytes = count * dtype.itemsize
        if nbytes > info.file_size:
            raise InputFileError(f"entry {name!r} declares {nbytes} bytes of data in a {info.file_size}-byte entry",
                                 path=path)
        data = fp.read(nbytes)
        if len(data) != nbytes:
            raise InputFileError(f"entry {name!r} is truncated", path=path)
    order = "F" if fortran else "C"
    return np.frombuffer(data, dtype=dtype).reshape(shape, order=order).copy()

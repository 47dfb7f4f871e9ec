"""Writing output files safely: atomic replacement, no clobbering, no devices.

Every file teemesh writes goes through :func:`atomic_write`: a temporary file in
the target directory, ``fsync``, then an atomic rename that never replaces an
existing file unless asked to, and never replaces anything but a regular file.
Problems raise :class:`teemesh.errors.OutputFileError`.
"""

from __future__ import annotations

import os
import re
import stat
import tempfile

from teemesh.errors import OutputFileError

__all__ = ["atomic_write", "check_target", "new_file_mode", "exists_error", "remove_partial_writes"]

#: The temporary files of :func:`atomic_write` (``.<name>.<8 random characters>.tmp``).
_PARTIAL = re.compile(r"\..+\.[a-z0-9_]{8}\.tmp")


def _umask() -> int:
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def new_file_mode() -> int:
    """The permission bits of a newly created file under the current umask (e.g. 0o644)."""
    return 0o666 & ~_umask()


def exists_error(path: str) -> OutputFileError:
    """The error for writing over the existing file ``path`` without ``overwrite``."""
    return OutputFileError("file exists; refusing to overwrite it", path=path,
                           hint="pass overwrite=True (or --force on the command line) to replace it")


def check_target(path, overwrite: bool) -> None:
    """Raise :class:`OutputFileError` unless ``path`` may be written: it does not exist,
    or it is a regular file (or a link to one) and ``overwrite`` is true. A folder,
    device, FIFO, socket or broken link is never replaced, whatever ``overwrite``.
    """
    path = os.fspath(path)
    if os.path.isdir(path):
        raise OutputFileError("is a directory", path=path)
    if not os.path.lexists(path):
        return
    try:
        regular = stat.S_ISREG(os.stat(path).st_mode)
    except OSError:
        regular = False
    if not regular:
        raise OutputFileError("exists and is not a regular file (a device, FIFO, socket or broken link); "
                              "refusing to replace it, even with --force", path=path)
    if not overwrite:
        raise exists_error(path)


def atomic_write(path, payload: bytes, overwrite: bool) -> None:
    """Write ``payload`` to ``path`` via a fsynced temp file and an atomic rename.

    An overwritten file keeps its permission bits; a new one gets
    :func:`new_file_mode`.

    Raises :class:`OutputFileError` when ``path`` exists and ``overwrite`` is false
    (checked again at the rename, which never clobbers), when it exists and is
    not a regular file (:func:`check_target`), or cannot be written.
    """
    path = os.fspath(path)
    check_target(path, overwrite)
    directory = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(directory):
        raise OutputFileError(f"directory {directory!r} does not exist", path=path)
    try:
        mode = stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        mode = new_file_mode()
    try:
        tmp = tempfile.NamedTemporaryFile(
            dir=directory, prefix="." + os.path.basename(path)[:64] + ".", suffix=".tmp",
            delete=False)
    except OSError as exc:
        raise OutputFileError(f"cannot create a file in {directory!r}: "
                              f"{exc.strerror or exc}", path=path) from None
    try:
        with tmp:
            tmp.write(payload)
            tmp.flush()
            os.fsync(tmp.fileno())
        os.chmod(tmp.name, mode)
        if overwrite:
            os.replace(tmp.name, path)
        else:
            try:
                os.link(tmp.name, path)           # atomic, never clobbers
            except FileExistsError:
                raise exists_error(path) from None
            except OSError:                        # no hard links here
                if os.path.lexists(path):
                    raise exists_error(path) from None
                os.replace(tmp.name, path)
            else:
                os.unlink(tmp.name)
    except OutputFileError:
        _remove_quietly(tmp.name)
        raise
    except OSError as exc:
        _remove_quietly(tmp.name)
        raise OutputFileError(f"cannot write file: {exc.strerror or exc}", path=path) from None
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def remove_partial_writes(directory) -> list[str]:
    """Remove the temporary files that :func:`atomic_write` left in ``directory`` when its process
    was killed before the rename (regular files named ``.<name>.<8 characters>.tmp``); returns
    their names, sorted. For a folder only this process writes to (a rerun with ``--force``, a
    resumed run)."""
    gone = []
    try:
        entries = sorted(os.scandir(directory), key=lambda e: e.name)
    except OSError:
        return gone
    for e in entries:
        if _PARTIAL.fullmatch(e.name) and e.is_file(follow_symlinks=False):
            _remove_quietly(e.path)
            gone.append(e.name)
    return gone


def _remove_quietly(name: str) -> None:
    try:
        os.unlink(name)
    except OSError:
        pass

"""A second thread for the part of a step that the rest of the step does not wait for (opt-in).

SuperLU factorisations and NumPy's loops over large arrays release the GIL, so a harmonic map
solved here runs beside the caller's own (a decomposition step records its extrusion while it
places the record on the rebuilt mesh, and remembers the new extended base patch meanwhile; the
executor remembers an extended base patch while it places the cap). The functions given are pure:
a result is the same bits whichever thread computes it, and the order of the errors a caller
reports does not change.

``TEEMESH_THREADS=2`` turns it on (a process allowed one CPU keeps it off). It is off by default:
it takes a second CPU for a gain on patches of many thousand faces only (``benchmarks/
bench_threads.py``: 1.58x on the executor's step on 62,500 faces; on Catmull-Clark 6 of
``grow(5, 1)``, 106,496 faces, decompose 1.05x and rebuild 1.19x; docs/benchmarks.md). A SuperLU
factorisation must be let go in the thread that made it (SciPy frees its memory only there:
scipy/scipy#15921), so each thread keeps its own smoothing systems and a failed job's frames are
cleared in the worker; with that, the peak RSS is the same with the thread as without it.

One worker thread, started on first use (and again in a forked child, whose copy of the parent's
thread does not run). A pool's worker processes run their jobs at once (:func:`single_thread`), as
does a job submitted from the worker thread itself.
"""

from __future__ import annotations

import os
import threading
import traceback
from concurrent.futures import Future, ThreadPoolExecutor

__all__ = ["SMALL_FACES", "submit", "enabled", "in_worker", "single_thread"]

#: Patches of fewer faces than this are computed at once: below it a map is mostly Python-level
#: work, and two threads taking turns with the GIL cost more than the overlap saves.
SMALL_FACES = 4096

_state = {"pool": None, "pid": None}
_lock = threading.Lock()


def enabled() -> bool:
    """Whether jobs run in the worker thread: when ``TEEMESH_THREADS`` is an integer of 2 or more and
    this process may use two CPUs or more (off by default)."""
    try:
        wanted = int(os.environ.get("TEEMESH_THREADS", "1").strip() or "1")
    except ValueError:
        wanted = 1
    return wanted >= 2 and len(os.sched_getaffinity(0)) >= 2


def in_worker() -> bool:
    """Whether the caller runs in the worker thread."""
    return threading.current_thread().name.startswith("teemesh-background")


def single_thread() -> None:
    """Run this process's jobs at once from now on (the initializer of a pool's worker processes,
    which use the CPUs already)."""
    os.environ["TEEMESH_THREADS"] = "1"


def _at_once(fn, args, kwargs) -> Future:
    done: Future = Future()
    try:
        done.set_result(fn(*args, **kwargs))
    except BaseException as e:          # re-raised by .result(), in the caller's order
        done.set_exception(e)
    return done


def submit(fn, /, *args, inline: bool = False, **kwargs) -> Future:
    """``fn(*args, **kwargs)`` in the worker thread (at once in this one with ``inline``, when
    the thread is off, or from the worker itself); its :class:`~concurrent.futures.Future`."""
    if inline or not enabled() or in_worker():
        return _at_once(fn, args, kwargs)
    with _lock:
        if _state["pid"] != os.getpid():
            _state["pool"] = ThreadPoolExecutor(1, thread_name_prefix="teemesh-background")
            _state["pid"] = os.getpid()
        pool = _state["pool"]
    return pool.submit(_clearing_frames, fn, args, kwargs)


def _clearing_frames(fn, args, kwargs):
    try:
        return fn(*args, **kwargs)
    except BaseException as e:
        # the frames' locals (factorisations among them) are let go here, in the thread that made them
        traceback.clear_frames(e.__traceback__)
        raise

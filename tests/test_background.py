"""The background thread: where its jobs run, their errors, forks, and the same bytes with or without it."""

import multiprocessing
import os
import threading

import numpy as np
import pytest

from teemesh import background
from teemesh.decomposition import compare_meshes, decompose
from teemesh.geometry.records import records_checksum
from teemesh.mesh import catmull_clark, grow
from teemesh.tee import execute as _ex

two_cpus = pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="the worker thread needs two CPUs")


def _where() -> str:
    return threading.current_thread().name


@two_cpus
def test_a_job_runs_in_the_worker_thread_and_returns_or_raises_there(monkeypatch):
    monkeypatch.setenv("TEEMESH_THREADS", "2")
    assert background.enabled()
    assert background.submit(_where).result(timeout=60).startswith("teemesh-background")
    with pytest.raises(ZeroDivisionError):
        background.submit(divmod, 1, 0).result(timeout=60)
    # a job the worker submits runs at once there (one worker: waiting on the queue would hang)
    nested = background.submit(lambda: background.submit(_where).result()).result(timeout=60)
    assert nested.startswith("teemesh-background")


@pytest.mark.parametrize("value", [None, "1", "0", "off"])
def test_by_default_with_1_and_inline_the_job_runs_at_once_in_the_caller(value, monkeypatch):
    if value is None:
        monkeypatch.delenv("TEEMESH_THREADS", raising=False)
    else:
        monkeypatch.setenv("TEEMESH_THREADS", value)
    assert not background.enabled()
    assert background.submit(_where).result() == _where()
    monkeypatch.setenv("TEEMESH_THREADS", "2")
    assert background.submit(_where, inline=True).result() == _where()
    with pytest.raises(ZeroDivisionError):
        background.submit(divmod, 1, 0, inline=True).result()


def _child(q):
    q.put(background.submit(_where).result(timeout=60))


@two_cpus
def test_a_forked_child_starts_its_own_worker(monkeypatch):
    monkeypatch.setenv("TEEMESH_THREADS", "2")
    background.submit(_where).result(timeout=60)          # the parent's worker runs
    ctx = multiprocessing.get_context("fork")
    q = ctx.Queue()
    p = ctx.Process(target=_child, args=(q,))
    p.start()
    got = q.get(timeout=120)
    p.join(timeout=60)
    assert got.startswith("teemesh-background") and p.exitcode == 0


def test_single_thread_turns_the_worker_off(monkeypatch):
    monkeypatch.setenv("TEEMESH_THREADS", "2")
    background.single_thread()
    assert os.environ["TEEMESH_THREADS"] == "1" and not background.enabled()


def _round_trip(mesh):
    dec = decompose(mesh, orders=2)
    built = _ex.build(dec.program, dec.codebook, dec.seed).mesh
    assert compare_meshes(mesh, built, dec.vertex_map, dec.face_map)["exact"]
    return ([v.program for v in dec.variants], records_checksum(dec.codebook),
            [np.asarray(v.vertex_map).tobytes() for v in dec.variants], built.V.tobytes(), built.F.tobytes())


@two_cpus
@pytest.mark.parametrize("budget", [None, 1])
def test_the_worker_thread_gives_the_same_bytes(budget, monkeypatch):
    """Every patch through the thread (records beside placements, remembered patches computed ahead,
    the smoothing memo read from two threads), with the held-patch budget at one face too."""
    from teemesh.decomposition import synthesize as syn
    mesh = catmull_clark(grow(16, 2).mesh)
    monkeypatch.setenv("TEEMESH_THREADS", "1")
    want = _round_trip(mesh)
    monkeypatch.setenv("TEEMESH_THREADS", "2")
    monkeypatch.setattr(background, "SMALL_FACES", 0)
    if budget is not None:
        monkeypatch.setattr(syn, "HELD_PATCH_FACES", budget)
    ran = []
    submit = background.submit

    def counted(fn, *a, **k):
        ran.append(fn.__name__)
        return submit(fn, *a, **k)

    monkeypatch.setattr(background, "submit", counted)
    held, step = [], syn.Synthesis.step

    def stepped(self, j, col):
        step(self, j, col)
        held.append(len(self.ahead))

    monkeypatch.setattr(syn.Synthesis, "step", stepped)
    assert _round_trip(mesh) == want
    assert {"record_extrusion", "remember"} <= set(ran)
    assert max(held) == 1                          # a patch computed ahead waits for one step at most


def test_with_the_thread_off_no_patch_is_remembered_ahead(monkeypatch):
    """Off (the default), a remembered patch is computed when first read, as before the thread."""
    from teemesh.decomposition import synthesize as syn
    monkeypatch.setenv("TEEMESH_THREADS", "1")
    monkeypatch.setattr(background, "SMALL_FACES", 0)
    held, step = [], syn.Synthesis.step

    def stepped(self, j, col):
        step(self, j, col)
        held.append(len(self.ahead))

    monkeypatch.setattr(syn.Synthesis, "step", stepped)
    decompose(catmull_clark(grow(16, 2).mesh))
    assert held and max(held) == 0


@two_cpus
def test_a_factorisation_stays_in_the_thread_that_made_it(monkeypatch):
    """SciPy's SuperLU frees a factorisation only in the thread that made it (scipy/scipy#15921):
    each thread keeps its own smoothing systems, and clearing them clears the worker's in the worker."""
    from teemesh.geometry import patches
    monkeypatch.setenv("TEEMESH_THREADS", "2")
    _, Fp, bnd = _disk()
    patches.clear_smoothing_memo()
    V = np.random.default_rng(0).normal(size=(int(Fp.max()) + 1, 3))
    there = background.submit(patches.smooth_interior, V, Fp, bnd).result(timeout=60)
    assert len(patches._systems()) == 0                                         # not in this thread's
    assert background.submit(lambda: len(patches._systems())).result(timeout=60) == 1
    assert patches.smooth_interior(V, Fp, bnd).tobytes() == there.tobytes()    # made again here: the same bits
    patches.clear_smoothing_memo()
    assert len(patches._systems()) == 0
    assert background.submit(lambda: len(patches._systems())).result(timeout=60) == 0


def _disk():
    from teemesh.geometry.patches import submesh
    from teemesh.mesh.extrude import patch_boundary
    from teemesh.mesh.shapes import random_disk_patch
    whole = catmull_clark(grow(8, 3).mesh)
    faces, bnd = patch_boundary(whole, random_disk_patch(whole, np.random.default_rng(3), max_faces=60))
    Vp, Fp, ids = submesh(whole.V, whole.F, faces)
    return Vp, Fp, np.searchsorted(ids, whole.tail(bnd))


def _malloc_in_use() -> float:
    import ctypes
    import gc

    class Info(ctypes.Structure):
        _fields_ = [(n, ctypes.c_size_t) for n in ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks",
                                                    "fsmblks", "uordblks", "fordblks", "keepcost")]
    info = ctypes.CDLL(None).mallinfo2
    info.restype = Info
    gc.collect()
    m = info()
    return (m.uordblks + m.hblkhd) / 2**20


@two_cpus
@pytest.mark.skipif(not hasattr(__import__("ctypes").CDLL(None), "mallinfo2"), reason="needs glibc's mallinfo2")
def test_decompositions_with_the_worker_thread_leave_no_memory_behind(monkeypatch):
    """Before each thread kept its own systems, every decomposition with the thread on left SuperLU
    memory unfreed (made in the worker, let go in the main thread): this failed then."""
    monkeypatch.setenv("TEEMESH_THREADS", "2")
    monkeypatch.setattr(background, "SMALL_FACES", 0)
    mesh = catmull_clark(grow(2, 1).mesh, 3)
    decompose(mesh)
    before = _malloc_in_use()
    decompose(mesh)
    decompose(mesh)
    assert _malloc_in_use() - before < 1.0


def _fails_holding(x):
    held = [x]
    raise ValueError(f"failed holding {len(held)}")


@two_cpus
def test_a_failed_jobs_frames_let_go_of_their_locals_in_the_worker(monkeypatch):
    """A worker's error reaches the caller with its message and its frames' locals cleared there
    (a factorisation among them would otherwise be let go in the caller's thread)."""
    monkeypatch.setenv("TEEMESH_THREADS", "2")
    err = background.submit(_fails_holding, 7).exception(timeout=60)
    assert isinstance(err, ValueError) and str(err) == "failed holding 1"
    tb, names = err.__traceback__, []
    while tb is not None:
        if tb.tb_frame.f_code.co_name == "_fails_holding":
            names.append(tb.tb_frame.f_locals)
        tb = tb.tb_next
    assert names == [{}]


@two_cpus
def test_a_patch_computed_ahead_is_mapped_once(monkeypatch):
    """A remembered patch computed ahead and not read by the next step joins the held patches: no
    patch is mapped twice while the held-patch budget does not bind."""
    from teemesh.decomposition import synthesize as syn
    monkeypatch.setenv("TEEMESH_THREADS", "2")
    monkeypatch.setattr(background, "SMALL_FACES", 0)
    mapped, remember_rows = [], _ex.remember_rows

    def counted(faces, rows, ref, **k):              # (remember, computing ahead, calls it too)
        mapped.append(tuple(np.sort(faces).tolist()))
        return remember_rows(faces, rows, ref, **k)

    monkeypatch.setattr(_ex, "remember_rows", counted)
    decompose(catmull_clark(grow(16, 2).mesh))
    assert mapped and len(mapped) == len(set(mapped))

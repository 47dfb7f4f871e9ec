"""Pictures of quad meshes: a small NumPy z-buffer rasteriser, PNG output, image grids.

``render_mesh(V, F)`` shades a mesh from a view ``(azimuth, elevation)`` in
degrees with ``z`` up: azimuth 0, elevation 0 looks along ``+y`` (x to the right),
azimuth 90 looks along ``-x``, elevation 90 looks straight down. The mesh (or
the points ``fit``) is framed to fill the image with a margin. Faces are flat
shaded (Lambert + ambient, two-sided, a light just above and left of the viewer),
the polygon edges are drawn as thin dark lines faded out on faces only a few
pixels wide, and the background is pure white. Anti-aliasing is by
supersampling (``supersample=k`` renders at ``k`` times the size and averages).

Polygons are fan-triangulated and scan-converted all at once (each triangle
row's span of pixel centres is solved from its edge functions, so only covered
pixels are generated); the z-buffer keeps, per pixel, the nearest fragment
(ties: the lowest face id), so the same inputs always give the same pixels.
About 2 s for a 10^5-face mesh at 480 x 480 on one CPU core
(``benchmarks/bench_render.py``).

``write_png`` writes an RGB image as a PNG with :mod:`zlib` alone (no PIL),
atomically; ``grid`` composes images with optional labels drawn in a built-in
bitmap font; ``loop_colors`` colours a set of disjoint face loops;
``construction_strip`` renders a sequence of meshes (a shape growing extrusion
by extrusion) in one framing.
"""

from __future__ import annotations

import base64
import functools
import struct
import zlib

import numpy as np

__all__ = ["render_mesh", "write_png", "png_bytes", "grid", "text_image", "disjoint_loops", "loop_colors",
           "construction_strip", "BASE_COLOR", "HIGHLIGHT_COLOR", "CAP_COLOR"]

BASE_COLOR = (0.74, 0.81, 0.92)
"""Default face colour (linear RGB in [0, 1]): a light steel blue."""
HIGHLIGHT_COLOR = (0.96, 0.55, 0.22)
"""Colour of the newest face loop in a construction strip."""
CAP_COLOR = (0.99, 0.80, 0.52)
"""Colour of the newest cap in a construction strip."""
_EDGE_COLOR = np.array([0.13, 0.14, 0.18])
_AMBIENT, _DIFFUSE = 0.42, 0.58
_FOV_DEG = 30.0
_MARGIN = 0.06
_CHUNK = 1 << 21          # fragments evaluated at once


# ----------------------------------------------------------------------------- camera

def _camera(view) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(d, right, up)`` unit vectors: ``d`` from the target towards the eye."""
    az, el = np.radians(float(view[0])), np.radians(float(view[1]))
    d = np.array([np.cos(el) * np.sin(az), -np.cos(el) * np.cos(az), np.sin(el)])
    world_up = np.array([0.0, 0.0, 1.0])
    if abs(d @ world_up) > 1.0 - 1e-9:          # straight down or up: keep x to the right
        world_up = np.array([-np.sin(az), np.cos(az), 0.0]) * np.sign(d[2])
    right = np.cross(world_up, d)
    right /= np.linalg.norm(right)
    return d, right, np.cross(d, right)


def _project(V: np.ndarray, fit: np.ndarray, view, size, perspective: bool):
    """Screen coordinates ``(n, 2)`` in pixels (x right, y down), depth key ``(n,)``
    (larger is nearer, affine in screen space) and the eye position (``None`` if orthographic)."""
    W, H = size
    d, right, up = _camera(view)
    centre = 0.5 * (fit.min(axis=0) + fit.max(axis=0))
    radius = float(np.linalg.norm(fit - centre, axis=1).max()) or 1.0

    def camera_coords(P):
        Q = P - centre
        return Q @ right, Q @ up, Q @ d

    if perspective:
        dist = radius / np.sin(np.radians(_FOV_DEG) / 2) * 1.05
        eye = centre + dist * d

        def to_plane(P):
            x, y, z = camera_coords(P)
            w = dist - z                       # distance in front of the eye, > 0
            return np.stack([x / w, y / w], axis=1), 1.0 / w
    else:
        eye = None

        def to_plane(P):
            x, y, z = camera_coords(P)
            return np.stack([x, y], axis=1), z

    plane_fit, _ = to_plane(fit)
    lo, hi = plane_fit.min(axis=0), plane_fit.max(axis=0)
    extent = np.maximum(hi - lo, 1e-12)
    scale = (1.0 - 2 * _MARGIN) * min(W / extent[0], H / extent[1])
    mid = 0.5 * (lo + hi)
    plane, depth = to_plane(V)
    screen = np.empty_like(plane)
    screen[:, 0] = W / 2 + (plane[:, 0] - mid[0]) * scale
    screen[:, 1] = H / 2 - (plane[:, 1] - mid[1]) * scale
    return screen, depth, eye


# ----------------------------------------------------------------------------- raster

def _unit_scale(V: np.ndarray, fit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``V`` and ``fit`` scaled by the power of two that brings the extent of ``fit``
    near 1: exact in floating point (the picture of an ordinary mesh keeps its
    bits), and meshes at 1e300 or 1e-300 render like any other."""
    if len(fit) == 0:
        return V, fit
    half = (0.5 * fit.max(axis=0) - 0.5 * fit.min(axis=0)).max()      # no overflow near the float limit
    if not half > 0:
        return V, fit
    e = int(np.frexp(half)[1])
    return np.ldexp(V, -e), np.ldexp(fit, -e)


def _triangles(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fan triangulation of the rows of ``F`` (padded with ``-1``): ``(t, 3)`` corners, ``(t,)`` face ids."""
    tris, owner = [], []
    for k in range(1, F.shape[1] - 1):
        ok = F[:, k + 1] >= 0
        tris.append(np.stack([F[ok, 0], F[ok, k], F[ok, k + 1]], axis=1))
        owner.append(np.flatnonzero(ok))
    return np.concatenate(tris), np.concatenate(owner)


def _rasterise(S: np.ndarray, Z: np.ndarray, T: np.ndarray, owner: np.ndarray, W: int, H: int) -> np.ndarray:
    """Per-pixel face id ``(H*W,) int64`` (``-1``: background) of the nearest fragment.

    A pixel belongs to a triangle when its centre lies inside (edges included).
    Scanline conversion, vectorised over all triangles at once: each triangle
    row's span of pixel centres is solved from the three edge functions, so
    only covered pixels are ever generated. Depth is interpolated with the
    barycentric weights (``Z`` is affine in screen space); per pixel the
    largest ``Z`` wins, ties to the lowest face id.
    """
    best_z = np.full(W * H, -np.inf)
    best_f = np.full(W * H, -1, dtype=np.int64)
    P = S[T]                                                    # (t, 3, 2)
    area = ((P[:, 1, 0] - P[:, 0, 0]) * (P[:, 2, 1] - P[:, 0, 1])
            - (P[:, 1, 1] - P[:, 0, 1]) * (P[:, 2, 0] - P[:, 0, 0]))
    flip = area < 0                                             # orient every triangle positively
    T = T.copy()
    T[flip, 1], T[flip, 2] = T[flip, 2], T[flip, 1].copy()
    P = S[T]
    area = np.abs(area)
    y0 = np.maximum(np.ceil(P[:, :, 1].min(axis=1) - 0.5), 0).astype(np.int64)
    y1 = np.minimum(np.floor(P[:, :, 1].max(axis=1) - 0.5), H - 1).astype(np.int64)
    keep = np.flatnonzero((area > 1e-12) & (y1 >= y0) & (P[:, :, 0].max(axis=1) >= 0)
                          & (P[:, :, 0].min(axis=1) <= W))
    # edge i runs from corner i+1 to corner i+2: e_i(x, y) = A x + B y + C >= 0 inside
    a, b = P[:, [1, 2, 0]], P[:, [2, 0, 1]]
    A = -(b[..., 1] - a[..., 1])
    B = b[..., 0] - a[..., 0]
    C = -B * a[..., 1] - A * a[..., 0]
    rows = y1 - y0 + 1
    span = np.minimum(np.ptp(P[keep, :, 0], axis=1), W) + 2          # fragments per row, at most
    bounds = np.concatenate([[0], np.cumsum(rows[keep] * span)])
    for lo_i, hi_i in _chunks(bounds, _CHUNK):
        t = keep[lo_i:hi_i]
        tr = np.repeat(t, rows[t])                              # one entry per triangle row
        y = y0[tr] + (np.arange(len(tr)) - np.repeat(np.cumsum(rows[t]) - rows[t], rows[t]))
        yc = y + 0.5
        lo = np.full(len(tr), -np.inf)
        hi = np.full(len(tr), np.inf)
        empty = np.zeros(len(tr), dtype=bool)
        for i in range(3):
            Ai, val = A[tr, i], B[tr, i] * yc + C[tr, i]
            with np.errstate(divide="ignore", invalid="ignore"):
                x = -val / Ai
            lo = np.where(Ai > 0, np.maximum(lo, x), lo)
            hi = np.where(Ai < 0, np.minimum(hi, x), hi)
            empty |= (Ai == 0) & (val < 0)
        tol = 1e-9 * (1.0 + np.abs(lo))
        xl = np.maximum(np.ceil(lo - 0.5 - tol), 0)
        xr = np.minimum(np.floor(hi - 0.5 + 1e-9 * (1.0 + np.abs(hi))), W - 1)
        count = np.where(empty | ~(xr >= xl), 0, xr - xl + 1).astype(np.int64)
        if not count.any():
            continue
        tp = np.repeat(tr, count)                               # one entry per fragment
        px = np.repeat(xl.astype(np.int64), count) + (np.arange(len(tp)) - np.repeat(np.cumsum(count) - count, count))
        py = np.repeat(y, count)
        cx, cy = px + 0.5, py + 0.5
        w = A[tp] * cx[:, None] + B[tp] * cy[:, None] + C[tp]   # (k, 3) barycentric weights x area
        z = np.einsum("ij,ij->i", w, Z[T[tp]]) / area[tp]
        pix = py * W + px
        face = owner[tp]
        order = np.lexsort((face, -z, pix))                     # per pixel: nearest, then lowest face id
        pix, z, face = pix[order], z[order], face[order]
        first = np.ones(len(pix), dtype=bool)
        first[1:] = pix[1:] != pix[:-1]
        pix, z, face = pix[first], z[first], face[first]
        better = (z > best_z[pix]) | ((z == best_z[pix]) & (face < best_f[pix]))
        best_z[pix[better]] = z[better]
        best_f[pix[better]] = face[better]
    return best_f


def _chunks(bounds: np.ndarray, limit: int):
    """Consecutive index ranges ``(i, j)`` whose cost ``bounds[j] - bounds[i]`` stays near ``limit``."""
    i, n = 0, len(bounds) - 1
    while i < n:
        j = max(i + 1, int(np.searchsorted(bounds, bounds[i] + limit, side="right")) - 1)
        yield i, min(j, n)
        i = min(j, n)


def _segment_distance(P: np.ndarray, A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Distance ``(k,)`` from points ``P`` to segments ``AB`` (all ``(k, 2)``)."""
    AB = B - A
    L2 = np.einsum("ij,ij->i", AB, AB)
    t = np.clip(np.einsum("ij,ij->i", P - A, AB) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    return np.linalg.norm(P - A - t[:, None] * AB, axis=1)


def _face_normals(V: np.ndarray, F: np.ndarray, degree: np.ndarray) -> np.ndarray:
    """Unit normals ``(m, 3)`` (Newell's method over each polygon's corners)."""
    N = np.zeros((len(F), 3))
    for k in range(F.shape[1]):
        nxt = np.where((k + 1 < degree), F[:, (k + 1) % F.shape[1]], F[:, 0])
        ok = k < degree
        a, b = V[F[ok, k]], V[nxt[ok]]
        N[ok] += np.cross(a, b)
    norm = np.linalg.norm(N, axis=1, keepdims=True)
    return N / np.where(norm > 0, norm, 1.0)


def render_mesh(V, F, *, size=(480, 480), view=(-35.0, 25.0), face_colors=None, edges: bool = True,
                perspective: bool = True, supersample: int = 2, fit=None) -> np.ndarray:
    """Render a polygon mesh, flat shaded, with its edges drawn.

    Parameters
    ----------
    V : (n, 3) float64
    F : (m, k) int64
        Polygons (quads, triangles, or rows padded with ``-1``).
    size : (W, H) int
        Image width and height in pixels.
    view : (azimuth_deg, elevation_deg)
        See the module docstring (``z`` is up).
    face_colors : (m, 3) float in [0, 1] or uint8, optional
        Per-face colour; default :data:`BASE_COLOR`.
    edges : bool
        Draw the polygon edges (thin, dark; faded out on faces under ~10 pixels wide).
    perspective : bool
        Perspective camera (30 degree field of view) or orthographic.
    supersample : int
        Anti-aliasing factor (1: none).
    fit : (p, 3) float64, optional
        Points the view is framed on (default ``V``); a common ``fit`` gives
        several meshes the same framing.

    Returns
    -------
    (H, W, 3) uint8
        White background.
    """
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    W, H = int(size[0]), int(size[1])
    ss = int(supersample)
    if V.ndim != 2 or V.shape[1] != 3 or F.ndim != 2 or F.shape[1] < 3 or W < 1 or H < 1 or ss < 1:
        raise ValueError("render_mesh needs V (n, 3), F (m, k>=3), a positive size and supersample >= 1")
    degree = (F >= 0).sum(axis=1)
    if len(F) and (F.max() >= len(V) or (degree < 3).any()):
        raise ValueError("F refers to a missing vertex or has a face with fewer than 3 corners")
    if len(F) == 0:
        return np.full((H, W, 3), 255, dtype=np.uint8)
    fit = V[np.unique(F[F >= 0])] if fit is None else np.asarray(fit, dtype=np.float64).reshape(-1, 3)
    if not (np.isfinite(V).all() and np.isfinite(fit).all() and np.isfinite(np.asarray(view, dtype=float)).all()):
        raise ValueError("render_mesh needs finite vertex positions and a finite view")
    V, fit = _unit_scale(V, fit)
    S, Z, eye = _project(V, fit, view, (W * ss, H * ss), perspective)
    T, owner = _triangles(F)
    face_of_pixel = _rasterise(S, Z, T, owner, W * ss, H * ss)
    covered = np.flatnonzero(face_of_pixel >= 0)
    f = face_of_pixel[covered]

    if face_colors is None:
        colors = np.broadcast_to(np.asarray(BASE_COLOR, dtype=np.float64), (len(F), 3))
    else:
        colors = np.asarray(face_colors)
        colors = colors / 255.0 if colors.dtype == np.uint8 else colors.astype(np.float64)
        if colors.shape != (len(F), 3):
            raise ValueError(f"face_colors must be ({len(F)}, 3), got {colors.shape}")
    N = _face_normals(V, F, degree)
    corners = np.where(F >= 0, F, F[:, :1])
    centroid = (V[corners] * (F >= 0)[..., None]).sum(axis=1) / degree[:, None]
    d, right, up = _camera(view)
    to_eye = (eye - centroid) if perspective else np.broadcast_to(d, centroid.shape)
    N = np.where((np.einsum("ij,ij->i", N, to_eye) < 0)[:, None], -N, N)
    light = -0.3 * right + 0.25 * up + 1.0 * d
    light /= np.linalg.norm(light)
    shade = _AMBIENT + _DIFFUSE * np.clip(N @ light, 0.0, 1.0)
    rgb = colors[f] * shade[f, None]

    if edges:
        P = np.stack([covered % (W * ss) + 0.5, covered // (W * ss) + 0.5], axis=1)
        dist = np.full(len(f), np.inf)
        for k in range(F.shape[1]):
            ok = k < degree[f]
            a = F[f[ok], k]
            nxt = np.where(k + 1 < degree[f[ok]], F[f[ok], (k + 1) % F.shape[1]], F[f[ok], 0])
            dist[ok] = np.minimum(dist[ok], _segment_distance(P[ok], S[a], S[nxt]))
        Sx, Sy = S[corners, 0], S[corners, 1]
        area = 0.5 * np.abs((Sx * np.roll(Sy, -1, axis=1) - np.roll(Sx, -1, axis=1) * Sy).sum(axis=1))
        width = np.sqrt(area) / ss                                 # face size in output pixels
        fade = np.clip((width - 3.0) / 7.0, 0.0, 1.0) * 0.85
        half = 0.55 * ss                                           # line half-width in samples
        alpha = np.clip(1.0 - (dist - half) / ss, 0.0, 1.0) * fade[f]
        rgb = rgb * (1 - alpha[:, None]) + _EDGE_COLOR * alpha[:, None]
    image = np.ones((H * ss, W * ss, 3))
    image.reshape(-1, 3)[covered] = rgb
    if ss > 1:
        image = image.reshape(H, ss, W, ss, 3).mean(axis=(1, 3))
    return np.clip(np.rint(image * 255.0), 0, 255).astype(np.uint8)


# ----------------------------------------------------------------------------- colours

def _hsv(h: np.ndarray, s: float, v: float) -> np.ndarray:
    """``(k, 3)`` RGB of hues ``h`` in [0, 1)."""
    i = np.floor(h * 6).astype(int) % 6
    f = h * 6 - np.floor(h * 6)
    p, q, t = v * (1 - s), v * (1 - f * s), v * (1 - (1 - f) * s)
    table = np.stack([np.stack([np.full_like(h, v), t, np.full_like(h, p)], 1),
                      np.stack([q, np.full_like(h, v), np.full_like(h, p)], 1),
                      np.stack([np.full_like(h, p), np.full_like(h, v), t], 1),
                      np.stack([np.full_like(h, p), q, np.full_like(h, v)], 1),
                      np.stack([t, np.full_like(h, p), np.full_like(h, v)], 1),
                      np.stack([np.full_like(h, v), np.full_like(h, p), q], 1)], axis=0)
    return table[i, np.arange(len(h))]


def disjoint_loops(loops) -> list[np.ndarray]:
    """A maximal set of face loops no two of which share a face, as face-id arrays.

    Loops are taken shortest first (ties: lowest id) and kept when they share
    no face with a kept one, so the result favours the short parallel rings
    that extrusions make.

    Parameters
    ----------
    loops : teemesh.mesh.FaceLoops

    Returns
    -------
    list of (L,) int64
        The faces of each kept loop, in the order kept.
    """
    n_faces = len(loops.pass_loop) // 2
    used = np.zeros(n_faces, dtype=bool)
    by_loop = np.argsort(loops.pass_loop, kind="stable")
    starts = np.searchsorted(loops.pass_loop[by_loop], np.arange(len(loops.lengths) + 1))
    kept = []
    for k in np.lexsort((np.arange(len(loops.lengths)), loops.lengths)):
        faces = np.unique(by_loop[starts[k]:starts[k + 1]] // 2)
        if not used[faces].any():
            used[faces] = True
            kept.append(faces)
    return kept


def loop_colors(loops, n_faces: int) -> np.ndarray:
    """Face colours ``(m, 3) float64`` showing the loops of :func:`disjoint_loops`.

    Each kept loop gets its own hue (golden-ratio steps round the colour
    wheel); faces on no kept loop are a pale :data:`BASE_COLOR`.

    Parameters
    ----------
    loops : teemesh.mesh.FaceLoops
    n_faces : int
    """
    colors = np.tile(np.asarray(BASE_COLOR) * 0.8 + 0.2, (n_faces, 1))
    kept = disjoint_loops(loops)
    palette = _hsv((np.arange(len(kept)) * 0.6180339887) % 1.0, 0.6, 0.95)
    for faces, c in zip(kept, palette):
        colors[faces] = c
    return colors


# ----------------------------------------------------------------------------- PNG

def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def png_bytes(image) -> bytes:
    """The PNG encoding of an ``(H, W, 3)`` (RGB) or ``(H, W)`` (grey) uint8 image.

    Every row uses the ``Sub`` filter; zlib level 9; no ancillary chunks, so
    the bytes depend on the pixels only.
    """
    img = np.asarray(image)
    if img.dtype != np.uint8 or img.ndim not in (2, 3) or (img.ndim == 3 and img.shape[2] != 3) or 0 in img.shape:
        raise ValueError(f"expected a non-empty (H, W, 3) or (H, W) uint8 image, got {img.shape} {img.dtype}")
    H, W = img.shape[:2]
    channels = 1 if img.ndim == 2 else 3
    rows = img.reshape(H, W * channels).astype(np.int16)
    sub = rows.copy()
    sub[:, channels:] -= rows[:, :-channels]
    raw = np.empty((H, W * channels + 1), dtype=np.uint8)
    raw[:, 0] = 1
    raw[:, 1:] = (sub % 256).astype(np.uint8)
    header = struct.pack(">IIBBBBB", W, H, 8, 0 if channels == 1 else 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", header) + _chunk(b"IDAT", zlib.compress(raw.tobytes(), 9))
            + _chunk(b"IEND", b""))


def write_png(path, image, *, overwrite: bool = True) -> None:
    """Write ``image`` as a PNG, atomically (:func:`teemesh._files.atomic_write`).

    Callers that must not replace a user's file check first (the commands
    refuse without ``--force``) or pass ``overwrite=False``.
    """
    from ._files import atomic_write

    atomic_write(path, png_bytes(image), overwrite)


# ----------------------------------------------------------------------------- text and grids

# A 7x12 bitmap font of printable ASCII 32..126 (DejaVu Sans Mono Bold, 10 pt, thresholded),
# the glyphs' rows of 7 bits packed big-endian, zlib, base64.
_FONT_W, _FONT_H = 7, 12
_FONT_DATA = (
    "eNpdU89r01Acf1lK20NIi6eAIe2fkA2ZRcJa8eq/oGQUfxxazS5bZFm2LtCetpxlh/4JKoHtMGYToqvCZj3p1GEbeshBWCmFpbVr"
    "n9+XtlPMIXn5vM/3+/m8z3sPodlDzUXiyTQqwbDwLTkF6ed4v4gvT7cQkob3Ku57rKVziRvS/gr/9HMLIdkxTKuH9bB81okDNMpw"
    "nJimafiKshuNoy8rl2+m8yCEr3JbM3qEF+XwR+tfmwEwA++720xSNiIcQkVTOFJ7bzWEYqS3mA9A/YQXl8ucPga67fISk8I2QvwL"
    "q9DEZQaYH/gllhE6AD4ynlyo3QMoT3gGwylOGboXdyz/rBsAyMJHv7/ghzY8e6qOWB4suOU49F8/ERJG6CyLKRwapWinlb+SiVnP"
    "ZUSZIvMbuxu/bxUb9rs+Xbm5WMRjCQjYzHb6XXwFlgoZ2XGMHpgfVQVJ7Y2hVaKf0UdGDAOI3Qo+zygwimmi3DD3CLNupnC/2z4G"
    "sM7yGaXdAVCCXB1Dh3Lmx5I2OFwkQpPgs7Ad7AhjbAoE9Bs/j9Z7/ieEomfddt286dvEUgqfi7L9F3RKBOy8tPLHJJCMxPNhnmPF"
    "cyssCYRRCTMVAFjfsR6fVgkYX3g2ws2aDpYuzjzX3CPlTBHmoA7yHHOKy3KbsEeTswAOEyhnl0r0XDTCIMqYogLSvsfR/8/mP+NE"
    "ld5sCmsg5BxiSR0EkCeKVV97jmGRdXTGmtoLdAKm8hjHbgNTHAxCAbKZTb9uZgOvKTnDQFfDPFFCIGeJJI+6rTC8eX+XH2qD3oEO"
    "0YV2GUGA6VTt19dXD4/Idh9el4MQBLJmEzC0NDKiiK0RoTVohx4My2R1oU9FVe8Q5vxwMOsZt/xGNUtWRJnC6iRPlJQ/1nBtFZjU"
    "jtWupBaJENcNCpBuWVLQoL9c5smZp7YjnNKyS3QMJdO5Unh9c9Ca4TPLRlQKI/Mmt+wP7z5mnw=="
)


@functools.lru_cache(maxsize=1)
def _glyphs() -> np.ndarray:
    """``(95, 12, 7) bool`` glyph bitmaps of ASCII 32..126."""
    bits = np.unpackbits(np.frombuffer(zlib.decompress(base64.b64decode(_FONT_DATA)), dtype=np.uint8))
    return bits[: 95 * _FONT_H * _FONT_W].reshape(95, _FONT_H, _FONT_W).astype(bool)


def text_image(text: str, *, scale: int = 1, color=(40, 40, 48)) -> np.ndarray:
    """``(12*scale, 7*scale*len(text), 3) uint8`` of ``text`` on white (non-ASCII drawn as ``?``)."""
    glyphs = _glyphs()
    codes = np.array([ord(c) - 32 if 32 <= ord(c) < 127 else ord("?") - 32 for c in text] or [0])
    mask = glyphs[codes].transpose(1, 0, 2).reshape(_FONT_H, -1)
    mask = np.repeat(np.repeat(mask, scale, axis=0), scale, axis=1)
    out = np.full(mask.shape + (3,), 255, dtype=np.uint8)
    out[mask] = color
    return out


def _paste(canvas: np.ndarray, img: np.ndarray, top: int, left: int) -> None:
    h = min(img.shape[0], canvas.shape[0] - top)
    w = min(img.shape[1], canvas.shape[1] - left)
    canvas[top:top + h, left:left + w] = img[:h, :w]


def grid(images, ncols: int, labels=None, *, gap: int = 8, label_scale: int = 1) -> np.ndarray:
    """Images in rows of ``ncols``, each centred in its cell, labels under them.

    A column is as wide as its widest image and a row as tall as its tallest
    (plus the label line), so equal images give a regular grid.

    Parameters
    ----------
    images : sequence of (h, w, 3) uint8
    ncols : int
    labels : sequence of str, optional
        One per image (cut to the column width).
    gap : int
        White pixels around and between the cells.
    label_scale : int
        Font scale of the labels (the font is 7 x 12 pixels).

    Returns
    -------
    (H, W, 3) uint8
        White background.
    """
    images = [np.asarray(im) for im in images]
    if not images or ncols < 1:
        raise ValueError("grid needs at least one image and ncols >= 1")
    if labels is not None and len(labels) != len(images):
        raise ValueError(f"{len(labels)} labels for {len(images)} images")
    ncols = min(ncols, len(images))
    nrows = -(-len(images) // ncols)
    widths = [max(im.shape[1] for im in images[c::ncols]) for c in range(ncols)]
    heights = [max(im.shape[0] for im in images[r * ncols:(r + 1) * ncols]) for r in range(nrows)]
    lh = (_FONT_H * label_scale + 4) if labels is not None else 0
    lefts = gap + np.concatenate([[0], np.cumsum(np.add(widths, gap))])
    tops = gap + np.concatenate([[0], np.cumsum(np.add(heights, lh + gap))])
    canvas = np.full((int(tops[-1]), int(lefts[-1]), 3), 255, dtype=np.uint8)
    for i, im in enumerate(images):
        r, c = divmod(i, ncols)
        top, left, cw, ch = int(tops[r]), int(lefts[c]), widths[c], heights[r]
        _paste(canvas, im, top + (ch - im.shape[0]) // 2, left + (cw - im.shape[1]) // 2)
        if labels is not None:
            label = text_image(str(labels[i]), scale=label_scale)[:, :cw]
            _paste(canvas, label, top + ch + 2, left + (cw - label.shape[1]) // 2)
    return canvas


def construction_strip(meshes, *, new_faces=None, cap_faces=None, labels=None, size=(200, 200),
                       view=(-35.0, 25.0), ncols: int = 8) -> np.ndarray:
    """A shape growing step by step, every frame in one framing (fitted on all frames' vertices).

    Parameters
    ----------
    meshes : sequence of (V, F)
        The meshes in order (e.g. the seed, then the mesh after each extrusion).
    new_faces, cap_faces : sequence of (k,) int64 or None, optional
        Per frame, the faces to highlight (the newest loop, the newest cap).
    labels : sequence of str, optional
    size, view : as in :func:`render_mesh`
    ncols : int

    Returns
    -------
    (H, W, 3) uint8
    """
    meshes = [(np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64)) for V, F in meshes]
    if not meshes:
        raise ValueError("construction_strip needs at least one mesh")
    fit = np.concatenate([V for V, _ in meshes])
    frames = []
    for i, (V, F) in enumerate(meshes):
        colors = np.tile(np.asarray(BASE_COLOR), (len(F), 1))
        if cap_faces is not None and cap_faces[i] is not None:
            colors[np.asarray(cap_faces[i], dtype=np.int64)] = CAP_COLOR
        if new_faces is not None and new_faces[i] is not None:
            colors[np.asarray(new_faces[i], dtype=np.int64)] = HIGHLIGHT_COLOR
        frames.append(render_mesh(V, F, size=size, view=view, face_colors=colors, fit=fit))
    return grid(frames, ncols, labels)

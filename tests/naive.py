"""Slow, obviously correct references for the hidden-surface tests (brute-force numpy).

Everything works on sample points of the image plane (pixel centres of a small grid, or any
(M, 2) points) of a batch whose larger z is nearer (NPC). Nothing here depends on the
renderer's pipeline: ``to_npc_like`` is a minimal projection written for the tests.
"""
from __future__ import annotations

import numpy as np

from vrender.renderer.model.batch import Polys


def pixel_centres(n: int, lo: float = -1.0, hi: float = 1.0) -> np.ndarray:
    """(n * n, 2) centres of an n x n grid of square pixels over [lo, hi]^2, row-major."""
    c = lo + (np.arange(n) + 0.5) * (hi - lo) / n
    xx, yy = np.meshgrid(c, c)
    return np.column_stack([xx.ravel(), yy.ravel()])


def _plane(poly: np.ndarray):
    """Newell normal (unnormalised) and offset of a (m, 3) planar polygon."""
    nrm = np.zeros(3)
    nxt = np.roll(poly, -1, axis=0)
    nrm[0] = np.sum((poly[:, 1] - nxt[:, 1]) * (poly[:, 2] + nxt[:, 2]))
    nrm[1] = np.sum((poly[:, 2] - nxt[:, 2]) * (poly[:, 0] + nxt[:, 0]))
    nrm[2] = np.sum((poly[:, 0] - nxt[:, 0]) * (poly[:, 1] + nxt[:, 1]))
    return nrm, -nrm @ poly.mean(axis=0)


def inside(poly_xy: np.ndarray, pts: np.ndarray, tol: float = 1e-12) -> np.ndarray:
    """(M,) bool: points inside or on a convex polygon's xy projection (either orientation)."""
    a = poly_xy
    b = np.roll(poly_xy, -1, axis=0)
    e = ((b[:, 0] - a[:, 0])[None, :] * (pts[:, 1:2] - a[:, 1][None, :])
         - (b[:, 1] - a[:, 1])[None, :] * (pts[:, 0:1] - a[:, 0][None, :]))
    area2 = np.sum(a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1])
    if abs(area2) <= 1e-24:
        return np.zeros(len(pts), bool)
    if area2 < 0:
        e = -e
    # e is the edge length times the distance from the edge's line: a distance tolerance
    length = np.maximum(np.hypot(b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]), 1e-300)
    # the box matters for slivers, whose edges' lines nearly coincide beyond the polygon
    lo, hi = poly_xy.min(axis=0) - tol, poly_xy.max(axis=0) + tol
    in_box = np.all((pts >= lo) & (pts <= hi), axis=1)
    return in_box & np.all(e >= -tol * length[None, :], axis=1)


def edge_distance(poly_xy: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """(M,) distance of each point to the polygon's boundary in xy."""
    a = poly_xy
    b = np.roll(poly_xy, -1, axis=0)
    ab = b - a
    ap = pts[:, None, :] - a[None, :, :]
    denom = np.maximum(np.sum(ab * ab, axis=1), 1e-300)
    t = np.clip(np.sum(ap * ab[None], axis=2) / denom[None], 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.sqrt(np.min(np.sum((pts[:, None, :] - closest) ** 2, axis=2), axis=1))


def depth_at(poly: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """(M,) z of the polygon's plane over each point (nan if seen edge-on)."""
    nrm, d = _plane(poly[:, :3])
    if abs(nrm[2]) <= 1e-14 * max(1.0, np.abs(nrm).max()):
        return np.full(len(pts), np.nan)
    return -(nrm[0] * pts[:, 0] + nrm[1] * pts[:, 1] + d) / nrm[2]


def visible(polys: Polys, pts: np.ndarray, tie: float = 1e-7):
    """Per point the face of the polygon nearest the eye (largest z) among those covering it.

    Returns (M,) int64 face ids (-1 for background) and (M,) bool ``tied``: points where the
    two nearest covering polygons are within ``tie`` in z, so the answer is not well defined.
    """
    m = len(pts)
    best = np.full(m, -np.inf)
    second = np.full(m, -np.inf)
    face = np.full(m, -1, np.int64)
    for f in range(polys.n_faces):
        poly = polys.polygon(f)
        hit = inside(poly[:, :2], pts)
        if not hit.any():
            continue
        z = np.full(m, -np.inf)
        z[hit] = depth_at(poly, pts[hit])
        z = np.where(np.isnan(z), -np.inf, z)
        nearer = z > best
        second = np.where(nearer, best, np.maximum(second, z))
        face = np.where(nearer, polys.face[f], face)
        best = np.where(nearer, z, best)
    with np.errstate(invalid="ignore"):
        tied = np.isfinite(second) & (best - second < tie)
    return face, tied


def painter(polys: Polys, pts: np.ndarray) -> np.ndarray:
    """(M,) face painted last over each point when the polygons are painted in batch order."""
    face = np.full(len(pts), -1, np.int64)
    for f in range(polys.n_faces):
        poly = polys.polygon(f)
        face[inside(poly[:, :2], pts)] = polys.face[f]
    return face


def near_edges(polys: Polys, pts: np.ndarray, dist: float) -> np.ndarray:
    """(M,) bool: points within ``dist`` of the xy boundary of some polygon."""
    near = np.zeros(len(pts), bool)
    for f in range(polys.n_faces):
        poly = polys.polygon(f)[:, :2]
        lo, hi = poly.min(axis=0) - dist, poly.max(axis=0) + dist
        box = np.all((pts >= lo) & (pts <= hi), axis=1)
        if box.any():
            near[box] |= edge_distance(poly, pts[box]) <= dist
    return near


def compare(reference: Polys, ordered: Polys, n: int = 64, edge_px: float = 1.0):
    """Painter of ``ordered`` against the naive visibility of ``reference`` on an n x n grid.

    Returns the (M,) bool mask of pixels that disagree, leaving out those within ``edge_px``
    pixels of an input edge or where the nearest two surfaces tie.
    """
    pts = pixel_centres(n)
    want, tied = visible(reference, pts)
    got = painter(ordered, pts)
    skip = tied | near_edges(reference, pts, edge_px * 2.0 / n)
    return (want != got) & ~skip


def to_npc_like(world: Polys, eye: np.ndarray) -> Polys:
    """Project world polygons for an eye (x, y, z, w): an image-plane batch, larger z nearer.

    A point at infinity (w = 0) gives a parallel projection along -eye[:3], z the distance
    along eye[:3]; a finite eye gives a perspective onto the plane at unit distance looking at
    the origin, with z = 1 / depth (projective, so planes stay planes). x, y are scaled to
    roughly [-1, 1] for the bounding sphere of the points given.
    """
    eye = np.asarray(eye, float)
    p = world.xyzw[:, :3] / world.xyzw[:, 3:4]
    if eye[3] == 0:
        n = eye[:3] / np.linalg.norm(eye[:3])
        origin = np.zeros(3)
    else:
        origin = eye[:3] / eye[3]
        n = origin / np.linalg.norm(origin)
    up = np.array([0.0, 0.0, 1.0]) if abs(n[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(up, n)
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    xyzw = np.ones((len(p), 4))
    if eye[3] == 0:
        xyzw[:, 0], xyzw[:, 1], xyzw[:, 2] = p @ u, p @ v, p @ n
        r = max(np.abs(xyzw[:, :2]).max(), 1e-12)
        xyzw[:, :2] /= r
    else:
        rel = p - origin
        depth = -(rel @ n)
        if np.any(depth <= 0):
            raise ValueError("a point is behind the eye")
        xyzw[:, 0] = (rel @ u) / depth
        xyzw[:, 1] = (rel @ v) / depth
        xyzw[:, 2] = 1.0 / depth
        r = max(np.abs(xyzw[:, :2]).max(), 1e-12)
        xyzw[:, :2] /= r
    return world.replace(xyzw=xyzw, space="npc")


# ---- inputs shared by the hidden-surface tests ------------------------------------------------

def examples(default: int = 20) -> int:
    """Hypothesis examples per property: moderate by default; more with HYPOTHESIS_PROFILE=long
    or VRENDER_LONG_TESTS=1."""
    import os

    if os.environ.get("HYPOTHESIS_PROFILE") == "long" or \
            os.environ.get("VRENDER_LONG_TESTS", "") not in ("", "0"):
        return max(10 * default, 200)
    return default


def triangles(tri: np.ndarray, space: str = "npc", attr: np.ndarray | None = None) -> Polys:
    """A batch of (n, 3, 3) triangles, face i = triangle i, w = 1, attr (3n, K) or x, y, z."""
    tri = np.asarray(tri, float).reshape(-1, 3, 3)
    n = len(tri)
    xyzw = np.ones((3 * n, 4))
    xyzw[:, :3] = tri.reshape(-1, 3)
    if attr is None:
        attr = xyzw[:, :3].copy()
    attr = np.asarray(attr, float)
    attr = attr.reshape(3 * n, attr.shape[-1] if attr.ndim > 1 else 0)
    return Polys(xyzw=xyzw, attr=attr, start=np.arange(0, 3 * n + 1, 3, dtype=np.int64),
                 vert=np.arange(3 * n, dtype=np.int64), face=np.arange(n, dtype=np.int64),
                 space=space)


def random_soup(n: int, size: float, seed: int, space: str = "npc") -> Polys:
    """n random triangles of about ``size`` around centres in [-1, 1]^2 x [0.1, 0.9]."""
    rng = np.random.default_rng(seed)
    lo = [-1.0, -1.0, 0.1] if space == "npc" else [-1.0, -1.0, -1.0]
    hi = [1.0, 1.0, 0.9] if space == "npc" else [1.0, 1.0, 1.0]
    centre = rng.uniform(lo, hi, (n, 1, 3))
    return triangles(centre + rng.normal(0.0, size, (n, 3, 3)), space)


def three_sticks() -> Polys:
    """The cyclic overlap of three sticks: each lies over the next (Fig. 10.25), in NPC."""
    quads = []
    for k in range(3):
        a = 2.0 * np.pi * k / 3.0
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        # a long thin rectangle off the centre, rising along its length
        xy = np.array([[-0.9, -0.45], [0.9, -0.45], [0.9, -0.25], [-0.9, -0.25]]) @ rot.T
        z = 0.5 + 0.3 * np.array([-1.0, 1.0, 1.0, -1.0])
        quads.append(np.column_stack([xy, z]))
    pts = np.concatenate(quads)
    xyzw = np.ones((12, 4))
    xyzw[:, :3] = pts
    return Polys(xyzw=xyzw, attr=pts.copy(), start=np.arange(0, 13, 4, dtype=np.int64),
                 vert=np.arange(12, dtype=np.int64), face=np.arange(3, dtype=np.int64),
                 space="npc", attr_names=("x", "y", "z"))


def convex_sphere(n_lon: int, n_lat: int, space: str = "world") -> Polys:
    """A closed convex polyhedron inscribed in the unit sphere: planar trapezoids between
    latitude circles and triangles at the poles, counter-clockwise seen from outside.
    It has n_lon * (n_lat - 2) + 2 n_lon faces."""
    theta = np.linspace(0.0, np.pi, n_lat + 1)[1:-1]          # the latitude circles
    phi = 2.0 * np.pi * np.arange(n_lon) / n_lon
    ring = np.stack([np.outer(np.sin(theta), np.cos(phi)), np.outer(np.sin(theta), np.sin(phi)),
                     np.repeat(np.cos(theta)[:, None], n_lon, axis=1)], axis=-1).reshape(-1, 3)
    pts = np.vstack([ring, [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]])
    north, south = len(ring), len(ring) + 1
    idx = lambda i, j: i * n_lon + (j % n_lon)  # noqa: E731
    faces = []
    for j in range(n_lon):
        faces.append([north, idx(0, j), idx(0, j + 1)])
        faces.append([south, idx(n_lat - 2, j + 1), idx(n_lat - 2, j)])
    for i in range(n_lat - 2):
        for j in range(n_lon):
            faces.append([idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)])
    # make every face counter-clockwise seen from outside
    fixed = []
    for f in faces:
        p = pts[f]
        nrm = np.cross(p[1] - p[0], p[2] - p[0])
        fixed.append(f if nrm @ p.mean(axis=0) > 0 else f[::-1])
    sizes = np.array([len(f) for f in fixed])
    start = np.zeros(len(fixed) + 1, np.int64)
    np.cumsum(sizes, out=start[1:])
    xyzw = np.ones((len(pts), 4))
    xyzw[:, :3] = pts
    return Polys(xyzw=xyzw, attr=pts.copy(), start=start,
                 vert=np.concatenate(fixed).astype(np.int64),
                 face=np.arange(len(fixed), dtype=np.int64), space=space,
                 attr_names=("x", "y", "z"))


def polygon_areas_xy(polys: Polys) -> np.ndarray:
    """(F,) absolute area of each polygon's xy projection."""
    out = np.empty(polys.n_faces)
    for f in range(polys.n_faces):
        p = polys.polygon(f)[:, :2]
        q = np.roll(p, -1, axis=0)
        out[f] = abs(np.sum(p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1])) / 2.0
    return out


def polygon_areas_3d(polys: Polys) -> np.ndarray:
    """(F,) area of each polygon in its plane."""
    out = np.empty(polys.n_faces)
    for f in range(polys.n_faces):
        nrm, _ = _plane(polys.polygon(f)[:, :3])
        out[f] = np.linalg.norm(nrm) / 2.0
    return out

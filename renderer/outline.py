"""Outlines (--edges): the visible edges of a drawing, from the visibility buffer.

An edge is drawn where the picture passes from one scene face to another that does not
continue it smoothly: a crease (the faces meet at more than the crease angle), a boundary (a
face has no neighbour there), a silhouette (against the background, or where a surface turns
from front to back) or an occluding contour (the faces are not neighbours at all: one hides
the other). Faces that touch (share a vertex) and meet within the crease angle with the same
side towards the viewer, the pieces of one face (clipping, BSP and depth-sort splits) and the
triangles of one polygon are not separated by a line. (Faces that share only a vertex count
as neighbours because the four neighbours of a sample at a corner of a grid of squares lie in
squares that touch only there.)

Samples are compared with their four neighbours in the visibility buffer, which every
hidden-surface backend fills the same way; the nearer sample of a separated pair is marked,
and the marks are widened to ``--line-width`` (in pixels, times the supersampling factor) by
a disc, so that ``--ssaa`` averages them into antialiased lines.
"""
from __future__ import annotations

import math

import numpy as np

from .geometry import coincident_ids, corner_faces
from .jit import inline_kernel, kernel, parallel_kernel, prange
from .normals import ANGLE_TOLERANCE, DEFAULT_CREASE_DEGREES

#: the faces are shared out among this many tasks when their joints are found
JOINT_CHUNKS = 64
#: a face's neighbours are sorted by insertion up to this many (a mesh's few dozen), beyond
#: it (the centre of a fan) by a quicker sort for long runs
SORT_BY_INSERTION = 48


@kernel
def _corners_by_vertex(vid, n_ids, offset, corners):
    """The corners at each merged vertex, ``corners[offset[v]:offset[v + 1]]`` (a counting
    sort of ``vid``)."""
    offset[:] = 0
    for k in range(len(vid)):
        offset[vid[k] + 1] += 1
    for v in range(n_ids):
        offset[v + 1] += offset[v]
    fill = offset[:-1].copy()
    for k in range(len(vid)):
        corners[fill[vid[k]]] = k
        fill[vid[k]] += 1


@kernel
def _most_corners(start, vid, offset):
    """The most corners at the vertices of any one face (with its own)."""
    most = 0
    for f in range(len(start) - 1):
        m = 0
        for k in range(start[f], start[f + 1]):
            m += offset[vid[k] + 1] - offset[vid[k]]
        most = max(most, m)
    return most


@inline_kernel
def _touching(f, start, vid, offset, corners, face_of, scratch):
    """The faces that share a vertex with face f, sorted, into ``scratch``, each as often
    as the pairs of corners (one of f, one of it) at a common vertex; returns their count."""
    m = 0
    for k in range(start[f], start[f + 1]):
        v = vid[k]
        for i in range(offset[v], offset[v + 1]):
            h = face_of[corners[i]]
            if h != f:
                scratch[m] = h
                m += 1
    if m <= SORT_BY_INSERTION:
        for i in range(1, m):
            h = scratch[i]
            j = i
            while j > 0 and scratch[j - 1] > h:
                scratch[j] = scratch[j - 1]
                j -= 1
            scratch[j] = h
    else:
        scratch[:m].sort()
    return m


@parallel_kernel
def _joints(start, vid, offset, corners, face_of, unit, cos_vertex, cos_edge, chunks,
            room, joint_start, joint_face):
    """Faces continued smoothly by each face, in two passes: with an empty ``joint_face``
    their count per face into ``joint_start[f + 1]``, then the faces themselves, in order,
    from ``joint_start[f]`` on. A face continues f when their normals meet within
    ``cos_vertex`` and they share one pair of corners, or within ``cos_edge`` and more.
    ``room``: the most corners at the vertices of any one face (the scratch size)."""
    n_faces = len(start) - 1
    step = (n_faces + chunks - 1) // chunks
    fill = joint_face.shape[0] > 0
    for c in prange(chunks):
        scratch = np.empty(room, np.int64)
        for f in range(c * step, min((c + 1) * step, n_faces)):
            m = _touching(f, start, vid, offset, corners, face_of, scratch)
            out = joint_start[f] if fill else 0
            i = 0
            while i < m:
                h = scratch[i]
                j = i
                while j < m and scratch[j] == h:
                    j += 1
                d = unit[f, 0] * unit[h, 0] + unit[f, 1] * unit[h, 1] + unit[f, 2] * unit[h, 2]
                if d >= cos_vertex and (j - i == 1 or d >= cos_edge):
                    if fill:
                        joint_face[out] = h
                    out += 1
                i = j
            if not fill:
                joint_start[f + 1] = out


def smooth_joints(scene, crease_degrees: float | None):
    """CSR (start (F+1,), neighbours) of the faces each face continues smoothly: sharing an
    edge with it and meeting it at most at the crease angle, or sharing only a vertex and
    meeting it within sqrt(2) times that angle (vertices matched by position).
    Kept in the scene's cache."""
    crease = DEFAULT_CREASE_DEGREES if crease_degrees is None else float(crease_degrees)
    key = ("smooth_joints", crease)
    if key in scene.cache:
        return scene.cache[key]
    ids, n_ids = coincident_ids(scene.positions)
    vid = ids[scene.poly_vert]
    face_of = corner_faces(scene.poly_start)
    offset = np.empty(n_ids + 1, np.int64)
    corners = np.empty(len(vid), np.int64)
    _corners_by_vertex(vid, n_ids, offset, corners)
    unit = np.ascontiguousarray(scene.unit_normals())
    # faces that share an edge continue each other within the crease angle; faces that share
    # only a vertex (diagonal neighbours in a grid, whose normals differ by the two angles of
    # the edges between them, about sqrt(2) times one) within sqrt(2) times the crease angle
    angle = math.radians(crease) + ANGLE_TOLERANCE
    cos_edge, cos_vertex = math.cos(angle), math.cos(min(math.sqrt(2.0) * angle, math.pi))
    start = np.zeros(scene.n_faces + 1, np.int64)
    args = (scene.poly_start, vid, offset, corners, face_of, unit, cos_vertex, cos_edge,
            JOINT_CHUNKS, _most_corners(scene.poly_start, vid, offset))
    _joints(*args, start, np.zeros(0, np.int64))
    np.cumsum(start, out=start)
    neighbours = np.empty(int(start[-1]), np.int64)
    _joints(*args, start, neighbours)
    scene.cache[key] = (start, neighbours)
    return scene.cache[key]


@kernel
def _continues(f, g, joint_start, joint_face):
    for k in range(joint_start[f], joint_start[f + 1]):
        if joint_face[k] == g:
            return True
    return False


@kernel
def _separated(tp, tq, tri_face, front, joint_start, joint_face):
    if tq < 0:
        return True
    fp, fq = tri_face[tp], tri_face[tq]
    if fp == fq:
        return False
    if front[tp] != front[tq]:
        return True
    return not _continues(fp, fq, joint_start, joint_face)


@parallel_kernel
def _mark(ids, depth, tri_face, front, joint_start, joint_face, mark):
    H, W = ids.shape
    for y in prange(H):
        for x in range(W):
            tp = ids[y, x]
            mark[y, x] = 0
            if tp < 0:
                continue
            zp = depth[y, x]
            for k in range(4):
                qx = x + (1 if k == 0 else (-1 if k == 1 else 0))
                qy = y + (1 if k == 2 else (-1 if k == 3 else 0))
                if qx < 0 or qy < 0 or qx >= W or qy >= H:
                    continue
                tq = ids[qy, qx]
                if not _separated(tp, tq, tri_face, front, joint_start, joint_face):
                    continue
                if tq >= 0:
                    zq = depth[qy, qx]
                    # the nearer side of the pair carries the line (larger z is nearer)
                    if zq > zp or (zq == zp and tri_face[tq] > tri_face[tp]):
                        continue
                mark[y, x] = 1
                break


@parallel_kernel
def _widen(mark, radius, out):
    H, W = mark.shape
    r = int(math.ceil(radius))
    r2 = radius * radius + 1e-9
    for y in prange(H):
        for x in range(W):
            hit = 0.0
            for dy in range(-r, r + 1):
                yy = y + dy
                if yy < 0 or yy >= H:
                    continue
                for dx in range(-r, r + 1):
                    xx = x + dx
                    if xx < 0 or xx >= W or dx * dx + dy * dy > r2:
                        continue
                    if mark[yy, xx]:
                        hit = 1.0
                        break
                if hit > 0.0:
                    break
            out[y, x] = hit


def coverage(ids, depth, tri_face, front, joints, width_samples: float) -> np.ndarray:
    """(H, W) float32 line coverage of every sample (0 or 1)."""
    mark = np.empty(ids.shape, np.uint8)
    start, faces = joints
    _mark(ids, depth, np.ascontiguousarray(tri_face, np.int64), front, start, faces, mark)
    out = np.empty(ids.shape, np.float32)
    radius = (float(width_samples) - 1.0) / 2.0
    if radius < 0.5:
        out[:] = mark
    else:
        _widen(mark, radius, out)
    return out


@parallel_kernel
def _draw(picture, cov, colour):
    H, W = cov.shape
    a = colour[3]
    for y in prange(H):
        for x in range(W):
            k = cov[y, x] * a
            if k > 0.0:
                for c in range(3):
                    picture[y, x, c] = picture[y, x, c] * (1.0 - k) + colour[c] * k
                picture[y, x, 3] = picture[y, x, 3] * (1.0 - k) + k


def draw(picture: np.ndarray, cov: np.ndarray, colour) -> None:
    """Lay lines of ``colour`` (RGBA) over a float picture where ``cov`` says."""
    _draw(picture, cov, np.asarray(colour, np.float64))


@parallel_kernel
def _draw8(picture, cov, colour):
    H, W = cov.shape
    a = colour[3]
    for y in prange(H):
        for x in range(W):
            k = cov[y, x] * a
            if k > 0.0:
                for c in range(4):
                    target = colour[c] * 255.0 if c < 3 else 255.0
                    v = picture[y, x, c] * (1.0 - k) + target * k + 0.5
                    picture[y, x, c] = 0 if v < 0.0 else (255 if v >= 255.0 else np.uint8(v))


def draw8(picture: np.ndarray, cov: np.ndarray, colour) -> None:
    """Lay lines of ``colour`` (RGBA) over an 8-bit picture where ``cov`` says."""
    _draw8(picture, cov, np.asarray(colour, np.float64))

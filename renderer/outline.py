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

from .geometry import merge_coincident
from .jit import kernel, parallel_kernel, prange
from .normals import ANGLE_TOLERANCE, DEFAULT_CREASE_DEGREES


@kernel
def _pairs(order, group_start, face_of, unit, cos_crease, out):
    """The pairs of faces at one vertex whose normals are within the angle of ``cos_crease``
    (an empty ``out``: only count them); column 2 of ``out`` gets the cosine."""
    n = 0
    for g in range(len(group_start) - 1):
        lo, hi = group_start[g], group_start[g + 1]
        for a in range(lo, hi):
            f = face_of[order[a]]
            for b in range(lo, hi):
                h = face_of[order[b]]
                if h == f:
                    continue
                d = unit[f, 0] * unit[h, 0] + unit[f, 1] * unit[h, 1] + unit[f, 2] * unit[h, 2]
                if d >= cos_crease:
                    if out.shape[0] > 0:
                        out[n, 0] = f
                        out[n, 1] = h
                        out[n, 2] = d
                    n += 1
    return n


def smooth_joints(scene, crease_degrees: float | None):
    """CSR (start (F+1,), neighbours) of the faces each face continues smoothly: sharing an
    edge with it and meeting it at most at the crease angle, or sharing only a vertex and
    meeting it within sqrt(2) times that angle (vertices matched by position).
    Kept in the scene's cache."""
    crease = DEFAULT_CREASE_DEGREES if crease_degrees is None else float(crease_degrees)
    key = ("smooth_joints", crease)
    if key in scene.cache:
        return scene.cache[key]
    vid = merge_coincident(scene.positions)[scene.poly_vert].astype(np.int64)
    face_of = np.repeat(np.arange(scene.n_faces), np.diff(scene.poly_start)).astype(np.int64)
    order = np.argsort(vid, kind="stable").astype(np.int64)
    sv = vid[order]
    group_start = np.concatenate([[0], np.flatnonzero(np.diff(sv)) + 1,
                                  [len(sv)]]).astype(np.int64)
    unit = np.ascontiguousarray(scene.unit_normals())
    # faces that share an edge continue each other within the crease angle; faces that share
    # only a vertex (diagonal neighbours in a grid, whose normals differ by the two angles of
    # the edges between them, about sqrt(2) times one) within sqrt(2) times the crease angle
    angle = math.radians(crease) + ANGLE_TOLERANCE
    cos_edge, cos_vertex = math.cos(angle), math.cos(min(math.sqrt(2.0) * angle, math.pi))
    n = _pairs(order, group_start, face_of, unit, cos_vertex, np.zeros((0, 3)))
    found = np.empty((n, 3))
    _pairs(order, group_start, face_of, unit, cos_vertex, found)
    if n:
        keys, first, counts = np.unique(found[:, :2].astype(np.int64), axis=0,
                                        return_index=True, return_counts=True)
        # a pair met at two or more vertices shares an edge
        keep = (counts == 1) | (found[first, 2] >= cos_edge)
        pairs = keys[keep]
    else:
        pairs = np.zeros((0, 2), np.int64)
    start = np.zeros(scene.n_faces + 1, np.int64)
    np.add.at(start, pairs[:, 0] + 1, 1)
    np.cumsum(start, out=start)
    scene.cache[key] = (start, np.ascontiguousarray(pairs[:, 1]))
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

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
from dataclasses import dataclass

import numpy as np

from .geometry import coincident_ids
from .jit import inline_kernel, parallel_kernel, prange
from .normals import ANGLE_TOLERANCE, DEFAULT_CREASE_DEGREES


@dataclass(frozen=True)
class Joints:
    """What tells whether two faces continue each other smoothly (``continues``), kept per
    scene: the faces' corners as merged vertex ids (CSR ``start``, ``vid``: vertices matched
    by position), their unit normals and the two angles' cosines. Nothing is listed per pair:
    the visibility buffer asks only about the faces it shows side by side."""

    start: np.ndarray
    vid: np.ndarray
    unit: np.ndarray
    cos_vertex: float
    cos_edge: float


def smooth_joints(scene, crease_degrees: float | None) -> Joints:
    """The scene's ``Joints`` for a crease angle: a face continues another when they share an
    edge and meet at most at the crease angle, or share only a vertex and meet within sqrt(2)
    times that angle (faces that share only a vertex are diagonal neighbours in a grid,
    whose normals differ by the two angles of the edges between them, about sqrt(2) times
    one). Kept in the scene's cache."""
    crease = DEFAULT_CREASE_DEGREES if crease_degrees is None else float(crease_degrees)
    key = ("smooth_joints", crease)
    if key in scene.cache:
        return scene.cache[key]
    ids, n_ids = coincident_ids(scene.positions)
    # no two vertices at one place (an indexed mesh): the corners' vertices are their ids
    # (a read-only array would be another signature of the kernels: gathered then too)
    same = n_ids == scene.n_vertices and scene.poly_vert.flags.writeable
    vid = scene.poly_vert if same else ids[scene.poly_vert]
    angle = math.radians(crease) + ANGLE_TOLERANCE
    scene.cache[key] = Joints(
        start=np.ascontiguousarray(scene.poly_start, np.int64),
        vid=np.ascontiguousarray(vid, np.int64),
        unit=np.ascontiguousarray(scene.unit_normals(), np.float64),
        cos_vertex=math.cos(min(math.sqrt(2.0) * angle, math.pi)), cos_edge=math.cos(angle))
    return scene.cache[key]


@inline_kernel
def _continues(f, g, start, vid, unit, cos_vertex, cos_edge):
    """Whether face g continues face f: the pairs of corners (one of each) at a common
    vertex, one (a shared vertex) within ``cos_vertex``, more (an edge) within ``cos_edge``."""
    shared = 0
    for a in range(start[f], start[f + 1]):
        for b in range(start[g], start[g + 1]):
            if vid[a] == vid[b]:
                shared += 1
    if shared == 0:
        return False
    d = unit[f, 0] * unit[g, 0] + unit[f, 1] * unit[g, 1] + unit[f, 2] * unit[g, 2]
    return d >= cos_vertex and (shared == 1 or d >= cos_edge)


@parallel_kernel
def _continues_pairs(f, g, start, vid, unit, cos_vertex, cos_edge, out):
    for k in prange(len(f)):
        out[k] = _continues(f[k], g[k], start, vid, unit, cos_vertex, cos_edge)


def continues(joints: Joints, f: np.ndarray, g: np.ndarray) -> np.ndarray:
    """(n,) bool: face g[k] continues face f[k] smoothly (for tests and tools)."""
    f = np.ascontiguousarray(f, np.int64)
    out = np.empty(len(f), np.bool_)
    _continues_pairs(f, np.ascontiguousarray(g, np.int64), joints.start, joints.vid,
                     joints.unit, joints.cos_vertex, joints.cos_edge, out)
    return out


@inline_kernel
def _separated(tp, tq, tri_face, front, start, vid, unit, cos_vertex, cos_edge):
    if tq < 0:
        return True
    fp, fq = tri_face[tp], tri_face[tq]
    if fp == fq:
        return False
    if front[tp] != front[tq]:
        return True
    return not _continues(fp, fq, start, vid, unit, cos_vertex, cos_edge)


@parallel_kernel
def _mark(ids, depth, tri_face, front, start, vid, unit, cos_vertex, cos_edge, mark):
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
                if not _separated(tp, tq, tri_face, front, start, vid, unit, cos_vertex,
                                  cos_edge):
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


def coverage(ids, depth, tri_face, front, joints: Joints, width_samples: float) -> np.ndarray:
    """(H, W) float32 line coverage of every sample (0 or 1)."""
    mark = np.empty(ids.shape, np.uint8)
    _mark(ids, depth, np.ascontiguousarray(tri_face, np.int64), front, joints.start,
          joints.vid, joints.unit, joints.cos_vertex, joints.cos_edge, mark)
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

"""Vertex normals for smooth shading (§10.6, §10.7.3): VRML's creaseAngle rule, and the
vertices a shading layout needs.

The creaseAngle rule: the normal of face f at a vertex is the area-weighted average of the
normals of the faces around that vertex that meet f's at an angle of at most the crease
angle; across a sharper edge the normals differ, which leaves a lighting discontinuity.
Vertices are matched by position, so meshes whose vertices are split per face or per texture
seam (glTF) are smoothed across the seams too.

A corner of a face whose normal (or material, for Gouraud shading) differs from the other
corners at the same vertex needs a vertex of its own: ``shading_mesh`` splits them, so that
every vertex of the batch has one normal and one material, and clipping and splitting can
interpolate them as plain vertex attributes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..kernels.geometry import merge_coincident, newell_normals, normalised_points
from ..model.derived import derived
from ..runtime.jit import kernel, parallel_kernel, prange

#: the crease angle of normals made here (and of outlines) when none is given: smooth
#: across the steps of a tessellated curved surface (a circle in 12 steps turns by 30
#: degrees at each), sharp at a box's corners (VRML scenes often say pi/2; VTK's feature
#: angle is 30, too close to those steps)
DEFAULT_CREASE_DEGREES = 45.0
#: faces meeting at the crease angle itself count as within it (the rule says "at most"):
#: the steps of a tessellated circle meet at exactly that angle, give or take rounding
ANGLE_TOLERANCE = 1e-6


@parallel_kernel
def _crease(fn, unit, face_of, corner_vid, order, group_start, cos_crease, out):
    """For each corner, the sum of the area-weighted normals of the faces at its vertex
    within the crease angle of its own face."""
    for g in prange(len(group_start) - 1):
        lo, hi = group_start[g], group_start[g + 1]
        for a in range(lo, hi):
            k = order[a]
            f = face_of[k]
            sx = sy = sz = 0.0
            for b in range(lo, hi):
                h = face_of[order[b]]
                d = unit[f, 0] * unit[h, 0] + unit[f, 1] * unit[h, 1] + unit[f, 2] * unit[h, 2]
                if h == f or d >= cos_crease:
                    sx += fn[h, 0]
                    sy += fn[h, 1]
                    sz += fn[h, 2]
            n = math.sqrt(sx * sx + sy * sy + sz * sz)
            if n > 0.0:
                out[k, 0], out[k, 1], out[k, 2] = sx / n, sy / n, sz / n
            else:
                out[k, 0], out[k, 1], out[k, 2] = unit[f, 0], unit[f, 1], unit[f, 2]


def _groups(keys: np.ndarray):
    """Corners ordered by key, and the CSR offsets of the runs of equal keys."""
    order = np.argsort(keys, kind="stable")
    sk = keys[order]
    cut = np.flatnonzero(np.diff(sk)) + 1
    start = np.concatenate([[0], cut, [len(sk)]]).astype(np.int64)
    return order.astype(np.int64), start


def crease_normals(positions, poly_start, poly_vert, crease_degrees: float) -> np.ndarray:
    """(N, 3) unit normal of every corner (``poly_vert``'s entries) by the creaseAngle rule."""
    fn = newell_normals(normalised_points(positions), poly_start, poly_vert)
    length = np.linalg.norm(fn, axis=1, keepdims=True)
    unit = np.divide(fn, length, out=np.zeros_like(fn), where=length > 0)
    face_of = np.repeat(np.arange(len(poly_start) - 1), np.diff(poly_start)).astype(np.int64)
    vid = merge_coincident(positions)[poly_vert].astype(np.int64)
    order, start = _groups(vid)
    out = np.empty((len(poly_vert), 3))
    cos_crease = math.cos(min(math.radians(float(crease_degrees)) + ANGLE_TOLERANCE, math.pi))
    _crease(fn, unit, face_of, vid, order, start, cos_crease, out)
    return out


@kernel
def _split(order, start, corner_vertex, values, new_vertex, source):
    """Give the corners of each vertex with equal ``values`` rows one new vertex each."""
    n_new = 0
    k = values.shape[1]
    for g in range(len(start) - 1):
        first_new = n_new
        for a in range(start[g], start[g + 1]):
            c = order[a]
            found = -1
            for b in range(first_new, n_new):
                rep = source[b]
                same = True
                for j in range(k):
                    if values[rep, j] != values[c, j]:
                        same = False
                        break
                if same:
                    found = b
                    break
            if found < 0:
                source[n_new] = c
                found = n_new
                n_new += 1
            new_vertex[c] = found
    return n_new


def split_corners(poly_vert: np.ndarray, values: np.ndarray):
    """New vertex numbers for the corners so that each new vertex has one row of ``values``
    (N, K) float64: returns (new poly_vert (N,), the scene vertex of each new vertex (V',),
    one corner of each new vertex (V',))."""
    poly_vert = np.asarray(poly_vert, np.int64)
    order, start = _groups(poly_vert)
    new_vertex = np.empty(len(poly_vert), np.int64)
    rep = np.empty(len(poly_vert), np.int64)
    n = _split(order, start, poly_vert, np.ascontiguousarray(values, np.float64), new_vertex,
               rep)
    rep = rep[:n]
    return new_vertex, poly_vert[rep], rep


@dataclass(frozen=True)
class ShadingMesh:
    """The scene's polygons over the vertices shading needs.

    positions : (V', 3) float64; poly_vert : (N,) int64 (the scene's poly_start still
    applies); source : (V',) int64 the scene vertex of each vertex, or None when the scene's
    own vertices serve; normals : (V', 3) float64 unit normals, or None.
    """

    positions: np.ndarray
    poly_vert: np.ndarray
    source: np.ndarray | None
    normals: np.ndarray | None

    def per_vertex(self, values):
        """A scene per-vertex array for these vertices (None stays None)."""
        if values is None or self.source is None:
            return values
        return values[self.source]


def shading_mesh(scene, *, normals: bool, crease: float | None, by_material: bool):
    """The scene's ShadingMesh.

    normals : whether normals are needed; they come from the file unless ``crease`` (degrees)
    is given or the file has none (then the creaseAngle rule with ``crease`` or
    ``DEFAULT_CREASE_DEGREES``). by_material : every vertex gets one material (vertices are
    lit before the face they belong to is known: Gouraud).
    """
    use_file = normals and crease is None and scene.vertex_normals is not None
    return _shading_mesh(scene, normals, None if use_file else crease, by_material, use_file)


@derived
def _shading_mesh(scene, normals: bool, crease: float | None, by_material: bool,
                  use_file: bool):
    columns = []
    corner_n = None
    if normals:
        if use_file:
            corner_n = scene.vertex_normals[scene.poly_vert]
        else:
            corner_n = crease_normals(scene.positions, scene.poly_start, scene.poly_vert,
                                      DEFAULT_CREASE_DEGREES if crease is None else crease)
            columns.append(corner_n)
    if by_material and len(np.unique(scene.face_material)) > 1:
        face_of = np.repeat(np.arange(scene.n_faces), np.diff(scene.poly_start))
        columns.append(scene.face_material[face_of][:, None].astype(np.float64))
    if not columns:
        mesh = ShadingMesh(scene.positions, scene.poly_vert, None,
                           None if corner_n is None else np.asarray(scene.vertex_normals))
    else:
        new_vert, source, rep = split_corners(scene.poly_vert, np.column_stack(columns))
        mesh = ShadingMesh(scene.positions[source], new_vert, source,
                           None if corner_n is None else corner_n[rep])
    return mesh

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

from ..kernels.csr import group_by_key
from ..kernels.geometry import (coincident_ids, newell_normal_about, normalising_frame,
                                point_box)
from ..model.derived import derived
from ..runtime.blocks import over_items
from ..runtime.jit import items_kernel, kernel

#: the crease angle of normals made here (and of outlines) when none is given: smooth
#: across the steps of a tessellated curved surface (a circle in 12 steps turns by 30
#: degrees at each), sharp at a box's corners (VRML scenes often say pi/2; VTK's feature
#: angle is 30, too close to those steps)
DEFAULT_CREASE_DEGREES = 45.0
#: faces meeting at the crease angle itself count as within it (the rule says "at most"):
#: the steps of a tessellated circle meet at exactly that angle, give or take rounding
ANGLE_TOLERANCE = 1e-6


@items_kernel
def _face_normals(points, centre, half, start, vert, fn, unit, lo, hi):
    """Per face of lo..hi-1 (a block of ``over_items``) its Newell normal ``fn`` on the
    points moved by -centre and divided by ``half`` (``normalised_points``' numbers, without
    its copy), and ``unit``, that normal of unit length (zero for a degenerate face)."""
    for f in range(lo, hi):
        nx, ny, nz = newell_normal_about(points, vert, start[f], start[f + 1], centre, half)
        fn[f, 0], fn[f, 1], fn[f, 2] = nx, ny, nz
        length = math.sqrt(nx * nx + ny * ny + nz * nz)
        if length > 0.0:
            unit[f, 0], unit[f, 1], unit[f, 2] = nx / length, ny / length, nz / length
        else:
            unit[f, 0], unit[f, 1], unit[f, 2] = 0.0, 0.0, 0.0


@items_kernel
def _crease(fn, unit, face_of, corner_vid, order, group_start, cos_crease, out, lo, hi):
    """For each corner at the vertices lo..hi-1 (a block of ``over_items``), the sum of the
    area-weighted normals of the faces at its vertex within the crease angle of its own
    face."""
    for g in range(lo, hi):
        s, e = group_start[g], group_start[g + 1]
        for a in range(s, e):
            k = order[a]
            f = face_of[k]
            sx = sy = sz = 0.0
            for b in range(s, e):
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


def crease_normals(positions, poly_start, poly_vert, crease_degrees: float) -> np.ndarray:
    """(N, 3) unit normal of every corner (``poly_vert``'s entries) by the creaseAngle rule."""
    return _crease_normals(positions, poly_start, poly_vert, crease_degrees)[0]


def _crease_normals(positions, poly_start, poly_vert, crease_degrees: float):
    """``crease_normals``, and the corners grouped by vertex (``group_by_key``'s order and
    offsets) when no two vertices share a position, else None: the corners were grouped by
    position, which is then by vertex (coincident ids are numbered in order of first
    appearance, so each vertex is its own id)."""
    positions = np.ascontiguousarray(positions, np.float64)
    n_faces = len(poly_start) - 1
    fn, unit = np.empty((n_faces, 3)), np.empty((n_faces, 3))
    centre, half = normalising_frame(*(point_box(positions)[:2] if len(positions) else
                                       (np.zeros(3), np.zeros(3))))
    over_items(_face_normals, n_faces, positions, centre, half,
               np.ascontiguousarray(poly_start, np.int64),
               np.ascontiguousarray(poly_vert, np.int64), fn, unit)
    face_of = np.repeat(np.arange(len(poly_start) - 1), np.diff(poly_start)).astype(np.int64)
    ids, n_ids = coincident_ids(positions)
    vid = ids[poly_vert]
    order, start = group_by_key(vid, n_ids)
    out = np.empty((len(poly_vert), 3))
    cos_crease = math.cos(min(math.radians(float(crease_degrees)) + ANGLE_TOLERANCE, math.pi))
    over_items(_crease, len(start) - 1, fn, unit, face_of, vid, order, start, cos_crease, out)
    return out, ((order, start) if n_ids == len(positions) else None)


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


def split_corners(poly_vert: np.ndarray, values: np.ndarray, groups=None):
    """New vertex numbers for the corners so that each new vertex has one row of ``values``
    (N, K) float64: returns (new poly_vert (N,), the scene vertex of each new vertex (V',),
    one corner of each new vertex (V',)). ``groups``: the corners grouped by vertex
    (``group_by_key(poly_vert, ...)``) when they are known."""
    poly_vert = np.asarray(poly_vert, np.int64)
    if groups is None:
        groups = group_by_key(poly_vert, int(poly_vert.max()) + 1 if len(poly_vert) else 0)
    order, start = groups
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
    corner_n = groups = None
    if normals:
        if use_file:
            corner_n = scene.vertex_normals[scene.poly_vert]
        else:
            corner_n, groups = _crease_normals(
                scene.positions, scene.poly_start, scene.poly_vert,
                DEFAULT_CREASE_DEGREES if crease is None else crease)
            columns.append(corner_n)
    material = scene.face_material
    if by_material and len(material) and material.min() != material.max():
        face_of = np.repeat(np.arange(scene.n_faces), np.diff(scene.poly_start))
        columns.append(scene.face_material[face_of][:, None].astype(np.float64))
    if not columns:
        mesh = ShadingMesh(scene.positions, scene.poly_vert, None,
                           None if corner_n is None else np.asarray(scene.vertex_normals))
    else:
        values = columns[0] if len(columns) == 1 else np.column_stack(columns)
        new_vert, source, rep = split_corners(scene.poly_vert, values, groups)
        mesh = ShadingMesh(scene.positions[source], new_vert, source,
                           None if corner_n is None else corner_n[rep])
    return mesh

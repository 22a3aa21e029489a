"""Faceted and smooth surfaces at the same resolution (§10.6): the spheres of Script 10.6.2
and the tori of Script 10.6.3.

Each scene holds two copies side by side, the one at +x (on the left in the default
isometric view) faceted (every face its own normal,
as a polyhedron without normals is shaded), the right one smooth: the sphere with its exact
normals per vertex (Sphere_with_normals), the torus with the normals VRML's creaseAngle rule
gives at a crease angle of pi/2 (``myTorus CREASE (PI/2)``).
"""
from __future__ import annotations

import math

import numpy as np

from vrender.renderer.shading.normals import crease_normals
from vrender.renderer.model.scene import Material, make_scene

SILVER = Material(name="silver", diffuse=(0.7, 0.72, 0.78), specular=(0.4, 0.4, 0.4),
                  shininess=0.25)


def grid_surface(f, n: int, m: int, u0, u1, v0, v1):
    """MAP of a 2D domain (dom1D:n x dom1D:m) by f: (n+1)(m+1) points and n m quads,
    counter-clockwise in the domain; returns points, (n m, 4) faces, the domain points."""
    u = np.linspace(u0, u1, n + 1)
    v = np.linspace(v0, v1, m + 1)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    pts = np.array(f(uu.ravel(), vv.ravel())).T

    def at(i, j):
        return i * (m + 1) + j

    quads = [(at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1))
             for i in range(n) for j in range(m)]
    return pts, np.asarray(quads), np.column_stack([uu.ravel(), vv.ravel()])


def _weld(points, faces, decimals=12):
    """Merge coincident points (the seams and poles of a mapped domain) and drop the
    repeated corners of faces that collapse to triangles there."""
    key = np.round(points, decimals)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    out = []
    for face in faces:
        f = []
        for v in inverse[face]:
            if not f or f[-1] != v:
                f.append(int(v))
        if len(f) > 1 and f[0] == f[-1]:
            f.pop()
        if len(f) >= 3:
            out.append(f)
    return points[first], out


def _faceted(points, faces):
    """Every face its own copy of its vertices, with the face's normal (flat shading under
    any shading mode)."""
    pts, normals, new_faces = [], [], []
    for f in faces:
        p = points[f]
        n = np.cross(p[1] - p[0], p[2] - p[0])
        for k in range(1, len(p) - 1):
            c = np.cross(p[k] - p[0], p[k + 1] - p[0])
            if np.linalg.norm(c) > np.linalg.norm(n):
                n = c
        n = n / np.linalg.norm(n)
        new_faces.append(list(range(len(pts), len(pts) + len(f))))
        pts.extend(p)
        normals.extend([n] * len(f))
    return np.asarray(pts), new_faces, np.asarray(normals)


def _pair(name, left, right, material=SILVER):
    """Two (points, faces, normals) side by side as two parts of one scene."""
    positions, verts, sizes, normals, part_sizes = [], [], [], [], []
    offset = 0
    for pts, faces, nrm in (left, right):
        positions.append(pts)
        normals.append(nrm)
        for f in faces:
            verts.extend(np.asarray(f) + offset)
            sizes.append(len(f))
        part_sizes.append(len(faces))
        offset += len(pts)
    start = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    part_start = np.concatenate([[0], np.cumsum(part_sizes)]).astype(np.int64)
    return make_scene(name, np.concatenate(positions), start, np.asarray(verts, np.int64),
                      None, (material,), vertex_normals=np.concatenate(normals),
                      part_start=part_start, part_names=("faceted", "smooth"))


def sphere_points(radius=1.0, n=12, m=24):
    """Script 10.6.2's sphere: latitude -pi/2..pi/2 in n steps, longitude 0..2pi in m."""
    def f(a, b):
        return (-radius * np.sin(b) * np.cos(a), radius * np.cos(b) * np.cos(a),
                radius * np.sin(a))

    pts, quads, _ = grid_surface(f, n, m, -math.pi / 2, math.pi / 2, 0.0, 2 * math.pi)
    # the domain's orientation makes the mapped quads face inwards: reverse them
    return _weld(pts, quads[:, ::-1])


def spheres():
    """Script 10.6.2: Sphere_with_normals:1:<12,24> without (left) and with (right) its
    normals per vertex."""
    pts, faces = sphere_points()
    shift = np.array([1.25, 0.0, 0.0])
    left = _faceted(pts + shift, faces)
    right = (pts - shift, faces, pts / np.linalg.norm(pts, axis=1, keepdims=True))
    return _pair("spheres", left, right)


def torus_points(r=1.0, big=3.0, n=12, m=24):
    """Script 5.2.13's torus with radii r and R on [0, 2pi]^2 in n x m steps."""
    def f(a, b):
        return ((big + r * np.cos(a)) * np.cos(b), (big + r * np.cos(a)) * np.sin(b),
                r * np.sin(a))

    pts, quads, _ = grid_surface(f, n, m, 0.0, 2 * math.pi, 0.0, 2 * math.pi)
    # as for the sphere, the mapped quads face inwards
    return _weld(pts, quads[:, ::-1])


def torus():
    """Script 10.6.3: myTorus (left) and myTorus CREASE (PI/2) (right)."""
    pts, faces = torus_points()
    shift = np.array([4.5, 0.0, 0.0])
    left = _faceted(pts + shift, faces)
    start = np.concatenate([[0], np.cumsum([len(f) for f in faces])])
    vert = np.concatenate(faces)
    corner = crease_normals(pts, start, vert, 90.0)
    # the crease rule gives each corner a normal; on the torus all corners of a vertex agree
    normals = np.zeros_like(pts)
    normals[vert] = corner
    right = (pts - shift, faces, normals)
    return _pair("torus", left, right)

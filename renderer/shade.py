"""Shading: from the visibility buffer to colours (§10.4).

Lighting is computed in world space, never in NPC (the perspective transformation does not
preserve angles). For now: ambient plus Lambert diffuse from a headlight, a directional light
shining along the direction of projection, as VRML's headlight does (§10.7.1):

    I = emissive + diffuse * (ambient_intensity + max(0, N . L))

Open surfaces are lit on both sides (|N . L|). The result is a colour per face (flat) or per
vertex (Gouraud, when the scene gives colours per vertex), resolved per pixel from the
visibility buffer by ``resolve``.
"""
from __future__ import annotations

import numpy as np

from .geometry import vertex_normals
from .jit import parallel_kernel, prange


def material_table(scene):
    """Per material: diffuse (M, 3), ambient intensity (M,), emissive (M, 3), float64."""
    mats = scene.materials
    return (np.array([m.diffuse for m in mats], np.float64).reshape(-1, 3),
            np.array([m.ambient_intensity for m in mats], np.float64),
            np.array([m.emissive for m in mats], np.float64).reshape(-1, 3))


@parallel_kernel
def _face_lighting_of(faces, normals, face_material, diffuse, ambient, emissive, light,
                      two_sided, out):
    for i in prange(len(faces)):
        f = faces[i]
        m = face_material[f]
        cos = normals[f, 0] * light[0] + normals[f, 1] * light[1] + normals[f, 2] * light[2]
        lam = abs(cos) if two_sided else max(cos, 0.0)
        for c in range(3):
            v = emissive[m, c] + diffuse[m, c] * (ambient[m] + lam)
            out[i, c] = min(max(v, 0.0), 1.0)


def face_lighting(scene, towards_eye: np.ndarray, two_sided: bool,
                  faces: np.ndarray | None = None) -> np.ndarray:
    """(F, 3) float32 flat colour under the headlight of each scene face, or of the faces
    listed in ``faces`` (one row each, in that order)."""
    diffuse, ambient, emissive = material_table(scene)
    light = np.asarray(towards_eye, np.float64)
    if faces is None:
        faces = np.arange(scene.n_faces, dtype=np.int64)
    out = np.empty((len(faces), 3), np.float32)
    _face_lighting_of(np.ascontiguousarray(faces, np.int64), scene.unit_normals(),
                      scene.face_material, diffuse, ambient, emissive, light, two_sided, out)
    return out


def vertex_attributes(scene):
    """(V, 7) float64 view-independent attributes for Gouraud shading and their names:
    base colour, ambient intensity and unit normal per vertex. They are interpolated through
    clipping and splitting; lighting happens afterwards (``light_vertices``)."""
    if scene.vertex_normals is not None:
        n = scene.vertex_normals
    else:
        n = vertex_normals(scene.positions, scene.poly_start, scene.poly_vert)
    # the material of the first face using each vertex gives colour and ambient terms
    first_face = np.zeros(scene.n_vertices, np.int64)
    face_of = np.repeat(np.arange(scene.n_faces), np.diff(scene.poly_start))
    first_face[scene.poly_vert[::-1]] = face_of[::-1]
    diffuse, ambient, _ = material_table(scene)
    mat = scene.face_material[first_face]
    colour = scene.vertex_colors[:, :3] if scene.vertex_colors is not None else diffuse[mat]
    attr = np.column_stack([colour, ambient[mat], n]).astype(np.float64)
    return np.ascontiguousarray(attr), ("r", "g", "b", "ka", "nx", "ny", "nz")


@parallel_kernel
def _light_vertices(attr, light, two_sided, out):
    for i in prange(len(attr)):
        nx, ny, nz = attr[i, 4], attr[i, 5], attr[i, 6]
        length = np.sqrt(nx * nx + ny * ny + nz * nz)
        cos = 0.0
        if length > 0:
            cos = (nx * light[0] + ny * light[1] + nz * light[2]) / length
        lam = abs(cos) if two_sided else max(cos, 0.0)
        for c in range(3):
            out[i, c] = min(max(attr[i, c] * (attr[i, 3] + lam), 0.0), 1.0)


def light_vertices(attr, towards_eye, two_sided) -> np.ndarray:
    """(V, 3) lit colour per vertex from ``vertex_attributes`` columns (eq. 10.13)."""
    out = np.empty((len(attr), 3), np.float32)
    _light_vertices(np.ascontiguousarray(attr), np.asarray(towards_eye, np.float64),
                    two_sided, out)
    return out


@parallel_kernel
def _resolve_flat(ids, tri_face, face_rgb, background, out):
    H, W = ids.shape
    for y in prange(H):
        for x in range(W):
            t = ids[y, x]
            if t < 0:
                for c in range(4):
                    out[y, x, c] = background[c]
            else:
                f = tri_face[t]
                for c in range(3):
                    out[y, x, c] = face_rgb[f, c]
                out[y, x, 3] = 1.0


@parallel_kernel
def _resolve_gouraud(ids, bary, tri_vert, vertex_rgb, background, out):
    """Eqs. 10.13-10.15 with perspective-correct weights: interpolate vertex colours."""
    H, W = ids.shape
    for y in prange(H):
        for x in range(W):
            t = ids[y, x]
            if t < 0:
                for c in range(4):
                    out[y, x, c] = background[c]
            else:
                b1 = bary[y, x, 0]
                b2 = bary[y, x, 1]
                b0 = 1.0 - b1 - b2
                i0, i1, i2 = tri_vert[t, 0], tri_vert[t, 1], tri_vert[t, 2]
                for c in range(3):
                    out[y, x, c] = (b0 * vertex_rgb[i0, c] + b1 * vertex_rgb[i1, c]
                                    + b2 * vertex_rgb[i2, c])
                out[y, x, 3] = 1.0


@parallel_kernel
def _resolve_flat8(ids, tri_face, face_rgb, background, out):
    """The flat picture straight to 8 bits (no supersampling to average)."""
    H, W = ids.shape
    for y in prange(H):
        for x in range(W):
            t = ids[y, x]
            for c in range(4):
                v = background[c] if t < 0 else (face_rgb[tri_face[t], c] if c < 3 else 1.0)
                v = v * 255.0 + 0.5
                out[y, x, c] = 0 if v < 0.0 else (255 if v >= 255.0 else np.uint8(v))


def resolve_flat8(ids, tri_face, face_rgb, background) -> np.ndarray:
    """(H, W, 4) uint8 picture: each pixel takes its face's colour."""
    out = np.empty(ids.shape + (4,), np.uint8)
    _resolve_flat8(ids, np.ascontiguousarray(tri_face, dtype=np.int64),
                   np.ascontiguousarray(face_rgb, dtype=np.float32),
                   np.asarray(background, np.float32), out)
    return out


def resolve_flat(ids, tri_face, face_rgb, background) -> np.ndarray:
    """(H, W, 4) float32 picture: each pixel takes its face's colour."""
    out = np.empty(ids.shape + (4,), np.float32)
    _resolve_flat(ids, np.ascontiguousarray(tri_face, dtype=np.int64),
                  np.ascontiguousarray(face_rgb, dtype=np.float32),
                  np.asarray(background, np.float32), out)
    return out


def resolve_gouraud(ids, bary, tri_vert, vertex_rgb, background) -> np.ndarray:
    """(H, W, 4) float32 picture from colours per vertex of the raster triangles."""
    out = np.empty(ids.shape + (4,), np.float32)
    _resolve_gouraud(ids, bary, np.ascontiguousarray(tri_vert, dtype=np.int64),
                     np.ascontiguousarray(vertex_rgb, dtype=np.float32),
                     np.asarray(background, np.float32), out)
    return out


@parallel_kernel
def _quantise(picture, ssaa, out):
    """Average ssaa x ssaa samples per pixel and round to 8 bits."""
    H, W = out.shape[0], out.shape[1]
    inv = 1.0 / (ssaa * ssaa)
    for y in prange(H):
        for x in range(W):
            for c in range(4):
                acc = 0.0
                for j in range(ssaa):
                    for i in range(ssaa):
                        acc += picture[y * ssaa + j, x * ssaa + i, c]
                v = acc * inv * 255.0 + 0.5
                out[y, x, c] = 0 if v < 0.0 else (255 if v >= 255.0 else np.uint8(v))


def to_rgba8(picture: np.ndarray, ssaa: int = 1) -> np.ndarray:
    """(H, W, 4) uint8 from a float picture in 0..1, averaging ssaa x ssaa samples."""
    H, W = picture.shape[0] // ssaa, picture.shape[1] // ssaa
    out = np.empty((H, W, 4), np.uint8)
    _quantise(picture, ssaa, out)
    return out

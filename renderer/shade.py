"""Shading: from the visibility buffer to colours (§10.4).

Lighting is computed in world space, never in NPC (the perspective transformation does not
preserve angles). For now: ambient plus Lambert diffuse from a headlight, a directional light
shining along the direction of projection, as VRML's headlight does (§10.7.1):

    I = emissive + diffuse * (ambient_intensity + max(0, N . L))

Open surfaces are lit on both sides (|N . L|). The result is a colour per face (flat) or per
vertex (Gouraud, when the scene gives colours per vertex), resolved per pixel from the
visibility buffer by the ``resolve_*`` functions. Shading reads the batch (its face table
and its named vertex columns) and a :class:`Lighting`, never the scene.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .batch import FaceTable, Polys
from .geometry import newell_normals, normalised_points, unit_vectors
from .jit import parallel_kernel, prange

#: the per-vertex columns Gouraud shading interpolates: base colour, ambient intensity,
#: normal (lit after clipping and splitting, by ``light_vertices``)
GOURAUD_COLUMNS = ("r", "g", "b", "ka", "nx", "ny", "nz")


@dataclass(frozen=True)
class Lighting:
    """What shading needs besides the batch: the materials, as arrays, and the light.

    diffuse : (M, 3) float64, ambient : (M,) float64 (ambientIntensity), emissive : (M, 3)
    float64, one row per material (VRML Material, §10.7.1).
    towards_eye : (3,) float64 unit vector from the scene towards the eye: the headlight
    shines the other way, along the direction of projection.
    two_sided : bool, open surfaces are lit on both sides.
    """

    diffuse: np.ndarray
    ambient: np.ndarray
    emissive: np.ndarray
    towards_eye: np.ndarray
    two_sided: bool

    @classmethod
    def of(cls, materials, towards_eye, two_sided: bool) -> "Lighting":
        return cls(diffuse=np.array([m.diffuse for m in materials], np.float64).reshape(-1, 3),
                   ambient=np.array([m.ambient_intensity for m in materials], np.float64),
                   emissive=np.array([m.emissive for m in materials], np.float64).reshape(-1, 3),
                   towards_eye=np.asarray(towards_eye, np.float64), two_sided=bool(two_sided))


@parallel_kernel
def _light_faces(normals, face_material, diffuse, ambient, emissive, light, two_sided, out):
    for f in prange(len(normals)):
        m = face_material[f]
        cos = normals[f, 0] * light[0] + normals[f, 1] * light[1] + normals[f, 2] * light[2]
        lam = abs(cos) if two_sided else max(cos, 0.0)
        for c in range(3):
            v = emissive[m, c] + diffuse[m, c] * (ambient[m] + lam)
            out[f, c] = min(max(v, 0.0), 1.0)


def light_faces(faces: FaceTable, lighting: Lighting) -> np.ndarray:
    """(F0, 3) float32 flat colour of every scene face under the headlight, indexed by a
    batch's ``face`` (the pieces of a split face share it)."""
    out = np.empty((len(faces.material), 3), np.float32)
    _light_faces(faces.normal, faces.material, lighting.diffuse, lighting.ambient,
                 lighting.emissive, lighting.towards_eye, lighting.two_sided, out)
    return out


def vertex_attributes(scene):
    """(V, 7) float64 view-independent attributes for Gouraud shading and their names:
    base colour, ambient intensity and unit normal per vertex. They are interpolated through
    clipping and splitting; lighting happens afterwards (``light_vertices``)."""
    if scene.vertex_normals is not None:
        n = scene.vertex_normals
    else:
        n = _vertex_normals_from_faces(scene)
    # the material of the first face using each vertex gives colour and ambient terms
    first_face = np.zeros(scene.n_vertices, np.int64)
    face_of = np.repeat(np.arange(scene.n_faces), np.diff(scene.poly_start))
    first_face[scene.poly_vert[::-1]] = face_of[::-1]
    diffuse = np.array([m.diffuse for m in scene.materials], np.float64).reshape(-1, 3)
    ambient = np.array([m.ambient_intensity for m in scene.materials], np.float64)
    mat = scene.face_material[first_face]
    colour = scene.vertex_colors[:, :3] if scene.vertex_colors is not None else diffuse[mat]
    attr = np.column_stack([colour, ambient[mat], n]).astype(np.float64)
    return np.ascontiguousarray(attr), GOURAUD_COLUMNS


@parallel_kernel
def _light_vertices(colour, ka, normal, light, two_sided, out):
    for i in prange(len(colour)):
        nx, ny, nz = normal[i, 0], normal[i, 1], normal[i, 2]
        length = np.sqrt(nx * nx + ny * ny + nz * nz)
        cos = 0.0
        if length > 0:
            cos = (nx * light[0] + ny * light[1] + nz * light[2]) / length
        lam = abs(cos) if two_sided else max(cos, 0.0)
        for c in range(3):
            out[i, c] = min(max(colour[i, c] * (ka[i] + lam), 0.0), 1.0)


def light_vertices(polys: Polys, lighting: Lighting) -> np.ndarray:
    """(V, 3) lit colour per vertex of a batch with the ``GOURAUD_COLUMNS`` (eq. 10.13)."""
    out = np.empty((polys.n_vertices, 3), np.float32)
    _light_vertices(polys.columns("r", "g", "b"), polys.columns("ka")[:, 0],
                    polys.columns("nx", "ny", "nz"), lighting.towards_eye, lighting.two_sided,
                    out)
    return out


def _vertex_normals_from_faces(scene) -> np.ndarray:
    """Area-weighted average of the Newell normals of the faces around each vertex."""
    # normalised points: the same weights up to one factor, without overflow or underflow
    fn = newell_normals(normalised_points(scene.positions), scene.poly_start, scene.poly_vert)
    face_of = np.repeat(np.arange(scene.n_faces), np.diff(scene.poly_start))
    vn = np.zeros((scene.n_vertices, 3))
    np.add.at(vn, scene.poly_vert, fn[face_of])
    return unit_vectors(vn)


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

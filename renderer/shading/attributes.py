"""The per-vertex columns a render's shading needs, and the vertices that carry them.

Flat shading needs none (a texture needs its coordinates); Gouraud and Phong need the
normals, the colours where the scene gives them per vertex, and the texture coordinates.
They travel as named columns of the batch (``batch.Polys.attr_names``), so clipping and the
BSP and depth-sort splits interpolate them; the world position is not carried, since the
shading stage recovers it from NPC. Everything here is computed once per scene and layout and
kept with the scene (``model/derived.py``).
"""
from __future__ import annotations

import numpy as np

from ..model.derived import derived
from .normals import ShadingMesh, shading_mesh
from .texture import Atlas, default_mapping

NORMAL_COLUMNS = ("nx", "ny", "nz")
COLOUR_COLUMNS = ("r", "g", "b", "a")
UV_COLUMNS = ("u", "v")


def uv_columns(n_sets: int) -> tuple:
    """The names of the texture coordinate columns of ``n_sets`` sets: u, v, u1, v1, ..."""
    return UV_COLUMNS + tuple(f"{a}{k}" for k in range(1, n_sets) for a in UV_COLUMNS)


@derived
def scene_textures(scene):
    """The scene's textures packed (``texture.Atlas``, sRGB-decoded for a scene in linear
    light; None without any) and the packed indices of each material's base colour and
    emissive textures ((M, 2) int64, -1 for none)."""
    textures = []
    index = np.full((len(scene.materials), 2), -1, np.int64)
    seen: dict = {}
    for k, m in enumerate(scene.materials):
        for j, t in enumerate(m.textures()):
            if t is None:
                continue
            if id(t) not in seen:
                seen[id(t)] = len(textures)
                textures.append(t)
            index[k, j] = seen[id(t)]
    return (Atlas(textures, linear=scene.linear) if textures else None), index


def textured_faces(scene) -> np.ndarray:
    """(F,) bool: the face's material has a texture (base colour or emissive)."""
    _, index = scene_textures(scene)
    return (index.max(axis=1) >= 0)[scene.face_material]


@derived
def texture_coordinates(scene) -> np.ndarray:
    """(V, 2) texture coordinates: the scene's, or where it has none, VRML's default mapping
    (``texture.default_mapping``) over the bounding box of each part with textured faces."""
    if scene.uv is not None:
        uv = np.asarray(scene.uv, np.float64)
        # as many sets as the textures read (the kernels index them without checks)
        sets = max((t.uv_set for m in scene.materials for t in m.textures()
                    if t is not None), default=0) + 1
        if uv.shape[1] < 2 * sets:
            uv = np.column_stack([uv, np.zeros((len(uv), 2 * sets - uv.shape[1]))])
    else:
        uv = np.zeros((scene.n_vertices, 2))
        textured = textured_faces(scene)
        ps = scene.part_start
        for p in range(len(ps) - 1):  # one step per scene-graph node
            lo, hi = ps[p], ps[p + 1]
            if not textured[lo:hi].any():
                continue
            v = np.unique(scene.poly_vert[scene.poly_start[lo]:scene.poly_start[hi]])
            uv[v] = default_mapping(scene.positions[v])
        sets = max((t.uv_set for m in scene.materials for t in m.textures()
                    if t is not None), default=0) + 1
        if sets > 1:  # every set is the default mapping
            uv = np.tile(uv, (1, sets))
    return uv


@derived
def layout(scene, smooth: bool, lit_per_vertex: bool, crease: float | None,
           textured: bool) -> tuple[ShadingMesh, np.ndarray, tuple]:
    """The vertices and columns of a render.

    smooth : normals per vertex are needed (Gouraud, Phong); lit_per_vertex : vertices are lit
    before their face is known (Gouraud), so each has one material; crease : the --crease
    angle or None; textured : texture coordinates are needed. Returns the ShadingMesh, the
    (V', K) float64 columns and their names.
    """
    mesh = shading_mesh(scene, normals=smooth, crease=crease, by_material=lit_per_vertex)
    columns, names = [], []
    # glTF's COLOR_0 multiplies the texture per sample, flat shading or not
    modulated = textured and any(m.modulate and m.texture is not None for m in scene.materials)
    if smooth:
        columns.append(mesh.normals)
        names += NORMAL_COLUMNS
    if smooth or modulated:
        if scene.vertex_colors is not None:
            vc = np.asarray(mesh.per_vertex(scene.vertex_colors), np.float64)
            if vc.shape[1] == 3:
                vc = np.column_stack([vc, np.ones(len(vc))])
            columns.append(vc)
            names += COLOUR_COLUMNS
    if textured:
        uv = texture_coordinates(scene)
        columns.append(mesh.per_vertex(uv))
        names += uv_columns(uv.shape[1] // 2)
    n = len(mesh.positions)
    attr = np.ascontiguousarray(np.column_stack(columns)) if columns else np.zeros((n, 0))
    return mesh, attr, tuple(names)

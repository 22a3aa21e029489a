"""Operations on a scene before the pipeline (§10.8, SPEC §2 and §7).

Each turns a Scene into a new Scene; ``apply`` runs the ones the options ask for, in this
order, for every backend and output format alike (the pipeline calls it first):

0. a texture (``--texture``) for the materials that name none;
1. the up axis (``--up-axis``): the scene's up direction turned onto +z, the view models'
   up, by a rotation (never a mirror: handedness and the winding of faces stay);
2. selection (``--only``, ``--exclude``): parts or cells chosen by glob patterns of their
   names (Script 10.8.4 extracts cells so that they can be handled one by one);
3. the exploded view (``--explode``, Script 10.8.6): every part moved by t = S p - p, p the
   centre of its containment box and S = diag(sx, sy, sz), so a part keeps its shape;
4. the section (``--section a,b,c,d``): the half-space a x + b y + c z + d <= 0 kept,
   polygons clipped by the homogeneous Sutherland-Hodgman clipper in world space (w = 1),
   cut faces left open.

What a *cell* is, and how the cells are found: ``renderer/model/cells.py``.

The derived scene is kept in the source scene's ``cache`` under the operations' parameters,
so the views of a batch or an orbit with the same operations build it (and its BSP tree)
once; its ``source_face`` maps its faces back to the source scene's.
"""
from __future__ import annotations

import fnmatch
import re

import numpy as np

from ..stages import clip as clip_mod
from .batch import from_scene
from ..errors import InertOption, OptionError, RenderError
from .cells import cells, group_boxes
from .derived import derived as derived_data, seed
from ..kernels.geometry import degenerate_faces, unit_vectors
from .scene import MAX_COORDINATE, Light, Scene, is_closed_oriented, select_faces
from .source_faces import renumbered


# ---- the up axis ---------------------------------------------------------------------------

#: for each up axis: the world axis (0, 1, 2) and sign that each new coordinate x', y', z'
#: takes, a proper rotation carrying that axis onto +z (SPEC §2). The positive axes turn by
#: the cyclic permutation that brings them to +z, so that +y up takes a Y-up asset's front
#: (+z, glTF's and most exporters') to +x, the side the house's front wall (its door, at
#: x = 14) faces and from which ``onepoint`` and ``orthox`` look. A negative axis first takes
#: a half turn about the axis that becomes +x, then its positive axis's turn:
#:   +z: identity                  -z: half a turn about x: (x, -y, -z)
#:   +y: (x, y, z) -> (z, x, y)    -y: half a turn about z, then +y's: (z, -x, -y)
#:   +x: (x, y, z) -> (y, z, x)    -x: half a turn about y, then +x's: (y, -z, -x)
UP_ROTATIONS = {
    "+z": ((0, 1), (1, 1), (2, 1)),
    "-z": ((0, 1), (1, -1), (2, -1)),
    "+y": ((2, 1), (0, 1), (1, 1)),
    "-y": ((2, 1), (0, -1), (1, -1)),
    "+x": ((1, 1), (2, 1), (0, 1)),
    "-x": ((1, 1), (2, -1), (0, -1)),
}


def up_matrix(axis: str) -> np.ndarray:
    """(3, 3) float64 rotation taking the direction ``axis`` ('+y', '-x', ...) onto +z."""
    m = np.zeros((3, 3))
    for row, (col, sign) in enumerate(UP_ROTATIONS[axis]):
        m[row, col] = sign
    return m


def resolve_up(scene: Scene, asked: str | None) -> tuple[str, str]:
    """The up axis a render assumes for ``scene`` and why: asked, or (auto) the scene's."""
    if asked not in (None, "auto"):
        return asked, "asked with --up-axis"
    return scene.up_axis, scene.up_reason


def _turned(points: np.ndarray, axis: str) -> np.ndarray:
    """Points or directions (n, 3) turned: a permutation with signs, so exact, and without
    negative zeros (x + 0 and 0 - x are +0 for either zero), one pass per column."""
    points = np.asarray(points, np.float64)
    out = np.empty_like(points)
    for row, (col, sign) in enumerate(UP_ROTATIONS[axis]):
        if sign > 0:
            np.add(points[:, col], 0.0, out=out[:, row])
        else:
            np.subtract(0.0, points[:, col], out=out[:, row])
    return out


def turn_up(scene: Scene, axis: str) -> Scene:
    """The scene with its up direction ``axis`` turned onto +z (positions, normals, lights)."""
    if axis == "+z":
        return scene
    normals = scene.vertex_normals
    lights = tuple(_turned_light(light, axis) for light in scene.lights)
    return scene.replace(
        positions=_turned(scene.positions, axis),
        vertex_normals=None if normals is None else _turned(normals, axis),
        lights=lights, up_axis="+z",
        up_reason=f"turned from {axis} up ({scene.up_reason})")


def _turned_light(light: Light, axis: str) -> Light:
    import dataclasses

    location, direction = _turned(np.array([light.location, light.direction], float), axis)
    return dataclasses.replace(light, location=tuple(location), direction=tuple(direction))


def select(scene: Scene, only: tuple | None, exclude: tuple | None) -> Scene:
    """The faces of the parts or cells whose names match ``only`` (all when None), less
    those matching ``exclude``: glob patterns, a pattern with a '/' naming cells
    (``<part>/<k>``), any other one parts. A pattern that matches nothing is an error."""
    if not only and not exclude:
        return scene
    keep = _matching(scene, only, "--only") if only else np.ones(scene.n_faces, bool)
    if exclude:
        keep &= ~_matching(scene, exclude, "--exclude")
    if not keep.any():
        raise RenderError(f"--only/--exclude leave nothing of {scene.name} to render")
    if keep.all():
        return scene
    return _faces(scene, keep)


def _matching(scene: Scene, pats: tuple, flag: str) -> np.ndarray:
    """(F,) bool: the faces of the parts or cells any of the patterns names."""
    part_of_face = np.repeat(np.arange(len(scene.part_start) - 1), np.diff(scene.part_start))
    hit = np.zeros(scene.n_faces, bool)
    for pat in pats:
        match = re.compile(fnmatch.translate(pat)).match
        if "/" in pat:  # cells are found only when a pattern names them
            c = cells(scene)
            by_face = np.array([match(n) is not None for n in c.names], bool)[c.face_cell]
        else:
            by_face = np.array([match(n) is not None for n in scene.part_names],
                               bool)[part_of_face]
        if not by_face.any():
            shown = ", ".join(scene.part_names[:8]) + (
                ", ..." if len(scene.part_names) > 8 else "")
            raise RenderError(f"{flag} '{pat}' matches no part or cell of {scene.name} "
                              f"(parts: {shown}; see 'render cells')")
        hit |= by_face
    return hit


def _faces(scene: Scene, keep: np.ndarray) -> Scene:
    """The scene of the faces where ``keep`` is True (vertices shared, parts left empty
    dropped), with ``source_face`` into ``scene``."""
    start, vert, idx = select_faces(scene.poly_start, scene.poly_vert, keep)
    part_of_face = np.repeat(np.arange(len(scene.part_start) - 1), np.diff(scene.part_start))
    return _with_faces(scene, start, vert, idx, part_of_face[idx], scene.positions,
                       closed=None)


def _with_faces(scene, start, vert, idx, face_part, positions, closed, **fields) -> Scene:
    counts = np.bincount(face_part, minlength=len(scene.part_names))
    present = counts > 0
    part_start = np.concatenate([[0], np.cumsum(counts[present])]).astype(np.int64)
    names = tuple(n for n, p in zip(scene.part_names, present) if p)
    source = idx if scene.source_face is None else scene.source_face[idx]
    if closed is None:
        closed = bool(scene.closed) and is_closed_oriented(start, vert, positions)
    if scene.face_colors is not None:
        fields.setdefault("face_colors", scene.face_colors[idx])
    if scene.face_polygon is not None:
        # the cells kept of each source face (a section may cut one into more cells)
        fields.setdefault("face_polygon", renumbered(scene.face_polygon[idx]))
    return scene.replace(positions=positions, poly_start=start, poly_vert=vert,
                         face_material=scene.face_material[idx], part_start=part_start,
                         part_names=names, source_face=np.asarray(source, np.int64),
                         closed=closed, **fields)


# ---- exploded views (Script 10.8.6) --------------------------------------------------------

def groups(scene: Scene, what: str) -> np.ndarray:
    """(F,) int64 group of each face for ``--explode-parts``: nodes, cells or polygons."""
    if what == "nodes":
        return np.repeat(np.arange(len(scene.part_start) - 1), np.diff(scene.part_start))
    if what == "cells":
        return cells(scene).face_cell
    if what == "polygons":
        # the faces as the source gives them: a concave face cut into triangles moves whole
        if scene.face_polygon is not None:
            return scene.face_polygon
        return np.arange(scene.n_faces, dtype=np.int64)
    raise ValueError(what)


def box_centres(scene: Scene, group: np.ndarray) -> np.ndarray:
    """(G, 3) centre of the containment box of each group's vertices (Script 10.8.6's
    ``MED:<1,2,3>``)."""
    box = group_boxes(scene, group, int(group.max()) + 1)
    return (box[:, 0] + box[:, 1]) / 2.0


def explode(scene: Scene, factors: tuple, what: str = "nodes") -> Scene:
    """Script 10.8.6: each group (part) moved by t = S p - p, p its box centre; a vertex
    shared by two groups becomes one vertex in each, so every part keeps its shape."""
    s = np.asarray(factors, float)
    if np.all(s == 1.0):
        return scene
    group = groups(scene, what)
    centre = box_centres(scene, group)
    t = centre * s - centre
    corner_group = np.repeat(group, scene.face_sizes)
    V = scene.n_vertices
    if what == "polygons":
        # every corner its own vertex
        old_vertex, pair_group = scene.poly_vert, corner_group
        new_vert = np.arange(len(scene.poly_vert), dtype=np.int64)
    else:
        group_of_vertex = np.full(V, -1, np.int64)
        group_of_vertex[scene.poly_vert] = corner_group
        if np.array_equal(group_of_vertex[scene.poly_vert], corner_group):
            # no vertex shared by two groups (the usual parts): the vertices stay
            old_vertex = np.arange(V, dtype=np.int64)
            pair_group = np.maximum(group_of_vertex, 0)  # unused vertices: any shift
            new_vert = scene.poly_vert
        else:
            pairs, new_vert = np.unique(corner_group * V + scene.poly_vert,
                                        return_inverse=True)
            old_vertex, pair_group = pairs % V, pairs // V
    positions = scene.positions[old_vertex] + t[pair_group]
    if not (np.abs(positions) <= MAX_COORDINATE).all():
        raise RenderError(f"--explode {','.join(f'{x:g}' for x in s)} moves parts of "
                          f"{scene.name} beyond +-{MAX_COORDINATE:g}, where they cannot be "
                          "rendered reliably; use smaller factors")

    def per_vertex(a):
        return None if a is None else a[old_vertex]

    start = scene.poly_start
    vert = new_vert.reshape(-1).astype(np.int64)
    # parts moved apart stay closed when each is (the bodies of a solid); polygons moved
    # apart are loose: drawn two-sided, which is never wrong
    closed = what != "polygons" and bool(scene.closed) and is_closed_oriented(
        start, vert, positions)
    return scene.replace(positions=positions, poly_vert=vert,
                         vertex_colors=per_vertex(scene.vertex_colors),
                         vertex_normals=per_vertex(scene.vertex_normals),
                         uv=per_vertex(scene.uv),
                         closed=closed,
                         source_face=scene.source_face)


# ---- sections ------------------------------------------------------------------------------

def section(scene: Scene, plane) -> Scene:
    """The part of the scene where a x + b y + c z + d <= 0, by the homogeneous clipper on the
    world batch (w = 1): every per-vertex attribute interpolated at the cut, cut faces open."""
    a, b, c, d = (float(x) for x in plane)
    columns, widths = [], []
    for arr in (scene.vertex_colors, scene.vertex_normals, scene.uv):
        if arr is not None:
            columns.append(np.asarray(arr, np.float64))
        widths.append(0 if arr is None else arr.shape[1])
    attr = np.hstack(columns) if columns else np.zeros((scene.n_vertices, 0))
    world = from_scene(scene, attr)
    clipped, stats = clip_mod.clip_to_plane(world, (-a, -b, -c, -d))
    if clipped.n_faces == 0:
        raise RenderError(f"the section {a:g}x{b:+g}y{c:+g}z{d:+g} <= 0 leaves nothing of "
                          f"{scene.name} (it lies wholly on the removed side)")
    if stats["clipped"] == 0 and stats["outside"] == 0:
        return scene
    positions = np.ascontiguousarray(clipped.xyzw[:, :3])
    fields, col = {}, 0
    for key, width in zip(("vertex_colors", "vertex_normals", "uv"), widths):
        if width:
            values = clipped.attr[:, col:col + width]
            if key == "vertex_normals":
                values = unit_vectors(values)
            elif key == "vertex_colors":
                values = values.astype(np.float32)
            fields[key] = np.ascontiguousarray(values)
            col += width
    start, vert, face = clipped.start, clipped.vert, clipped.face
    # a polygon that only touches the plane is clipped to a point or a segment: no face
    flat = degenerate_faces(positions, start, vert)
    if flat.any():
        start, vert, kept = select_faces(start, vert, ~flat)
        face = face[kept]
    part_of_face = np.repeat(np.arange(len(scene.part_start) - 1), np.diff(scene.part_start))
    return _with_faces(scene, start, vert, face, part_of_face[face], positions,
                       closed=False, **fields)


# ---- a texture for the materials that name none ----------------------------------------

#: the files whose materials say their own textures (glTF's baseColorTexture): --texture
#: is refused for them rather than guessing which material it should go to
OWN_TEXTURES = (".gltf", ".glb")


def textured(scene: Scene, texture) -> Scene:
    """The scene with ``texture`` (a ``load.texture_file.TextureFile``) as the diffuse
    texture of every material of its faces that has none, the default material included;
    a texture the file names is never replaced (SPEC §2, ``--texture``). A glTF scene,
    and a scene whose materials all have a texture already, are refused: the option would
    do nothing, or not what it says."""
    source = scene.sources[0] if scene.sources else ""
    if source.lower().endswith(OWN_TEXTURES):
        raise OptionError(f"--texture gives a texture to OBJ, PLY, OFF and STL files; "
                          f"{scene.name} is glTF, whose materials name their own "
                          "(baseColorTexture)")
    used = np.unique(scene.face_material)
    bare = [int(m) for m in used if scene.materials[int(m)].texture is None]
    if not bare:
        raise InertOption("texture", f"every material of {scene.name} names its own "
                                     "texture, and --texture never replaces one, so it "
                                     "would do nothing")
    import dataclasses

    materials = tuple(dataclasses.replace(m, texture=texture.texture) if k in bare else m
                      for k, m in enumerate(scene.materials))
    return scene.replace(materials=materials)


# ---- all of them ---------------------------------------------------------------------------

def asked(options) -> tuple:
    """The operations' options as given (the up axis unresolved): a derived scene's mark."""
    return (options.up_axis, options.only, options.exclude, options.explode,
            options.explode_parts or "nodes", options.section, options.texture)


def operations_key(scene: Scene, options) -> tuple | None:
    """The parameters of the operations the options ask of ``scene`` (its up axis
    resolved), or None when they ask none."""
    up, _ = resolve_up(scene, options.up_axis)
    key = (up,) + asked(options)[1:]
    if up == "+z" and not any(key[1:4]) and key[5] is None and key[6] is None:
        return None
    return key


def summary(scene: Scene, options) -> str:
    """One line saying what the options' operations do to ``scene`` (for ``--stats``)."""
    up, reason = resolve_up(scene, options.up_axis)
    out = [f"up axis {up}" + ("" if up == "+z" else " turned onto +z") + f" ({reason})"]
    if options.only:
        out.append("only " + ",".join(options.only))
    if options.exclude:
        out.append("exclude " + ",".join(options.exclude))
    if options.explode:
        out.append(f"exploded by {','.join(f'{x:g}' for x in options.explode)} "
                   f"({options.explode_parts or 'nodes'})")
    if options.section:
        a, b, c, d = options.section
        out.append(f"section {a:g}x{b:+g}y{c:+g}z{d:+g} <= 0")
    if options.texture is not None:
        out.append(f"texture {options.texture.path} on the materials without one")
    return "; ".join(out)


def apply(scene: Scene, options) -> Scene:
    """The scene the options' operations make of ``scene`` (``scene`` itself when they ask
    none), built once per scene and parameters and kept with the scene."""
    if made_by(scene) == asked(options):
        # made by these very operations: applying them again would turn or move it twice
        return scene
    key = operations_key(scene, options)
    if key is None:
        return scene
    derived = derived_scene(scene, key)
    if derived is not scene:
        seed(derived, made_by, asked(options))
    return derived


@derived_data
def made_by(scene) -> tuple | None:
    """The operations (``asked``) a derived scene was made by, None for a source scene."""
    return None


@derived_data
def derived_scene(scene: Scene, key: tuple) -> Scene:
    """The scene the operations ``key`` (``operations_key``) make of ``scene``."""
    up, only, exclude, factors, parts, plane, texture = key
    derived = scene if texture is None else textured(scene, texture)
    derived = turn_up(derived, up)
    derived = select(derived, only, exclude)
    if factors is not None:
        derived = explode(derived, factors, parts)
    if plane is not None:
        derived = section(derived, plane)
    return derived

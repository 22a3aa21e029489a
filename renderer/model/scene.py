"""The scene batch: world-space convex polygons over shared vertices (struct of arrays).

Every loader and every built-in scene produces a :class:`Scene`; every later stage reads one.
Polygons are stored CSR-style, as MKPOL cells are: ``poly_vert[poly_start[f]:poly_start[f+1]]``
are the vertex indices of face ``f`` in order, counter-clockwise when seen from outside
(the external normal follows the right-hand rule). Faces are planar and convex; loaders
triangulate anything else.
"""
from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ..errors import SceneError
from ..kernels.csr import fan_triangle_count
from ..runtime.memory import small_pages
from .derived import derived

#: the largest coordinate accepted: products of two coordinates (areas, plane equations)
#: must stay far from float64 overflow
MAX_COORDINATE = 1e150
#: the smallest extent of a scene accepted, for the same reason at the other end
MIN_EXTENT = 1e-150


@dataclass(frozen=True)
class TextureTransform:
    """VRML97 TextureTransform (§10.7.6): the node's fields, which describe the inverse of
    the map applied to the texture coordinates (the texture itself moves the other way).

    matrix : the six coefficients (row by row) of an affine map of texture coordinates that
    the four fields cannot express (glTF's KHR_texture_transform with a rotation and unequal
    scales), which then replaces them; None for a plain VRML node."""

    center: tuple = (0.0, 0.0)
    rotation: float = 0.0
    scale: tuple = (1.0, 1.0)
    translation: tuple = (0.0, 0.0)
    matrix: tuple | None = None


#: a texture's filters within a level and between mipmap levels (glTF's sampler filters,
#: OpenGL's names): (texel filter, mipmap filter) of each minification filter
MIN_FILTERS = {"nearest": ("nearest", None), "linear": ("linear", None),
               "nearest_mipmap_nearest": ("nearest", "nearest"),
               "linear_mipmap_nearest": ("linear", "nearest"),
               "nearest_mipmap_linear": ("nearest", "linear"),
               "linear_mipmap_linear": ("linear", "linear")}
MAG_FILTERS = ("nearest", "linear")


@dataclass(frozen=True, eq=False)
class Texture:
    """VRML97 ImageTexture: the image, its wrap modes and an optional TextureTransform,
    with what glTF's samplers add.

    image : (h, w, 4) uint8 RGBA, top row first. url : the file it was read from (for
    exporters), or None for a generated image. repeat_s, repeat_t : wrap (True) or clamp.
    mirror_s, mirror_t : a wrapping axis mirrors every other repeat (glTF's
    MIRRORED_REPEAT). mag_filter : 'nearest' or 'linear' where a texel covers more than a
    sample; min_filter : one of ``MIN_FILTERS`` where it covers less (VRML's bilinear
    samples with trilinear mipmaps by default). uv_set : which of the scene's texture
    coordinate sets the texture reads (glTF's texCoord: TEXCOORD_0, TEXCOORD_1, ...).
    encoded : the image file's own bytes (a JPEG, a PNG, ...) as read, which ``image``
    decodes, for exporters that write the image as a file (None when it was made here).
    """

    image: np.ndarray
    url: str | None = None
    repeat_s: bool = True
    repeat_t: bool = True
    transform: TextureTransform | None = None
    mirror_s: bool = False
    mirror_t: bool = False
    mag_filter: str = "linear"
    min_filter: str = "linear_mipmap_linear"
    uv_set: int = 0
    encoded: bytes | None = field(default=None, repr=False)

    @property
    def size(self) -> tuple:
        """(width, height) in pixels."""
        return int(self.image.shape[1]), int(self.image.shape[0])


#: how a material's opacity is used: VRML's and glTF's BLEND blend it, glTF's OPAQUE
#: ignores it, glTF's MASK keeps a fragment where it is at least ``alpha_cutoff``
ALPHA_MODES = ("BLEND", "OPAQUE", "MASK")


@dataclass(frozen=True)
class Material:
    """VRML97 Material node fields (§10.7.1) plus an optional diffuse texture, and the parts
    of glTF 2.0's material model that VRML's cannot hold.

    modulate : the texture and the vertex colours multiply the diffuse colour (glTF's base
    colour = baseColorFactor x baseColorTexture x COLOR_0) instead of replacing it (VRML).
    alpha_mode, alpha_cutoff : see ``ALPHA_MODES``; the opacity is 1 - transparency times
    the texture's and the vertex colours' alpha. unlit : the base colour is shown as it is,
    without lighting (KHR_materials_unlit). emissive_texture : multiplies the emissive
    colour (glTF's emissiveTexture). single_sided : the material's back faces are culled
    (glTF's doubleSided false). approximated : what the material's source asked for that
    this model leaves out or approximates, one phrase each (``render info`` lists them).
    """

    name: str = "default"
    diffuse: tuple = (0.8, 0.8, 0.8)
    ambient_intensity: float = 0.2
    specular: tuple = (0.0, 0.0, 0.0)
    emissive: tuple = (0.0, 0.0, 0.0)
    shininess: float = 0.2
    transparency: float = 0.0
    texture: Texture | None = None
    modulate: bool = False
    alpha_mode: str = "BLEND"
    alpha_cutoff: float = 0.5
    unlit: bool = False
    emissive_texture: Texture | None = None
    single_sided: bool = False
    approximated: tuple = ()

    def textures(self) -> tuple:
        """The material's textures: (base colour or None, emissive or None)."""
        return self.texture, self.emissive_texture


@dataclass(frozen=True)
class Light:
    """A VRML97 light (§10.7.1): kind 'directional', 'point' or 'spot', with the node's
    fields (angles in radians, positions and directions in world coordinates)."""

    kind: str
    on: bool = True
    intensity: float = 1.0
    ambient_intensity: float = 0.0
    color: tuple = (1.0, 1.0, 1.0)
    location: tuple = (0.0, 0.0, 0.0)
    direction: tuple = (0.0, 0.0, -1.0)
    radius: float = 100.0
    attenuation: tuple = (1.0, 0.0, 0.0)
    beam_width: float = 1.570796
    cut_off_angle: float = 0.785398


class _Closedness:
    """``Scene.closed``: given when the scene is made, or else decided by
    ``is_closed_oriented`` on first read and kept (the first render of a scene pays it, not
    the load). Unknown is stored as None."""

    def __set_name__(self, owner, name):
        self.slot = "_" + name

    def __get__(self, scene, owner=None):
        if scene is None:
            return None  # the field's default: not known yet
        value = scene.__dict__.get(self.slot)
        if value is None:
            with small_pages():
                value = is_closed_oriented(scene.poly_start, scene.poly_vert,
                                           scene.positions, lambda: coincident_vertices(scene))
            scene.__dict__[self.slot] = value
        return value

    def __set__(self, scene, value):
        scene.__dict__[self.slot] = None if value is None else bool(value)

    @staticmethod
    def known(scene) -> bool | None:
        """The scene's closedness if it is already known, without deciding it."""
        return scene.__dict__.get("_closed")


@dataclass(frozen=True)
class Scene:
    """World-space polygons and their attributes.

    positions : (V, 3) float64, world coordinates (WC3), node transforms already applied.
    poly_start : (F + 1,) int64, CSR offsets into ``poly_vert``; ``poly_start[0] == 0``.
    poly_vert : (N,) int64, vertex indices of each face in order.
    face_material : (F,) int32, index into ``materials``.
    materials : tuple of Material, at least one.
    vertex_colors : (V, 4) float32 RGBA in 0..1, or None.
    face_colors : (F, 4) float32 RGBA in 0..1 of each face, or None: a colour per face
        replaces its material's diffuse colour (and its alpha multiplies the opacity), as
        VRML's Color node with colorPerVertex FALSE does.
    vertex_normals : (V, 3) float64 unit normals, or None.
    uv : (V, 2k) float64 texture coordinates, or None: k sets side by side, set n in
        columns 2n and 2n + 1 (glTF's TEXCOORD_n; a texture says which set it reads).
    part_start : (P + 1,) int64, CSR offsets of faces per part (scene-graph node), so that a
        whole part can be culled by its bounding box; a single part when not given.
    part_names : tuple of str, one per part.
    closed : True when every edge is shared by exactly two faces with opposite directions
        (closed and consistently oriented), which makes back-face culling safe; None when
        the scene is made means "find out on first use" (``is_closed_oriented``).
    lights : tuple of Light, the scene's own lights.
    up_axis : the direction the scene's coordinates take as up ('+y', '-z', ...), which
        ``--up-axis auto`` turns onto +z before viewing; ``up_reason`` says why (the file
        format's convention, or that a scene was already turned).
    source_face : (F,) int64 face of the scene this one was derived from (by the scene
        operations of ``renderer/model/operations.py``), or None for a scene as loaded.
    face_polygon : (F,) int64 the face of the scene's source (an OBJ, PLY or OFF face, a
        glTF triangle, a built-in's MKPOL cell) that each convex cell comes from, when a
        loader cut some into several cells (a concave or twisted file face); the cells of
        one are consecutive and numbered 0, 1, 2, ... by runs. None when every cell is a
        face of the source: nothing is stored or computed for the usual scene. Flat shading
        lights each such face once and ``render info`` counts them
        (``renderer/model/source_faces.py``); the scene operations keep it.
    sources : tuple of str, the files the scene was read from (the scene file, its material
        libraries, buffers and images), so that no output replaces one of them.
    cache : per-scene results computed on first use (bounds, normals, part boxes, BSP
        trees), and the box of every position (``point_range``, found by ``make_scene``'s
        checks); a scene made by ``replace`` starts with an empty one.
    linear : the colours (materials, vertex colours, textures once decoded) are linear
        light, lit as they are and encoded to sRGB for the picture (glTF 2.0); False for
        VRML's colours, which are the display's (built-in scenes, OBJ, PLY).
    """

    name: str
    positions: np.ndarray
    poly_start: np.ndarray
    poly_vert: np.ndarray
    face_material: np.ndarray
    materials: tuple
    vertex_colors: np.ndarray | None = None
    vertex_normals: np.ndarray | None = None
    uv: np.ndarray | None = None
    part_start: np.ndarray | None = None
    part_names: tuple = ()
    closed: bool | None = _Closedness()
    lights: tuple = ()
    sources: tuple = field(default=(), compare=False)
    notes: tuple = field(default=(), compare=False)
    up_axis: str = "+z"
    up_reason: str = "the scene's own coordinates"
    source_face: np.ndarray | None = field(default=None, compare=False, repr=False)
    face_polygon: np.ndarray | None = field(default=None, compare=False, repr=False)
    cache: dict = field(default_factory=dict, compare=False, repr=False)
    face_colors: np.ndarray | None = None
    linear: bool = False

    @property
    def n_uv_sets(self) -> int:
        """How many texture coordinate sets the scene has (columns of ``uv`` / 2)."""
        return 0 if self.uv is None else int(self.uv.shape[1]) // 2

    @property
    def n_faces(self) -> int:
        return len(self.poly_start) - 1

    @property
    def n_vertices(self) -> int:
        return len(self.positions)

    @property
    def face_sizes(self) -> np.ndarray:
        return np.diff(self.poly_start)

    def n_triangles(self) -> int:
        """Triangles after fanning every convex polygon."""
        return fan_triangle_count(self.poly_start)

    def n_polygons(self) -> int:
        """Faces as the scene's source gives them (``face_polygon``)."""
        fp = self.face_polygon
        return self.n_faces if fp is None else (int(fp[-1]) + 1 if len(fp) else 0)

    def bounds(self) -> np.ndarray:
        """(2, 3) min and max corner of the vertices that faces use."""
        return _bounds(self)

    def unit_normals(self) -> np.ndarray:
        """(F, 3) unit external normals of the faces (Newell; zero for a degenerate face)."""
        return _normals_and_planes(self)[0]

    def face_planes(self) -> np.ndarray:
        """(F, 4) the faces' planes through their centres (the mean of their vertices):
        ``plane[f, :3]`` the unit normal, ``plane[f, :3] . x = plane[f, 3]``."""
        return _normals_and_planes(self)[1]

    def point_range(self) -> tuple:
        """(lo, hi) (3,) corners of the box of every vertex, used by faces or not."""
        return point_range(self)

    @property
    def closed_if_known(self) -> bool | None:
        """``closed`` if it is already known, else None (reading ``closed`` decides it)."""
        return _Closedness.known(self)

    #: fields that say what a scene is called and where it came from, not what it is
    LABELS = ("name", "sources", "notes", "up_axis", "up_reason")

    def with_labels(self, **changes) -> "Scene":
        """A new scene with some of its ``LABELS`` changed and the same geometry, so with
        what was computed from it (the cache, closedness) kept."""
        unknown = set(changes) - set(self.LABELS)
        if unknown:
            raise TypeError(f"not labels: {', '.join(sorted(unknown))}")
        return self.replace(cache=dict(self.cache), **changes)

    def replace(self, **changes) -> "Scene":
        """A new scene with some fields changed and an empty cache: what was computed from
        the old geometry (bounds, normals, part boxes, BSP trees) is not carried over."""
        changes.setdefault("cache", {})
        # carried over as it is known: reading it here would decide it
        changes.setdefault("closed", self.closed_if_known)
        return dataclasses.replace(self, **changes)


def unique_part_names(names) -> tuple:
    """Names made distinct as a Scene's parts need them: a repeated name gains #1, #2..."""
    seen: dict[str, int] = {}
    out = []
    for n in names:
        if n in seen:
            seen[n] += 1
            out.append(f"{n}#{seen[n]}")
        else:
            seen[n] = 0
            out.append(n)
    return tuple(out)


@derived
def _bounds(scene: Scene) -> np.ndarray:
    from ..kernels.geometry import used_bounds

    return used_bounds(scene.positions, scene.poly_vert)


@derived
def _normals_and_planes(scene: Scene) -> tuple:
    from ..kernels.geometry import face_normals_and_planes

    # on normalised points: the directions are the same, and tiny or huge scenes do not
    # underflow or overflow; the planes in the same pass (the outlines' joints read them,
    # and a picture draws its outlines unless asked not to)
    with small_pages():
        return face_normals_and_planes(scene.positions, scene.poly_start, scene.poly_vert,
                                       point_range(scene))


@derived
def coincident_vertices(scene: Scene) -> tuple:
    """((V,) int64 id per vertex, number of ids): vertices at one position rounded to
    ``TOL.coincident_decimals`` share an id (``geometry.coincident_ids``); what the closed
    test of split vertices and the outlines' joints both read."""
    from ..kernels.geometry import coincident_ids

    with small_pages():
        return coincident_ids(scene.positions)


@derived
def point_range(scene: Scene) -> tuple:
    """(lo, hi) (3,) corners of the box of every vertex, used by faces or not (what
    ``make_scene`` measured on the way)."""
    from ..kernels.geometry import point_box

    return tuple(point_box(np.ascontiguousarray(scene.positions, np.float64))[:2])


class Measured(NamedTuple):
    """What ``make_scene``'s checks read off a scene's arrays, measured by a reader while it
    wrote them, so that they are not read again: the same numbers the passes would give.

    point_box : ``geometry.point_box(positions)``, (lo, hi, first non-finite point or -1).
    faces : ``geometry.check_faces`` of the faces over those points and that box, (smallest
        vertex index, largest, smallest face size, (F,) bool degenerate faces).
    materials : (smallest, largest) of ``face_material``.
    """

    point_box: tuple
    faces: tuple
    materials: tuple


def make_scene(name, positions, poly_start, poly_vert, face_material=None, materials=None,
               *, source=None, check_closed=True, measured: Measured | None = None,
               **extra) -> Scene:
    """Validate raw arrays and build a Scene. ``poly_start`` None: every face is a triangle,
    face f the corners ``poly_vert[3f:3f + 3]`` (what the mesh readers give).

    Raises SceneError (naming ``source``) for non-finite coordinates, out-of-range or negative
    indices, faces with fewer than three vertices and scenes without faces. Zero-area and
    repeated-vertex faces are dropped with a warning when others remain.

    ``measured``: what the checks measure of the arrays, when the reader measured it as it
    wrote them (``Measured``); every check is then made on its figures, with the same
    messages, and the arrays are read only to name an offender. None: measured here.
    """
    from ..kernels.csr import compact_csr
    from ..kernels.geometry import check_faces, point_box

    where = source or name
    positions = np.ascontiguousarray(positions, dtype=np.float64).reshape(-1, 3)
    poly_vert = np.ascontiguousarray(poly_vert, dtype=np.int64)
    # no offsets: every face a triangle, which the checks need not read offsets for
    triangles = poly_start is None
    if triangles:
        if len(poly_vert) % 3:
            raise SceneError(where, f"{len(poly_vert)} triangle corners are not a whole "
                                    "number of triangles")
        poly_start = np.arange(0, len(poly_vert) + 1, 3, dtype=np.int64)
    poly_start = np.ascontiguousarray(poly_start, dtype=np.int64)
    n_faces = len(poly_start) - 1
    if n_faces <= 0 or len(poly_vert) == 0:
        raise SceneError(where, "the scene has no faces")
    # one pass over the points and one over the faces find whether anything is wrong (and
    # which faces are degenerate); only then is the first offender looked for, so that the
    # message names it
    if measured is not None:
        lo, hi, first_bad = measured.point_box
        low, high, smallest, bad = measured.faces
        if len(bad) != n_faces:  # a reader's mistake, not the file's
            raise ValueError(f"measured {len(bad)} faces of {n_faces}")
    else:
        lo, hi, first_bad = point_box(positions) if len(positions) else (np.zeros(3),
                                                                          np.zeros(3), -1)
        low, high, smallest, bad = check_faces(positions, poly_start, poly_vert, lo, hi,
                                               triangles)
    if poly_start[0] != 0 or poly_start[-1] != len(poly_vert) or smallest < 0:
        raise SceneError(where, "inconsistent face offsets")
    # vertices are named by their 0-based index here: the loaders of 1-based formats (OBJ)
    # report the file's own numbers and lines before this point
    if first_bad >= 0:
        axis = int(np.argmax(~np.isfinite(positions[first_bad])))
        raise SceneError(where, f"vertex {first_bad} (counting from 0) has a non-finite "
                                f"coordinate ({'xyz'[axis]} = {positions[first_bad, axis]})")
    if len(positions) and max(-lo.min(), hi.max()) > MAX_COORDINATE:
        bad, axis = np.argwhere(np.abs(positions) > MAX_COORDINATE)[0]
        raise SceneError(where, f"vertex {bad} (counting from 0) has {'xyz'[axis]} = "
                                f"{positions[bad, axis]:g}; coordinates beyond "
                                f"+-{MAX_COORDINATE:g} cannot be rendered reliably")
    extent = float((hi - lo).max()) if len(positions) else 0.0
    if 0.0 < extent < MIN_EXTENT:
        # areas (products of two coordinate differences) would underflow to zero
        raise SceneError(where, f"the scene spans only {extent:g}; scenes smaller than "
                                f"{MIN_EXTENT:g} cannot be rendered reliably (scale it up)")
    if low < 0 or high >= len(positions):
        k = int(np.argmax((poly_vert < 0) | (poly_vert >= len(positions))))
        face = int(np.searchsorted(poly_start, k, side="right")) - 1
        have = (f"the {len(positions)} vertices are numbered 0 to {len(positions) - 1}"
                if len(positions) else "there are no vertices")
        raise SceneError(where, f"face {face} (counting from 0) refers to vertex "
                                f"{int(poly_vert[k])}, but {have}")
    if smallest < 3:
        sizes = np.diff(poly_start)
        f = int(np.argmax(sizes < 3))
        raise SceneError(where, f"face {f} (counting from 0) has {sizes[f]} vertices; a face "
                                "needs at least 3")
    if face_material is None:
        face_material = np.zeros(n_faces, np.int32)
    face_material = np.ascontiguousarray(face_material, dtype=np.int32)
    if materials is None or len(materials) == 0:
        materials = (Material(),)
    materials = tuple(materials)
    if len(face_material) != n_faces:
        raise SceneError(where, f"{len(face_material)} face materials for {n_faces} faces")
    # the kernels index the material table by these without bounds checks
    first_material, last_material = measured.materials if measured is not None else (
        (face_material.min(), face_material.max()) if n_faces else (0, 0))
    if n_faces and (first_material < 0 or last_material >= len(materials)):
        f = int(np.argmax((face_material < 0) | (face_material >= len(materials))))
        raise SceneError(where, f"face {f} (counting from 0) has material "
                                f"{int(face_material[f])}, but there are {len(materials)}")

    notes = list(extra.pop("notes", ()))
    _check_attributes(where, positions, poly_start, poly_vert, extra, notes)
    if extra.get("face_polygon") is not None:
        from .source_faces import check

        extra["face_polygon"] = np.ascontiguousarray(extra["face_polygon"], np.int64)
        problem = check(extra["face_polygon"], n_faces)
        if problem:
            raise SceneError(where, problem)
        if n_faces and extra["face_polygon"][-1] == n_faces - 1:
            extra["face_polygon"] = None  # every cell a face of its own

    if bad.any():
        if bad.all():
            raise SceneError(where, "every face is degenerate (zero area or repeated vertices)")
        msg = f"{where}: dropped {int(bad.sum())} degenerate face(s) (zero area or repeated vertices)"
        warnings.warn(msg, SceneWarning, stacklevel=2)
        notes.append(msg)
        keep = ~bad
        poly_start, poly_vert = compact_csr(poly_start, poly_vert, keep)
        face_material = face_material[keep]
        if extra.get("face_colors") is not None:
            extra["face_colors"] = extra["face_colors"][keep]
        if extra.get("face_polygon") is not None:
            from .source_faces import renumbered

            extra["face_polygon"] = renumbered(extra["face_polygon"][keep])
        part_start = extra.get("part_start")
        if part_start is not None:
            # part offsets count kept faces only: each moves back by the dropped faces
            # before it (a search among the few dropped, not a count over every face)
            part_start = np.asarray(part_start, np.int64)
            extra["part_start"] = part_start - np.searchsorted(np.flatnonzero(bad),
                                                               part_start)
    part_start = extra.pop("part_start", None)
    if part_start is None:
        part_start = np.array([0, len(poly_start) - 1], np.int64)
    part_names = tuple(extra.pop("part_names", ())) or tuple(
        f"part{i}" for i in range(len(part_start) - 1))
    closed = extra.pop("closed", None)
    if closed is None and not check_closed:
        closed = False
    # closed None: decided when a render first asks (back-face culling), not here
    return Scene(name=name, positions=positions, poly_start=poly_start, poly_vert=poly_vert,
                 face_material=face_material, materials=materials,
                 part_start=np.asarray(part_start, np.int64), part_names=part_names,
                 closed=closed, notes=tuple(notes), cache={point_range: (lo, hi)}, **extra)


def _check_attributes(where, positions, poly_start, poly_vert, extra, notes):
    """Per-vertex colours, normals and uv: one row per vertex (the kernels index them without
    bounds checks), finite colours and uv; non-finite normals, which some exporters write
    for degenerate triangles, are replaced by the normals of the faces around the vertex."""
    V = len(positions)
    F = len(poly_start) - 1
    for key, widths, rows in (("vertex_colors", (3, 4), V), ("vertex_normals", (3,), V),
                              ("uv", (2, 4, 6, 8, 10, 12, 14, 16), V),
                              ("face_colors", (4,), F)):
        arr = extra.get(key)
        if arr is None:
            continue
        arr = np.asarray(arr)
        if arr.ndim != 2 or arr.shape[0] != rows or arr.shape[1] not in widths:
            raise SceneError(where, f"{key.replace('_', ' ')} have shape {arr.shape}, "
                                    f"expected ({rows}, "
                                    f"{widths[0] if key == 'uv' else widths[-1]})")
        # min and max are NaN when any value is, and infinite when one is: two passes
        # without a temporary, and the rows are looked at only when one is not finite
        if len(arr) == 0 or (np.isfinite(arr.min()) and np.isfinite(arr.max())):
            continue
        finite = np.isfinite(arr).all(axis=1)
        k = int(np.argmax(~finite))
        if key == "face_colors":
            raise SceneError(where, f"face {k} (counting from 0) has a non-finite colour")
        if key != "vertex_normals":
            what = "colour" if key == "vertex_colors" else "texture coordinate"
            raise SceneError(where, f"vertex {k} (counting from 0) has a non-finite {what}")
        from ..kernels.geometry import vertex_normals

        fixed = np.where(finite[:, None], arr, vertex_normals(positions, poly_start, poly_vert))
        extra[key] = fixed
        msg = (f"{where}: replaced {int((~finite).sum())} non-finite vertex normal(s) by the "
               "normals of their faces")
        warnings.warn(msg, SceneWarning, stacklevel=3)
        notes.append(msg)


class SceneWarning(UserWarning):
    """Something in a scene was repaired or ignored; the render goes on."""


def select_faces(poly_start, poly_vert, keep):
    """CSR arrays of the faces where ``keep`` is True, and their old indices."""
    from ..kernels.csr import compact_csr

    keep = np.ascontiguousarray(keep, dtype=bool)
    new_start, new_vert = compact_csr(np.ascontiguousarray(poly_start, dtype=np.int64),
                                      np.ascontiguousarray(poly_vert, dtype=np.int64), keep)
    return new_start, new_vert, np.flatnonzero(keep)


def is_closed_oriented(poly_start, poly_vert, positions=None, coincident=None) -> bool:
    """True when every edge is used exactly twice, once in each direction.

    That is a closed surface whose faces all turn the same way, so that back-face culling is
    safe. When the plain test fails, vertices at the same position are merged and the test
    repeated, so that meshes whose vertices are split per face (as glTF exporters do) still
    count as closed. ``coincident``: a function giving ``coincident_ids(positions)``, when
    it may be known already (``coincident_vertices`` of a scene).
    """
    from ..kernels.geometry import coincident_ids, edges_paired

    if len(poly_vert) == 0:
        return False
    # the vertices as they are, numbered below the number of points when it is known
    if edges_paired(poly_start, poly_vert, None,
                    len(positions) if positions is not None and len(positions) else None):
        return True
    if positions is None or len(positions) == 0:
        return False
    ids, n = coincident_ids(positions) if coincident is None else coincident()
    if n == len(positions):
        return False
    return edges_paired(poly_start, poly_vert, ids)

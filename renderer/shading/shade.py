"""Shading: from the visibility buffer to colours (§10.4, §10.6).

The raster stage leaves, per sample, the triangle seen there and the perspective-correct
barycentrics of the sample in it; this stage turns them into colours:

- flat: one colour per face of the scene as its source gives it, lit once (eq. 10.11 with
  the face's normal, at its area centroid: ``source_faces``), which its cells and their
  pieces inherit; a face coloured per vertex takes the mean of its vertices' colours;
- Gouraud (eqs. 10.13-10.15): every vertex of the batch is lit (after clipping and splitting,
  so new vertices are lit too) and the colours are interpolated;
- Phong (eqs. 10.16-10.18): normals, positions and colours are interpolated and every sample
  is lit;
- unlit: a render with no light at all shows the colours as they are given (§10.7.3: "without
  any light specification, the color of faces is exactly the one specified").

A texture replaces the diffuse colour per sample (VRML97: an RGB texture replaces the Color
and the diffuse colour; its alpha multiplies the opacity) and is modulated by the lighting:
the lighting is kept as the two factors of ``illumination.illuminate`` and combined with the
texel. Lighting happens in world coordinates: the positions of the batch's vertices are
recovered from NPC through the inverse of the viewing matrix. Shading reads the batch (its
face table and its named vertex columns) and a :class:`Lighting`, never the scene.
"""
from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from ..kernels.scalars import larger, smaller
from ..model import source_faces
from ..model.derived import derived
from ..model.batch import FaceTable, Polys, read_only
from .illumination import (
    HALFWAY,
    REFLECTION,
    Lights,
    illuminate,
    light_points,
    material_table,
    shade_colour,
    unit,
    view_vector,
)
from .illumination import needs_positions
from ..runtime.blocks import ROWS, over_items, over_range
from ..runtime.jit import inline_kernel, items_kernel
from .texture import sample

FLAT, GOURAUD, PHONG, UNLIT = 0, 1, 2, 3
#: an opacity below this is drawn as transparent (one level of 8 bits)
OPAQUE_ALPHA = 1.0 - 0.5 / 255.0


@dataclass(frozen=True)
class Lighting:
    """What shading needs besides the batch.

    mats : (M, 13) float64 material table (``illumination.MATERIAL_COLUMNS``); lights :
    (L, 19) float64 lights that are on (``light.COLUMNS``), world coordinates; eye : (4,)
    homogeneous eye point (w = 0: the direction towards a viewer at infinity); two_sided :
    surfaces are lit on the side the viewer sees; spec_mode : HALFWAY or REFLECTION;
    unlit : no light at all (colours as given); atlas : the scene's textures
    (``texture.Atlas``) or None; scene : the scene lit, whose ``face_base_colours`` are
    ``face_base`` (computed when first read: a face lit from its material needs none);
    given_base : (F0, 4) base colours that replace them (an export's faces under their
    textures), or None; face_centre : (F0, 3) float64 centroid of each scene face, or no
    rows when lighting does not depend on positions (``illumination.needs_positions``);
    face_rgb : (F0, 3) the RGB of face_base when the scene has colours per face or per
    vertex (``coloured``), else None (faces are lit from their materials then).
    """

    mats: np.ndarray
    lights: np.ndarray
    eye: np.ndarray
    two_sided: bool
    spec_mode: int
    unlit: bool
    atlas: object
    scene: object
    face_centre: np.ndarray
    face_rgb: np.ndarray = None
    coloured: bool = False
    linear: bool = False
    given_base: np.ndarray = None

    @property
    def face_base(self) -> np.ndarray:
        """(F0, 4) float64 RGBA base colour of each scene face: the mean of its vertices'
        colours, or its material's diffuse colour and opacity (``face_base_colours``)."""
        return self.given_base if self.given_base is not None else face_base_colours(self.scene)

    @classmethod
    def of(cls, scene, lights: np.ndarray, eye, two_sided: bool, spec_mode: int = HALFWAY,
           atlas=None, texture_index=None) -> "Lighting":
        """The lighting of a scene under a light table (``light.light_table``), with its
        packed textures and the textures of each material (``attributes.scene_textures``)."""
        tex_index = texture_index if texture_index is not None else [-1] * len(scene.materials)
        coloured = scene.vertex_colors is not None or scene.face_colors is not None
        mats = material_table(scene.materials, tex_index)
        lights = np.ascontiguousarray(lights, np.float64).reshape(-1, 19)
        eye = np.asarray(eye, np.float64)
        # faces are lit at their centres only when where a point is matters
        centres = (face_centres(scene) if needs_positions(lights, mats, eye, two_sided)
                   else np.zeros((0, 3)))
        return cls(mats=mats, lights=lights, eye=eye, two_sided=bool(two_sided),
                   spec_mode=int(spec_mode), unlit=len(lights) == 0, atlas=atlas,
                   scene=scene, face_centre=centres,
                   face_rgb=face_rgb(scene) if coloured else None, coloured=coloured,
                   linear=bool(scene.linear))

    def display(self, colour) -> np.ndarray:
        """(4,) float32 a colour given as the display's (a background, a line colour) as
        this lighting's pictures hold it: decoded to linear light for a linear scene."""
        if self.linear:
            from ..kernels.srgb import rgba_decode

            return rgba_decode(colour).astype(np.float32)
        return np.asarray(colour, np.float32)

    @property
    def textured(self) -> bool:
        return self.atlas is not None and len(self.atlas) > 0

    def material_alpha(self) -> np.ndarray:
        """(M,) opacity of each material (1 - transparency)."""
        return 1.0 - self.mats[:, 11]


@items_kernel
def _face_base(mats, face_material, face_colors, vertex_colors, vertex_means, start, vert,
               base, lo, hi):
    """Rows lo..hi-1 of ``base`` (a block of faces of ``over_items``), row f: face f's
    material colour and opacity, or its own colour when ``face_colors`` has rows; when
    ``vertex_colors`` has rows, the mean of its vertices' colours in place of the RGB (times
    it, for a material that modulates: glTF), and their mean alpha times the opacity (the
    means of its source face's vertices when ``vertex_means`` has rows, one per face)."""
    per_face = face_colors.shape[0] > 0
    per_vertex = vertex_colors.shape[0] > 0
    means = vertex_means.shape[0] > 0
    with_alpha = vertex_colors.shape[1] == 4
    for f in range(lo, hi):
        m = face_material[f]
        if per_face:
            r, g, b, a = (np.float64(face_colors[f, 0]), np.float64(face_colors[f, 1]),
                          np.float64(face_colors[f, 2]), np.float64(face_colors[f, 3]))
        else:
            r, g, b, a = mats[m, 0], mats[m, 1], mats[m, 2], mats[m, 3]
        if per_vertex and means:
            vr, vg, vb = vertex_means[f, 0], vertex_means[f, 1], vertex_means[f, 2]
            if mats[m, 4] != 0.0:
                r, g, b = r * vr, g * vg, b * vb
            else:
                r, g, b = vr, vg, vb
            a *= vertex_means[f, 3] if with_alpha else 1.0
        elif per_vertex:
            s, e = start[f], start[f + 1]
            vr = vg = vb = alpha = 0.0
            for k in range(s, e):
                v = vert[k]
                vr += np.float64(vertex_colors[v, 0])
                vg += np.float64(vertex_colors[v, 1])
                vb += np.float64(vertex_colors[v, 2])
                alpha += np.float64(vertex_colors[v, 3]) if with_alpha else 1.0
            n = np.float64(e - s)
            if mats[m, 4] != 0.0:
                r, g, b = r * vr / n, g * vg / n, b * vb / n
            else:
                r, g, b = vr / n, vg / n, vb / n
            a = alpha / n * a
        base[f, 0], base[f, 1], base[f, 2], base[f, 3] = r, g, b, a


@derived
def face_base_colours(scene) -> np.ndarray:
    """(F, 4) RGBA base colour of every face: its material's diffuse colour and opacity, or
    the mean of its vertices' colours (Script 10.6.1: a flat face coloured per vertex; of
    its source face's vertices for a cell of a face cut into several)."""
    mats = np.array([[*m.diffuse, 1.0 - m.transparency, float(m.modulate)]
                     for m in scene.materials])
    none = np.zeros((0, 4), np.float32)
    face_colors = none if scene.face_colors is None else scene.face_colors
    vertex_colors = none if scene.vertex_colors is None else scene.vertex_colors
    means = (source_faces.vertex_colour_means(scene, vertex_colors)
             if len(vertex_colors) else None)
    base = np.empty((scene.n_faces, 4))
    over_items(_face_base, scene.n_faces, mats,
               np.ascontiguousarray(scene.face_material, np.int32),
               np.ascontiguousarray(face_colors, np.float32),
               np.ascontiguousarray(vertex_colors, np.float32),
               np.zeros((0, 4)) if means is None else means,
               np.ascontiguousarray(scene.poly_start, np.int64),
               np.ascontiguousarray(scene.poly_vert, np.int64), base)
    return base


@derived
def face_rgb(scene) -> np.ndarray:
    """(F, 3) contiguous RGB of ``face_base_colours``."""
    return np.ascontiguousarray(face_base_colours(scene)[:, :3])


def face_centres(scene) -> np.ndarray:
    """(F, 3) where a flat face is lit: the area centroid of its source face (the face as
    the scene's source gives it, ``source_faces``)."""
    return source_faces.lit_points(scene)


# ---- lighting per face and per vertex ------------------------------------------------------

def light_faces(faces: FaceTable, lighting: Lighting, factors: bool = False,
                only: np.ndarray | None = None):
    """(F0, 3) float32 flat colour of every scene face (eq. 10.11 at its centroid with its
    normal, on the side the viewer sees when two-sided), indexed by a batch's ``face``; with
    ``factors`` also the (F0, 6) factors D and S (for textured faces). ``only``: (S,) int64
    scene faces to light, the rows returned (the faces a picture shows)."""
    if lighting.unlit:
        base = lighting.face_base if only is None else lighting.face_base[only]
        lit = np.clip(base[:, :3], 0.0, 1.0).astype(np.float32)
        fac = np.zeros((len(lit), 6))
    else:
        base = lighting.face_rgb if lighting.coloured else np.zeros((0, 3))
        points = (lighting.face_centre if needs_positions(lighting.lights, lighting.mats,
                                                          lighting.eye, lighting.two_sided)
                  else np.zeros((0, 3)))
        lit, fac, _ = light_points(faces.normal, points, base, faces.material,
                                   lighting.mats, lighting.lights, lighting.eye,
                                   side=0 if lighting.two_sided else 1,
                                   spec_mode=lighting.spec_mode, want_factors=factors,
                                   clamp32=True, only=only)
    return (lit, fac) if factors else lit


@items_kernel
def _vertex_material(start, vert, face, face_material, out, lo, hi):
    """out[v]: the material of the face of each vertex v of the batch's faces lo..hi-1 (a
    block of ``over_items``; a vertex shared by faces of two blocks has their one material)."""
    for f in range(lo, hi):
        m = face_material[face[f]]
        for k in range(start[f], start[f + 1]):
            out[vert[k]] = m


def vertex_materials(polys: Polys) -> np.ndarray:
    """(V,) material of each batch vertex (one per vertex: ``normals.shading_mesh`` split
    the vertices shared by faces of different materials), or (1,) when all faces have one."""
    mats = polys.faces.material
    if len(mats) and (mats == mats[0]).all():
        return np.array([mats[0]], np.int32)
    out = np.zeros(polys.n_vertices, np.int32)
    over_items(_vertex_material, polys.n_faces, polys.start, polys.vert, read_only(polys.face),
               polys.faces.material, out)
    return out


@items_kernel
def _unproject(xyzw, m, out, lo, hi):
    """World coordinates of NPC vertices lo..hi-1 (a block of ``over_items``): back to clip
    space (times w), then through m."""
    for i in range(lo, hi):
        w = xyzw[i, 3]
        x, y, z = xyzw[i, 0] * w, xyzw[i, 1] * w, xyzw[i, 2] * w
        h = m[3, 0] * x + m[3, 1] * y + m[3, 2] * z + m[3, 3] * w
        for r in range(3):
            out[i, r] = (m[r, 0] * x + m[r, 1] * y + m[r, 2] * z + m[r, 3] * w) / h


def world_positions(polys: Polys, clip_from_world: np.ndarray) -> np.ndarray:
    """(V, 3) world coordinates of an NPC batch's vertices (NPC keeps clip w). Vertices no
    raster triangle uses may not be finite (cut from huge polygons); they are never read."""
    out = np.empty((polys.n_vertices, 3))
    over_items(_unproject, len(out), np.ascontiguousarray(polys.xyzw, np.float64),
               np.ascontiguousarray(np.linalg.inv(clip_from_world)), out)
    return out


def base_colours(polys: Polys, lighting: Lighting, material: np.ndarray) -> np.ndarray:
    """(V, 4) RGBA base colour of each batch vertex: its colour columns (times its
    material's diffuse colour for a material that modulates: glTF), or its material's."""
    if "r" in polys.attr_names:
        rgb = polys.columns("r", "g", "b")
        a = polys.columns("a")[:, 0] if "a" in polys.attr_names else np.ones(len(rgb))
        modulate = lighting.mats[:, 16] != 0.0
        if modulate.any():
            m = np.broadcast_to(material, (len(rgb),)) if len(material) == 1 else material
            rgb = np.where(modulate[m][:, None], rgb * lighting.mats[m, 0:3], rgb)
        return np.column_stack([rgb, a])
    m = lighting.mats[material]
    return np.column_stack([m[:, 0:3], 1.0 - m[:, 11]])


@dataclass
class VertexLight:
    """Gouraud's lit vertices: lit (V, 3) front colours; back (V, 3) the colours of the other
    side (two-sided surfaces) or empty; factors, factors_back (V, 6) D and S (textures) or
    empty."""

    lit: np.ndarray
    back: np.ndarray
    factors: np.ndarray
    factors_back: np.ndarray


def light_vertices(polys: Polys, lighting: Lighting, world: np.ndarray,
                   material: np.ndarray) -> VertexLight:
    """Eq. 10.13's vertex intensities: every vertex of the batch lit (both sides of a
    two-sided surface; the raster triangle's facing picks one per pixel)."""
    normals = polys.columns("nx", "ny", "nz")
    want = lighting.textured
    empty3, empty6 = np.zeros((0, 3)), np.zeros((0, 6))
    if lighting.unlit:
        if len(material) == 1 and "r" not in polys.attr_names:
            material = np.full(polys.n_vertices, material[0], np.int32)
        # clamped to float32 as lit colours are (and as the faces' unlit colours are)
        return VertexLight(np.clip(base_colours(polys, lighting, material)[:, :3], 0.0,
                                   1.0).astype(np.float32), np.zeros((0, 3), np.float32),
                           empty6, empty6)
    base = polys.columns("r", "g", "b") if "r" in polys.attr_names else empty3
    modulate = lighting.mats[:, 16] != 0.0
    if len(base) and modulate.any():
        # glTF: the vertex colours multiply the diffuse colour (VRML: they replace it)
        m = np.broadcast_to(material, (len(base),)) if len(material) == 1 else material
        base = np.where(modulate[m][:, None], base * lighting.mats[m, 0:3], base)
    if world is None or not needs_positions(lighting.lights, lighting.mats, lighting.eye):
        world = empty3
    # each vertex's colour is clamped before it is interpolated, as OpenGL does
    lit, fac, _ = light_points(normals, world, base, material, lighting.mats, lighting.lights,
                               lighting.eye, side=1, spec_mode=lighting.spec_mode,
                               want_factors=want, clamp32=True)
    back, fac_b = np.zeros((0, 3), np.float32), empty6
    if lighting.two_sided:
        back, fac_b, _ = light_points(normals, world, base, material, lighting.mats,
                                      lighting.lights, lighting.eye, side=-1,
                                      spec_mode=lighting.spec_mode, want_factors=want,
                                      clamp32=True)
    return VertexLight(lit, back, fac if want else empty6, fac_b if want else empty6)


#: the batch columns of Gouraud's lit vertices (``carried_vertex_light``): the front's
#: colours, the back's, the factors D and S of the front and of the back (textures)
LIT_COLUMNS = ("lit_r", "lit_g", "lit_b")
LIT_BACK_COLUMNS = ("lit_back_r", "lit_back_g", "lit_back_b")
FACTOR_COLUMNS = ("d_r", "d_g", "d_b", "s_r", "s_g", "s_b")
FACTOR_BACK_COLUMNS = tuple(c.replace("_", "_back_") for c in FACTOR_COLUMNS)


def vertex_light_columns(v: VertexLight) -> tuple[np.ndarray, tuple]:
    """(V, K) float64 columns of lit vertices and their names, for a batch to carry through
    clipping and the backends' splits: a vertex made on an edge then takes the colours of
    the edge's ends, interpolated, which is what Gouraud's interpolation gives the
    polygon's pixels there (eqs. 10.13-10.15), instead of being lit again."""
    parts, names = [v.lit], LIT_COLUMNS
    for block, cols in ((v.back, LIT_BACK_COLUMNS), (v.factors, FACTOR_COLUMNS),
                        (v.factors_back, FACTOR_BACK_COLUMNS)):
        if len(block):
            parts.append(block)
            names = names + cols
    return np.column_stack(parts).astype(np.float64), names


def carried_vertex_light(polys: Polys) -> VertexLight | None:
    """The lit vertices a batch carries in its columns (``vertex_light_columns``), or None
    when it carries none."""
    if LIT_COLUMNS[0] not in polys.attr_names:
        return None

    def block(cols, dtype):
        if cols[0] not in polys.attr_names:
            return np.zeros((0, len(cols)), dtype)
        return np.ascontiguousarray(polys.columns(*cols), dtype)

    # the types ``light_vertices`` gives: colours float32 (clamped), factors float64
    return VertexLight(block(LIT_COLUMNS, np.float32), block(LIT_BACK_COLUMNS, np.float32),
                       block(FACTOR_COLUMNS, np.float64),
                       block(FACTOR_BACK_COLUMNS, np.float64))


@items_kernel
def _front(xyzw, tri, tri_face, normal, world_from_clip, eye, out, lo, hi):
    """out[t] for raster triangles lo..hi-1 (a block of ``over_items``): the face of
    triangle t turns its normal towards the eye."""
    m = world_from_clip
    for t in range(lo, hi):
        # one point of the face decides: it is planar (a corner of the raster triangle,
        # which lies in that plane, brought back to world coordinates)
        v = tri[t, 0]
        w = xyzw[v, 3]
        x, y, z = xyzw[v, 0] * w, xyzw[v, 1] * w, xyzw[v, 2] * w
        h = m[3, 0] * x + m[3, 1] * y + m[3, 2] * z + m[3, 3] * w
        f = tri_face[t]
        toward_eye = 0.0
        for r in range(3):
            p = (m[r, 0] * x + m[r, 1] * y + m[r, 2] * z + m[r, 3] * w) / h
            toward_eye += normal[f, r] * (eye[r] - eye[3] * p)
        out[t] = toward_eye > 0.0


def front_facing(polys: Polys, tri: np.ndarray, tri_face: np.ndarray,
                 clip_from_world: np.ndarray, eye: np.ndarray) -> np.ndarray:
    """(T,) bool: the scene face of each raster triangle turns its front (its normal) to the
    eye (``eye``: the homogeneous eye point, w = 0 for a viewer at infinity). Decided from
    the face's plane, never from the triangle's own winding: a sliver that a split or the
    snapping leaves has no orientation to trust."""
    out = np.empty(len(tri), np.bool_)
    over_items(_front, len(tri), np.ascontiguousarray(polys.xyzw, np.float64),
               np.ascontiguousarray(tri, np.int64), np.ascontiguousarray(tri_face, np.int64),
               np.ascontiguousarray(polys.faces.normal, np.float64),
               np.ascontiguousarray(np.linalg.inv(clip_from_world)),
               np.ascontiguousarray(eye, np.float64), out)
    return out


# ---- resolving the visibility buffer -------------------------------------------------------

@inline_kernel
def _background(out, y, x, colour):
    """Sample (y, x), which no triangle covers, shows the background."""
    for c in range(4):
        out[y, x, c] = colour[c]


@items_kernel
def _resolve_flat(ids, tri_face, face_rgb, background, out, lo, hi):
    """Each sample its face's colour (a row of ``face_rgb``), or the background's: twin of
    ``_paint_flat8``: same rule, for a float picture (supersampled, outlined, blended)."""
    H, W = ids.shape
    for y in range(lo, hi):
        for x in range(W):
            t = ids[y, x]
            if t < 0:
                _background(out, y, x, background)
            else:
                f = tri_face[t]
                for c in range(3):
                    out[y, x, c] = face_rgb[f, c]
                out[y, x, 3] = 1.0


@items_kernel
def _mark_seen(ids, tri_face, seen, lo, hi):
    """seen[f]: face f is seen at some sample of the visibility buffer."""
    H, W = ids.shape
    for y in range(lo, hi):
        for x in range(W):
            t = ids[y, x]
            if t >= 0:
                seen[tri_face[t]] = True  # every writer writes True: any order gives one result


def seen_faces(ids, tri_face, n_faces: int) -> np.ndarray:
    """(S,) int64 scene faces seen at some pixel of the (H, W) int32 visibility buffer
    ``ids``, in increasing order; ``tri_face`` (T,) int64 is each raster triangle's face."""
    seen = np.zeros(n_faces, np.bool_)
    over_range(_mark_seen, ids.shape[0], ids, tri_face, seen, min_block=ROWS)
    return np.flatnonzero(seen)


@inline_kernel
def _to8(value):
    """A colour channel in 0..1 to 8 bits, rounded as ``_quantise`` rounds one sample."""
    v = np.float64(value) * 255.0 + 0.5
    return 0 if v < 0.0 else (255 if v >= 255.0 else np.uint8(v))


def _srgb_tables():
    """(first level of each of ``SRGB_BUCKETS`` equal steps of linear light, the linear
    light at which each 8-bit sRGB level begins) for ``srgb_level``."""
    from ..kernels.srgb import decode

    starts = decode((np.arange(256) - 0.5) / 255.0)
    starts[0] = -np.inf
    first = np.searchsorted(starts, np.arange(SRGB_BUCKETS) / SRGB_BUCKETS, side="right") - 1
    return first.astype(np.int64), starts


#: steps of linear light in the table that starts the search of ``srgb_level``: each is at
#: most one 8-bit level wide (the encoding's steepest slope is 12.92 at black)
SRGB_BUCKETS = 4096
_SRGB_FIRST, _SRGB_STARTS = _srgb_tables()


@inline_kernel
def srgb_level(value):
    """The 8-bit level of one channel of linear light once sRGB-encoded (IEC 61966-2-1),
    rounded as ``_to8`` rounds: the last level whose start (the decoded midpoint between it
    and the one below) is at or below the value; a table, not a power per sample."""
    v = np.float64(value)
    if not v > 0.0:
        return np.uint8(0)
    if v >= 1.0:
        return np.uint8(255)
    k = _SRGB_FIRST[int(v * SRGB_BUCKETS)]
    while k < 255 and v >= _SRGB_STARTS[k + 1]:
        k += 1
    return np.uint8(k)


@items_kernel
def _face_bytes(faces, face_rgb, background, face8):
    """Each face in ``faces`` to 8 bits once (its row of ``face_rgb``), opaque; the
    background into the last row."""
    for i in range(len(faces)):
        for c in range(3):
            face8[faces[i], c] = _to8(face_rgb[i, c])
        face8[faces[i], 3] = 255
    last = face8.shape[0] - 1
    for c in range(4):
        face8[last, c] = _to8(background[c])


@items_kernel
def _paint_flat8(ids, tri_face, background, face32, out32, lo, hi):
    """Each pixel of rows lo..hi-1 its face's four bytes or, where no triangle is, those of
    row ``background`` of ``face32`` (the faces' bytes and the picture as one uint32 per
    pixel): twin of ``_resolve_flat`` and ``_quantise``: the same rule and rounding, for an
    8-bit picture of one sample per pixel."""
    bg32 = face32[background]
    W = ids.shape[1]
    for y in range(lo, hi):
        for x in range(W):
            t = ids[y, x]
            out32[y, x] = bg32 if t < 0 else face32[tri_face[t]]


def _flat8(ids, tri_face, faces, face_rgb, n_faces, background) -> np.ndarray:
    out = np.empty(ids.shape + (4,), np.uint8)
    # only the rows of the faces seen are written, and only those are read; the last row is
    # the background's
    face8 = np.empty((n_faces + 1, 4), np.uint8)
    _face_bytes(faces, np.ascontiguousarray(face_rgb, dtype=np.float32),
                np.asarray(background, np.float32), face8)
    over_range(_paint_flat8, ids.shape[0], ids, tri_face, n_faces,
               face8.view(np.uint32).reshape(n_faces + 1),
               out.view(np.uint32).reshape(ids.shape), min_block=ROWS)
    return out


def resolve_flat8(ids, tri_face, face_rgb, background) -> np.ndarray:
    """(H, W, 4) uint8 picture: each pixel takes its face's colour (a row of the (F0, 3)
    ``face_rgb``)."""
    tri_face = np.ascontiguousarray(tri_face, dtype=np.int64)
    seen = seen_faces(ids, tri_face, len(face_rgb))
    return _flat8(ids, tri_face, seen, np.asarray(face_rgb)[seen], len(face_rgb), background)


def flat_picture8(ids, tri_face, faces: FaceTable, lighting: Lighting,
                  background) -> np.ndarray:
    """(H, W, 4) uint8 flat picture with only the faces it shows lit: of a million faces a
    picture shows a few hundred thousand at most (culled, hidden or smaller than a pixel).
    The faces' colours of a scene in linear light are sRGB-encoded; ``background`` is the
    display's."""
    tri_face = np.ascontiguousarray(tri_face, dtype=np.int64)
    n = len(faces.material)
    seen = seen_faces(ids, tri_face, n)
    lit = light_faces(faces, lighting, only=seen)
    if lighting.linear:
        from ..kernels.srgb import encode

        lit = encode(lit).astype(np.float32)
    return _flat8(ids, tri_face, seen, lit, n, background)


def resolve_flat(ids, tri_face, face_rgb, background) -> np.ndarray:
    """(H, W, 4) float32 picture: each pixel takes its face's colour."""
    out = np.empty(ids.shape + (4,), np.float32)
    over_range(_resolve_flat, ids.shape[0], ids, np.ascontiguousarray(tri_face, dtype=np.int64),
               np.ascontiguousarray(face_rgb, dtype=np.float32),
               np.asarray(background, np.float32), out, min_block=ROWS)
    return out


@inline_kernel
def _gouraud_at(bary, tri, lit, back, two, front, t, y, x):
    """Eqs. 10.13-10.15 at pixel (y, x) of raster triangle t, with perspective-correct
    weights: its vertices' colours (the back's when it shows its back) interpolated,
    clamped to 0..1."""
    b1 = bary[y, x, 0]
    b2 = bary[y, x, 1]
    b0 = 1.0 - b1 - b2
    i0, i1, i2 = tri[t, 0], tri[t, 1], tri[t, 2]
    colours = back if two and not front[t] else lit
    r = b0 * colours[i0, 0] + b1 * colours[i1, 0] + b2 * colours[i2, 0]
    g = b0 * colours[i0, 1] + b1 * colours[i1, 1] + b2 * colours[i2, 1]
    b = b0 * colours[i0, 2] + b1 * colours[i1, 2] + b2 * colours[i2, 2]
    return smaller(larger(r, 0.0), 1.0), smaller(larger(g, 0.0), 1.0), smaller(larger(b, 0.0), 1.0)


@inline_kernel
def _rgb8(r, g, b, encode):
    """An interpolated colour to 8 bits as ``_quantise`` rounds one float32 sample of it
    (sRGB-encoded first with ``encode``)."""
    if encode:
        return srgb_level(np.float32(r)), srgb_level(np.float32(g)), srgb_level(np.float32(b))
    return _to8(np.float32(r)), _to8(np.float32(g)), _to8(np.float32(b))


@items_kernel
def _resolve_gouraud(ids, bary, tri, lit, back, front, background, encode, out8, out,
                     bg8, lo, hi):
    """The picture of vertex colours interpolated (``_gouraud_at``): a float picture
    ``out``, or when ``out8`` has rows an 8-bit picture of one sample per pixel in one pass,
    each sample the same float32 colour rounded as ``_quantise`` rounds it (sRGB-encoded
    first with ``encode``; the background as it is). Both pictures in one kernel: one
    compilation serves the two. ``bg8`` (4,) uint8: the block's working memory."""
    H, W = ids.shape
    two = back.shape[0] > 0
    eight_bit = out8.shape[0] > 0
    for c in range(4):
        bg8[c] = _to8(background[c])
    for y in range(lo, hi):
        for x in range(W):
            t = ids[y, x]
            if t < 0:
                if eight_bit:
                    _background(out8, y, x, bg8)
                else:
                    _background(out, y, x, background)
                continue
            r, g, b = _gouraud_at(bary, tri, lit, back, two, front, t, y, x)
            if eight_bit:
                out8[y, x, 0], out8[y, x, 1], out8[y, x, 2] = _rgb8(r, g, b, encode)
                out8[y, x, 3] = 255
            else:
                out[y, x, 0], out[y, x, 1], out[y, x, 2] = r, g, b
                out[y, x, 3] = 1.0


def _gouraud(ids, bary, tri, vlight: VertexLight, front, background, encode, out8, out):
    over_range(_resolve_gouraud, ids.shape[0], ids, bary,
               np.ascontiguousarray(tri, dtype=np.int64),
               np.ascontiguousarray(vlight.lit, np.float32),
               np.ascontiguousarray(vlight.back, np.float32), front,
               np.asarray(background, np.float32), bool(encode), out8, out, min_block=ROWS,
               scratch=lambda: (np.empty(4, np.uint8),))


def resolve_gouraud8(ids, bary, tri, vlight: VertexLight, front, background,
                     encode: bool = False) -> np.ndarray:
    """(H, W, 4) uint8 picture from lit colours per vertex of the raster triangles, one
    sample per pixel: ``to_rgba8(resolve_gouraud(...))`` without the float picture (with
    ``encode``, the colours are linear light and the background the display's)."""
    out8 = np.empty(ids.shape + (4,), np.uint8)
    _gouraud(ids, bary, tri, vlight, front, background, encode, out8,
             np.empty((0, 0, 4), np.float32))
    return out8


def resolve_gouraud(ids, bary, tri, vlight: VertexLight, front, background) -> np.ndarray:
    """(H, W, 4) float32 picture from lit colours per vertex of the raster triangles."""
    out = np.empty(ids.shape + (4,), np.float32)
    _gouraud(ids, bary, tri, vlight, front, background, False,
             np.empty((0, 0, 4), np.uint8), out)
    return out


#: the visibility buffer as the resolve kernels read it: ids (H, W) int32 raster triangle
#: of each sample (-1: none), bary (H, W, 2) float32 its perspective-correct barycentrics,
#: tri (T, 3) int64 the raster triangles, tri_face (T,) int64 their faces, front (T,) bool
#: their faces turn their fronts to the eye (or no rows)
Samples = namedtuple("Samples", "ids bary tri tri_face front")
#: the scene's textures as the kernels read them (``texture.Atlas``; one dummy row without)
AtlasArrays = namedtuple("AtlasArrays", "texels levels table")
#: the vertex columns interpolated per sample: colour (V, 4) RGBA or no rows, uv (V, 2k)
#: texture coordinates or no rows, dev (V, 3) device x, y and 1/w (texture derivatives),
#: normals (V, 3) and world (V, 3) positions (Phong)
Columns = namedtuple("Columns", "colour uv dev normals world")
#: the lighting ``resolve`` combines: face_lit (F0, 3), face_fac (F0, 6) per face; vlit,
#: vback (V, 3) and vfac, vfac_back (V, 6) per vertex (``VertexLight``)
LitSurface = namedtuple("LitSurface", "face_lit face_fac vlit vback vfac vfac_back")


@inline_kernel
def sample_weights(bary, tri, t, y, x):
    """The corners i0, i1, i2 of raster triangle t and the perspective-correct weights
    b0, b1, b2 of sample (y, x) in it."""
    b1 = float(bary[y, x, 0])
    b2 = float(bary[y, x, 1])
    return tri[t, 0], tri[t, 1], tri[t, 2], 1.0 - b1 - b2, b1, b2


@inline_kernel
def interpolate(column, corners, weights, c):
    """Column c of a vertex array at a sample: b0 v0 + b1 v1 + b2 v2 (barycentric)."""
    return (weights[0] * column[corners[0], c] + weights[1] * column[corners[1], c]
            + weights[2] * column[corners[2], c])


@inline_kernel
def _texture_at(atlas, tex, uv, dev, corners, weights, x, y, acc):
    """acc[0:4] = texture ``tex`` at sample (y, x) of a raster triangle with corners
    (i0, i1, i2) and perspective-correct weights (b0, b1, b2): its texture coordinates (the
    set the texture reads) interpolated, and their derivatives one sample to the right and
    one down, from the triangle's perspective-correct barycentrics there, choosing the
    mipmap level."""
    texels, levels, table = atlas
    i0, i1, i2 = corners
    c0 = 2 * int(table[tex, 15])
    c1 = c0 + 1
    s = interpolate(uv, corners, weights, c0)
    tt = interpolate(uv, corners, weights, c1)
    dsdx = dtdx = dsdy = dtdy = 0.0
    for k in range(2):
        qx = x + 0.5 + (1.0 if k == 0 else 0.0)
        qy = y + 0.5 + (0.0 if k == 0 else 1.0)
        ax, ay = dev[i0, 0], dev[i0, 1]
        e1x, e1y = dev[i1, 0] - ax, dev[i1, 1] - ay
        e2x, e2y = dev[i2, 0] - ax, dev[i2, 1] - ay
        det = e1x * e2y - e2x * e1y
        if det == 0.0:
            continue
        l1 = ((qx - ax) * e2y - e2x * (qy - ay)) / det
        l2 = (e1x * (qy - ay) - (qx - ax) * e1y) / det
        l0 = 1.0 - l1 - l2
        p0, p1, p2 = l0 * dev[i0, 2], l1 * dev[i1, 2], l2 * dev[i2, 2]
        tot = p0 + p1 + p2
        if tot == 0.0:
            continue
        qs = (p0 * uv[i0, c0] + p1 * uv[i1, c0] + p2 * uv[i2, c0]) / tot
        qt = (p0 * uv[i0, c1] + p1 * uv[i1, c1] + p2 * uv[i2, c1]) / tot
        if k == 0:
            dsdx, dtdx = qs - s, qt - tt
        else:
            dsdy, dtdy = qs - s, qt - tt
    sample(texels, levels, table, tex, s, tt, dsdx, dtdx, dsdy, dtdy, acc)


@inline_kernel
def _base_at(mats, m, cols, atlas, corners, weights, x, y, acc):
    """(OD r, g, b, opacity, textured) at a sample: VRML's (the texel, else the
    interpolated vertex colour, else the material's diffuse colour: each replaces the
    others) or, for a material that modulates, glTF's base colour (diffuse x texel x vertex
    colour); the opacity 1 - transparency times the texel's and the vertex colours' alpha."""
    colour = cols.colour
    alpha = 1.0 - mats[m, 11]
    tex = int(mats[m, 12])
    textured = tex >= 0 and cols.uv.shape[0] > 0
    have_colour = colour.shape[0] > 0
    if textured:
        _texture_at(atlas, tex, cols.uv, cols.dev, corners, weights, x, y, acc)
    if mats[m, 16] != 0.0:
        od_r, od_g, od_b = mats[m, 0], mats[m, 1], mats[m, 2]
        if textured:
            od_r, od_g, od_b = od_r * acc[0], od_g * acc[1], od_b * acc[2]
            alpha *= acc[3]
        if have_colour:
            od_r *= interpolate(colour, corners, weights, 0)
            od_g *= interpolate(colour, corners, weights, 1)
            od_b *= interpolate(colour, corners, weights, 2)
            alpha *= interpolate(colour, corners, weights, 3)
    elif textured:
        od_r, od_g, od_b = acc[0], acc[1], acc[2]
        alpha *= acc[3]
    elif have_colour:
        od_r = interpolate(colour, corners, weights, 0)
        od_g = interpolate(colour, corners, weights, 1)
        od_b = interpolate(colour, corners, weights, 2)
        alpha *= interpolate(colour, corners, weights, 3)
    else:
        od_r, od_g, od_b = mats[m, 0], mats[m, 1], mats[m, 2]
    return od_r, od_g, od_b, alpha, textured


@inline_kernel
def _factors_lit(od, mats, m, factors, px):
    """px = OE + OD D + OS S from the factors D and S (``illumination.shade_colour``)."""
    shade_colour(od[0], od[1], od[2], mats, m, factors, px, 0)


@inline_kernel
def _flat_at(od, textured, mats, m, lit, f, f6, px):
    """px: flat shading, the face's colour, or its factors lighting the texel OD."""
    if textured:
        for c in range(6):
            f6[c] = lit.face_fac[f, c]
        _factors_lit(od, mats, m, f6, px)
    else:
        for c in range(3):
            px[c] = lit.face_lit[f, c]


@inline_kernel
def _gouraud_at_sample(od, textured, back, mats, m, lit, corners, weights, f6, px):
    """px: Gouraud shading (eqs. 10.13-10.15), the vertices' colours interpolated, or their
    factors interpolated and lighting the texel OD (the back's when the back shows)."""
    if textured:
        for c in range(6):
            if back:
                f6[c] = interpolate(lit.vfac_back, corners, weights, c)
            else:
                f6[c] = interpolate(lit.vfac, corners, weights, c)
        _factors_lit(od, mats, m, f6, px)
    else:
        for c in range(3):
            if back:
                px[c] = interpolate(lit.vback, corners, weights, c)
            else:
                px[c] = interpolate(lit.vlit, corners, weights, c)


@inline_kernel
def _phong_at(od, turn, mats, m, cols, corners, weights, lights, f6, px):
    """px: Phong shading (eqs. 10.16-10.18), eq. 10.11 with the normal and the world point
    interpolated (the normal turned round when ``turn``: a two-sided back)."""
    nx, ny, nz = unit(interpolate(cols.normals, corners, weights, 0),
                      interpolate(cols.normals, corners, weights, 1),
                      interpolate(cols.normals, corners, weights, 2))
    if turn:
        nx, ny, nz = -nx, -ny, -nz
    wx = interpolate(cols.world, corners, weights, 0)
    wy = interpolate(cols.world, corners, weights, 1)
    wz = interpolate(cols.world, corners, weights, 2)
    v = view_vector(lights.eye, wx, wy, wz)
    f6[0], f6[1], f6[2], f6[3], f6[4], f6[5] = illuminate(
        (nx, ny, nz), (wx, wy, wz), v, mats[m, 3], mats[m, 10], lights.table,
        lights.spec_mode)
    _factors_lit(od, mats, m, f6, px)


@inline_kernel
def _emissive_texel(mats, m, cols, atlas, corners, weights, x, y, acc, px):
    """An emissive texture: emissive = emissiveFactor x emissiveTexture, in place of the
    factor alone (glTF)."""
    _texture_at(atlas, int(mats[m, 17]), cols.uv, cols.dev, corners, weights, x, y, acc)
    for c in range(3):
        px[c] += mats[m, 7 + c] * (acc[c] - 1.0)


@items_kernel
def _resolve(samples, face_material, mats, mode, lit, cols, atlas, lights, two_sided,
             background, out, f6, acc, px, lo, hi):
    """The general resolve: textures, Phong, colours per vertex, transparency (twin of the
    fast paths ``_resolve_flat``, ``_paint_flat8`` and ``_resolve_gouraud``: the same
    rules, for what they do not draw).

    Per sample: the base colour OD and its opacity (``_base_at``), then the colour by
    ``mode`` (FLAT: the face's factors; GOURAUD: the vertices' colours or factors,
    interpolated; PHONG: eq. 10.11 with the interpolated normal; UNLIT: OD itself), OD as
    it is for an unlit material (KHR_materials_unlit), and an emissive texture's texel
    times the emissive colour in place of the emissive colour. ``out``: the picture (H, W,
    4) and the opacity (H, W): 1 for a material whose alpha mode is not BLEND (OPAQUE
    ignores the alpha; the samples of a MASK material that reach shading are those its
    cutoff kept). ``f6`` (6,), ``acc`` (5,) and ``px`` (3,): the block's working memory.
    """
    ids, bary, tri, tri_face, front = samples
    picture, alpha_out = out
    H, W = ids.shape
    have_colour = cols.colour.shape[0] > 0
    have_uv = cols.uv.shape[0] > 0
    two = lit.vback.shape[0] > 0
    for y in range(lo, hi):
        for x in range(W):
            t = ids[y, x]
            if t < 0:
                _background(picture, y, x, background)
                alpha_out[y, x] = 0.0
                continue
            i0, i1, i2, b0, b1, b2 = sample_weights(bary, tri, t, y, x)
            corners, weights = (i0, i1, i2), (b0, b1, b2)
            f = tri_face[t]
            m = face_material[f]
            od_r, od_g, od_b, alpha, textured = _base_at(mats, m, cols, atlas, corners,
                                                         weights, x, y, acc)
            od = (od_r, od_g, od_b)
            if mats[m, 14] != 0.0:
                alpha = 1.0
            if mats[m, 13] != 0.0 or (mode == 3 and (textured or have_colour)):
                px[0], px[1], px[2] = od_r, od_g, od_b
            elif mode == 0 or mode == 3:
                _flat_at(od, textured and mode == 0, mats, m, lit, f, f6, px)
            elif mode == 1:
                _gouraud_at_sample(od, textured, two and not front[t], mats, m, lit, corners,
                                   weights, f6, px)
            else:
                _phong_at(od, two_sided and not front[t], mats, m, cols, corners, weights,
                          lights, f6, px)
            if int(mats[m, 17]) >= 0 and have_uv and mode != 3 and mats[m, 13] == 0.0:
                _emissive_texel(mats, m, cols, atlas, corners, weights, x, y, acc, px)
            for c in range(3):
                picture[y, x, c] = smaller(larger(px[c], 0.0), 1.0)
            picture[y, x, 3] = 1.0
            alpha_out[y, x] = alpha


@items_kernel
def _mask_kept(samples, face_material, mats, cols, atlas, kept, acc, lo, hi):
    """kept[y, x]: the sample's alpha (``_base_at``) reaches its material's cutoff.
    ``acc`` (5,): the block's working memory."""
    ids, bary, tri, tri_face, _ = samples
    H, W = ids.shape
    for y in range(lo, hi):
        for x in range(W):
            t = ids[y, x]
            if t < 0:
                kept[y, x] = False
                continue
            i0, i1, i2, b0, b1, b2 = sample_weights(bary, tri, t, y, x)
            corners, weights = (i0, i1, i2), (b0, b1, b2)
            m = face_material[tri_face[t]]
            _, _, _, alpha, _ = _base_at(mats, m, cols, atlas, corners, weights, x, y, acc)
            kept[y, x] = alpha >= mats[m, 15]


def _atlas_arrays(atlas) -> AtlasArrays:
    if atlas is None or len(atlas) == 0:
        return AtlasArrays(np.zeros((1, 4), np.float32), np.zeros((1, 3), np.int64),
                           np.zeros((1, 16)))
    return AtlasArrays(atlas.texels, atlas.levels, atlas.table)


def mask_kept(ids, bary, tri, tri_face, polys: Polys, lighting: Lighting, colour, uv,
              dev) -> np.ndarray:
    """(H, W) bool: the sample of raster triangle ``ids`` (-1: none) is kept by its alpha
    mask (glTF's MASK: alpha >= alphaCutoff)."""
    kept = np.empty(ids.shape, np.bool_)
    none = np.zeros((0, 3))
    over_range(_mask_kept, ids.shape[0],
               Samples(ids, bary, np.ascontiguousarray(tri, np.int64),
                       np.ascontiguousarray(tri_face, np.int64), np.zeros(0, np.bool_)),
               polys.faces.material.astype(np.int64), lighting.mats,
               Columns(colour, uv, dev, none, none), _atlas_arrays(lighting.atlas), kept,
               min_block=ROWS, scratch=lambda: (np.empty(5),))
    return kept


@inline_kernel
def _screen_depth(bary, tri, xyzw, t, y, x):
    """NPC depth of sample (y, x) of raster triangle t: its perspective-correct weights
    back to the screen's, where NPC z is linear (l_k proportional to b_k w_k)."""
    i0, i1, i2, b0, b1, b2 = sample_weights(bary, tri, t, y, x)
    l0, l1, l2 = b0 * xyzw[i0, 3], b1 * xyzw[i1, 3], b2 * xyzw[i2, 3]
    total = l0 + l1 + l2
    return np.float32((l0 * xyzw[i0, 2] + l1 * xyzw[i1, 2] + l2 * xyzw[i2, 2])
                      / total) if total != 0.0 else np.float32(xyzw[i0, 2])


@items_kernel
def _npc_depth(ids, bary, tri, xyzw, out, lo, hi):
    """The NPC depth of every sample (``_screen_depth``), -inf where there is none."""
    H, W = ids.shape
    for y in range(lo, hi):
        for x in range(W):
            t = ids[y, x]
            out[y, x] = np.float32(-np.inf) if t < 0 else _screen_depth(bary, tri, xyzw, t,
                                                                        y, x)


def npc_depth(ids, bary, tri, xyzw) -> np.ndarray:
    """(H, W) float32 NPC depth of each sample of raster triangle ``ids`` (-inf for none)
    from its perspective-correct barycentrics."""
    out = np.empty(ids.shape, np.float32)
    over_range(_npc_depth, ids.shape[0], ids, bary, np.ascontiguousarray(tri, np.int64),
               np.ascontiguousarray(xyzw, np.float64), out, min_block=ROWS)
    return out


@dataclass
class Surface:
    """Everything ``resolve`` reads besides the visibility buffer, for one batch: the mode,
    the per-face and per-vertex lighting that mode needs, and the interpolated columns."""

    mode: int
    face_lit: np.ndarray
    face_fac: np.ndarray
    vlight: VertexLight
    normals: np.ndarray
    world: np.ndarray
    colour: np.ndarray
    uv: np.ndarray
    dev: np.ndarray


def resolve(ids, bary, tri, tri_face, front, polys: Polys, lighting: Lighting,
            surface: Surface, background):
    """(H, W, 4) float32 picture and (H, W) float32 opacity of every sample."""
    out = np.empty(ids.shape + (4,), np.float32)
    alpha = np.empty(ids.shape, np.float32)
    if bary is None:
        bary = np.zeros(ids.shape + (2,), np.float32)
    v = surface.vlight
    over_range(_resolve, ids.shape[0],
               Samples(ids, bary, np.ascontiguousarray(tri, np.int64),
                       np.ascontiguousarray(tri_face, np.int64), front),
               polys.faces.material.astype(np.int64), lighting.mats, surface.mode,
               LitSurface(surface.face_lit, surface.face_fac, v.lit, v.back, v.factors,
                          v.factors_back),
               # contiguous, whatever slices the stages handed on: one signature
               Columns(*(np.ascontiguousarray(c) for c in (surface.colour, surface.uv,
                                                           surface.dev, surface.normals,
                                                           surface.world))),
               _atlas_arrays(lighting.atlas),
               Lights(lighting.lights, lighting.eye, lighting.spec_mode), lighting.two_sided,
               np.asarray(background, np.float64), (out, alpha), min_block=ROWS,
               scratch=lambda: (np.empty(6), np.empty(5), np.empty(3)))
    return out, alpha


@items_kernel
def _quantise(picture, ssaa, encode, out, lo, hi):
    """Average ssaa x ssaa samples per pixel and round to 8 bits; with ``encode`` the
    colours (not the alpha) are linear light, sRGB-encoded after the average."""
    H, W = out.shape[0], out.shape[1]
    inv = 1.0 / (ssaa * ssaa)
    for y in range(lo, hi):
        for x in range(W):
            for c in range(4):
                acc = 0.0
                for j in range(ssaa):
                    for i in range(ssaa):
                        acc += picture[y * ssaa + j, x * ssaa + i, c]
                acc *= inv
                if encode and c < 3:
                    out[y, x, c] = srgb_level(acc)
                    continue
                v = acc * 255.0 + 0.5
                out[y, x, c] = 0 if v < 0.0 else (255 if v >= 255.0 else np.uint8(v))


def to_rgba8(picture: np.ndarray, ssaa: int = 1, encode: bool = False) -> np.ndarray:
    """(H, W, 4) uint8 from a float picture in 0..1, averaging ssaa x ssaa samples; with
    ``encode`` the picture is linear light (glTF), sRGB-encoded on the way."""
    H, W = picture.shape[0] // ssaa, picture.shape[1] // ssaa
    out = np.empty((H, W, 4), np.uint8)
    over_range(_quantise, out.shape[0], picture, ssaa, bool(encode), out, min_block=ROWS)
    return out


__all__ = ["Lighting", "light_faces", "light_vertices", "resolve", "to_rgba8", "HALFWAY",
           "REFLECTION"]

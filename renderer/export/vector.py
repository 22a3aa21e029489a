"""The vector picture: what SVG, PDF and SWF files draw (§10.3.4, Script 10.3.7, Script 10.8.7).

The ``colour`` stage turns the pipeline's object-space result into a :class:`VectorPicture`:
filled paths in device pixels, in drawing order, each with one RGBA colour from the shading
stage, plus the outline style. Exporters write it and never reach back to the scene.

Two kinds of picture (``--vector``):

- ``fragments``: the exact visible fragments, front to back with the apparent boundary
  (Script 10.3.7). Fragments are disjoint, so the order they are drawn in does not matter;
  the fragments of one scene face with one colour (the pieces a BSP split or an occluder cut
  it into) are merged into one path, their union when outlines are drawn, so that an
  outline follows the face's visible boundary and not the cuts. The file holds only what is seen: far smaller than all the polygons.
- ``painter``: every polygon that survives clipping and culling, back to front, drawn over
  each other: what a translucent fill needs (Figure 10.55), and a hidden-line picture when
  outlines are drawn over opaque fills.

Colours: flat shading gives each scene face one colour (``shade.light_faces``), alpha
``1 - transparency`` of its material; ``--fill`` (FILLCOLOR of Script 10.8.7) replaces them
all. A vector fill is one colour, so Gouraud and Phong shading fill each path with its
face's flat colour (for colours per vertex the lit mean of its vertices' colours, as flat
shading gives it), and say so. A textured face fills with its texture's lit mean over it;
with ``--vector-textures image`` (the default, over the visible fragments) the picture also
holds images of its texels (``textures.TextureImages``), which its writers draw over the
fills, clipped to each path. Outlines
(``--line-color``, ``--line-width``, LINECOLOR and LINESIZE of Script 10.8.7) are drawn when
a line option is given (or ``--edges`` is on, where the options have it); a translucent fill
of exact fragments would show the background where the hidden polygons are, so fragments
refuse it (``--vector painter`` draws it).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import RenderError



class ApproximationWarning(UserWarning):
    """A vector output draws something as a documented approximation of the picture."""


@dataclass(frozen=True)
class VectorPicture:
    """Filled paths in device pixels (x right, y down), in drawing order.

    xy : (N, 2) float64 ring vertices. ring_start : (R + 1,) int64 CSR offsets of the rings
    into ``xy``. path_start : (P + 1,) int64 CSR offsets of each path's rings into
    ``ring_start``; a path is filled with the non-zero rule (outer rings have a positive
    signed area in device coordinates, x_i y_(i+1) - x_(i+1) y_i summed, holes a negative
    one). rgba : (P, 4) float64 fill colour of each path in 0..1. face : (P,) int64 the scene
    face of each path. width, height : the picture's size in pixels. background : (4,) RGBA,
    alpha 0 for none. stroke : (4,) RGBA of the outlines, or None for no outlines;
    stroke_width : in pixels. painter : True when the paths overlap and are drawn back to
    front, False for disjoint visible fragments.
    """

    xy: np.ndarray
    ring_start: np.ndarray
    path_start: np.ndarray
    rgba: np.ndarray
    face: np.ndarray
    width: int
    height: int
    background: tuple
    stroke: tuple | None
    stroke_width: float
    painter: bool
    stats: dict = field(default_factory=dict, compare=False)
    lines: tuple = ()
    #: the images drawn over textured paths (``textures.TextureImages``), None for none
    textures: object = None

    @property
    def n_paths(self) -> int:
        return len(self.path_start) - 1

    def rings(self, p: int) -> list:
        """The rings of path p as (m, 2) arrays (for tests and debugging)."""
        return [self.xy[self.ring_start[r]:self.ring_start[r + 1]]
                for r in range(self.path_start[p], self.path_start[p + 1])]

    def rgba8(self) -> np.ndarray:
        """(P, 4) uint8 fill colours as files store them."""
        return to8(self.rgba)

    def ring_areas(self) -> np.ndarray:
        """(R,) signed area of each ring (positive for outer rings)."""
        return ring_areas(self.xy, self.ring_start)


def to8(rgba) -> np.ndarray:
    """Colours in 0..1 to 8-bit levels (rounded)."""
    return np.clip(np.rint(np.asarray(rgba, np.float64) * 255.0), 0, 255).astype(np.uint8)


def ring_areas(xy: np.ndarray, ring_start: np.ndarray) -> np.ndarray:
    """(R,) signed areas of CSR rings, x_i y_(i+1) - x_(i+1) y_i summed over each ring / 2."""
    n = len(ring_start) - 1
    if n == 0:
        return np.zeros(0)
    nxt = np.arange(1, len(xy) + 1)
    nxt[ring_start[1:] - 1] = ring_start[:-1]
    cross = xy[:, 0] * xy[nxt, 1] - xy[nxt, 0] * xy[:, 1]
    return np.add.reduceat(cross, ring_start[:-1]) / 2.0


# ---- options ----------------------------------------------------------------------------

def is_vector(exporter) -> bool:
    from . import Need

    return exporter.needs in (Need.FRAGMENTS, Need.ORDERED)


@dataclass(frozen=True)
class VectorStyle:
    """How a vector picture is drawn, as the options decided it: the background, and the
    outline stroke (its colour, None for none) and width."""

    background: tuple
    stroke: tuple | None
    stroke_width: float
    #: ``--vector-textures``: 'image' draws a textured face with its texture, 'mean' fills
    #: it with the texture's mean colour over the face
    textures: str = "image"

    @classmethod
    def of(cls, options) -> "VectorStyle":
        return cls(tuple(options.background), outline(options), float(options.line_width),
                   str(getattr(options, "vector_textures", None) or "image"))


def _style(options) -> VectorStyle:
    """The style of a picture drawn for ``options`` (RenderOptions, or a VectorStyle)."""
    return options if isinstance(options, VectorStyle) else VectorStyle.of(options)


def outline(options) -> tuple | None:
    """The outline colour, or None when no outlines are drawn: they are drawn when a line
    option is given, or when the options have ``edges`` and it is on."""
    edges = getattr(options, "edges", None)
    if edges or options.given("line_color") or options.given("line_width"):
        return tuple(options.line_color)
    return None


def painter_needed(scene, options) -> bool:
    """Whether the picture is the painter's (``--vector``, or by default when some fill is
    translucent); a translucent material with ``--vector fragments`` is refused."""
    from ..enums import Vector

    if options.vector is Vector.PAINTER:
        return True
    if options.fill is not None:
        translucent = options.fill[3] < 1.0
    else:
        used = np.unique(scene.face_material)
        translucent = any(scene.materials[m].transparency > 0
                          and scene.materials[m].alpha_mode == "BLEND" for m in used)
    if options.vector is Vector.FRAGMENTS and translucent:
        raise RenderError(f"{scene.name}: translucent materials need --vector painter: the "
                          "visible fragments leave out what would show through them")
    return translucent


# ---- the colour stage ---------------------------------------------------------------------

def face_alpha(scene) -> np.ndarray:
    """(F0,) float64 opacity of every scene face, 1 - its material's transparency (1 for a
    material whose alpha mode is not BLEND: glTF's OPAQUE and MASK)."""
    transparency = np.array([m.transparency if m.alpha_mode == "BLEND" else 0.0
                             for m in scene.materials], np.float64)
    return 1.0 - transparency[scene.face_material]


def _glTF_faces(scene, lighting, polys, textured):
    """The faces' flat colours where one colour per material is not the picture: the base
    colour times the mean of its texture over each textured face (glTF's rule; the texture
    of a material that does not modulate replaces its diffuse colour, VRML's), the
    emissive colour times its texture's mean, sRGB-encoded for a scene in linear light.
    ``textured`` is ``_texture_means``'s. Returns (F0, 3) colours, lit, or None when
    nothing of that kind is in the scene."""
    from ..kernels.srgb import encode

    face_tex, means, _ = textured
    if face_tex is None and not scene.linear:
        return None
    rgb = _lit_faces(scene, lighting, polys, textured,
                     means[:, :3] if face_tex is not None else None)
    return encode(rgb) if scene.linear else rgb


def texel_light(scene, lighting, polys, textured) -> tuple:
    """What a textured face's lit colour is of its texel t (the texture's colour, in the
    scene's light): A t + B per channel, ((F0, 3) A, (F0, 3) B), from the face lit with a
    texel of 0 and of 1 (the light is affine in the colour: its diffuse and ambient terms
    scale it, its specular and emissive ones add to it)."""
    face_tex = textured[0]
    zero = _lit_faces(scene, lighting, polys, textured, np.zeros((len(face_tex), 3)))
    one = _lit_faces(scene, lighting, polys, textured, np.ones((len(face_tex), 3)))
    return one - zero, zero


def _lit_faces(scene, lighting, polys, textured, texel) -> np.ndarray:
    """(F0, 3) the faces lit flat, in the scene's light, a textured face's texture being
    ``texel`` over it ((F0, 3); None: no face is textured)."""
    from dataclasses import replace

    from ..shading import shade

    face_tex, _, emissive_mean = textured
    base = lighting.face_base
    if texel is not None:
        base = base.copy()
        modulate = np.array([m.modulate for m in scene.materials], bool)[scene.face_material]
        on = face_tex >= 0
        base[:, :3] = np.where((on & modulate)[:, None], base[:, :3] * texel,
                               np.where(on[:, None], texel, base[:, :3]))
    lit_lighting = replace(lighting, face_rgb=np.ascontiguousarray(base[:, :3]),
                           coloured=True, given_base=base)
    rgb = np.asarray(shade.light_faces(polys.faces, lit_lighting), np.float64)
    if emissive_mean is not None and not lighting.unlit:
        e = lighting.mats[scene.face_material, 7:10]
        unlit = lighting.mats[scene.face_material, 13] != 0.0
        rgb = np.where(unlit[:, None], rgb, np.clip(rgb + e * (emissive_mean - 1.0), 0, 1))
    return rgb


def _texture_means(scene):
    """The base colour texture of each scene face ((F0,) int64 index into the scene's packed
    textures, ``attributes.scene_textures``, -1 for none), its (F0, 4) mean over the face
    (in the scene's light), and the (F0, 3) mean of its emissive texture for glTF (or
    None); (None, None, None) when no face is textured."""
    from ..shading import attributes

    if not any(t is not None for m in scene.materials for t in m.textures()):
        return None, None, None
    atlas, index = attributes.scene_textures(scene)
    uv = attributes.texture_coordinates(scene)
    face_tex = index[scene.face_material, 0]
    means = texture_means(atlas, face_tex, uv, scene)
    emissive_mean = None
    modulate = np.array([m.modulate for m in scene.materials], bool)[scene.face_material]
    etex = np.where(modulate, index[scene.face_material, 1], -1)
    if (etex >= 0).any():
        emissive_mean = texture_means(atlas, etex, uv, scene)[:, :3]
    return face_tex, means, emissive_mean


def imaged(scene, face_tex) -> np.ndarray:
    """(F0,) int64 ``face_tex`` where a face's texture can be drawn as an image over its
    fill (an opaque material and texture: not glTF's MASK, nothing see-through), -1
    elsewhere."""
    from ..shading import attributes

    atlas, _ = attributes.scene_textures(scene)
    opaque = np.array([m.alpha_mode != "MASK" and (m.alpha_mode == "OPAQUE"
                                                   or m.transparency == 0.0)
                       for m in scene.materials], bool)[scene.face_material]
    clear = np.append(atlas.has_alpha, False)[face_tex]
    return np.where(opaque & ~clear & (face_tex >= 0), face_tex, -1)


def texture_means(atlas, face_tex, uv, scene) -> np.ndarray:
    """(F0, 4) ``texture.face_means`` of the scene's faces."""
    from ..shading.texture import face_means

    return face_means(atlas, face_tex, uv, scene.poly_start, scene.poly_vert)


def _smooth_name(options) -> str:
    """The smooth shading's name for a warning ('Gouraud' or 'Phong')."""
    return "Phong" if str(options.shading) == "phong" else "Gouraud"


def _warn_approximations(scene, faces: np.ndarray, gouraud: bool, options, exporter_name,
                         images=None):
    """Say what a vector picture of scene faces ``faces`` draws approximately; ``images``:
    (F0,) the faces whose textures are drawn as images (``imaged``), None for none."""
    if options.fill is not None:
        return
    name = exporter_name.upper()
    drawn = images is not None and (images[faces] >= 0).any()
    if gouraud:
        warnings.warn(f"{name}: {_smooth_name(options)} shading is drawn with one "
                      "colour per path, its face's flat colour (for colours per vertex the "
                      "lit mean of its vertices' colours)" + (
                          "; a textured face's image is multiplied by its face's mean "
                          "light, so the light's gradient over it was flattened"
                          if drawn else ""), ApproximationWarning, stacklevel=3)
    used = set(np.unique(scene.face_material[faces]).tolist())
    mats = [scene.materials[k] for k in sorted(used)]
    as_mean = [m for k, m in zip(sorted(used), mats) if m.texture is not None and not (
        images is not None and (images[faces][scene.face_material[faces] == k] >= 0).all())]
    gltf = []
    if as_mean:
        gltf.append("textures as their mean colour over each face")
    if any(m.modulate and m.emissive_texture is not None for m in mats):
        gltf.append("emissive textures as their mean colour over each face")
    if any(m.alpha_mode == "MASK" for m in mats):
        gltf.append("alpha-masked (MASK) faces whole, without their cut-outs")
    if any(m.alpha_mode == "BLEND" and m.modulate and m.texture is not None
           and (m.texture.image[..., 3] < 255).any() for m in mats):
        gltf.append("blended textures with their factor's alpha only")
    if gltf:
        warnings.warn(f"{name}: one fill per path draws " + "; ".join(gltf),
                      ApproximationWarning, stacklevel=3)


def path_colours(face: np.ndarray, face_rgb: np.ndarray, alpha: np.ndarray, fill) -> np.ndarray:
    """(P, 4) float64 fill of each path: the flat colour of its face (``face_rgb``, lit: for
    colours per vertex the lit mean of its vertices' colours, as flat shading gives it), with
    the face's opacity; ``fill`` replaces them all."""
    n = len(face)
    if fill is not None:
        return np.tile(np.asarray(fill, np.float64), (n, 1))
    out = np.empty((n, 4))
    out[:, :3] = face_rgb[face]
    out[:, 3] = alpha[face]
    return out


def from_polygons(polys, rgba: np.ndarray, width: int, height: int, options,
                  stats: dict) -> VectorPicture:
    """A painter's picture: each device polygon of ``polys`` one path, in the batch's order
    (back to front), turned to a positive area."""
    sizes = np.diff(polys.start)
    xy = polys.xyzw[polys.vert, :2]
    area = ring_areas(xy, polys.start)
    # reverse the vertex order of negative polygons, so that every ring fills on one side
    pos = np.arange(len(xy)) - np.repeat(polys.start[:-1], sizes)
    rev = np.repeat(area < 0, sizes)
    take = np.where(rev, np.repeat(polys.start[1:], sizes) - 1 - pos, np.arange(len(xy)))
    keep = area != 0
    xy = xy[take]
    if not keep.all():
        from ..kernels.csr import compact_csr

        start, vert = compact_csr(polys.start, np.arange(len(xy), dtype=np.int64), keep)
        xy, ring_start, rgba, face = xy[vert], start, rgba[keep], polys.face[keep]
    else:
        ring_start, face = polys.start.copy(), polys.face.copy()
    return _picture(xy, ring_start, np.arange(len(ring_start), dtype=np.int64), rgba, face,
                    width, height, options, True, stats)


def from_fragments(frags, rgba: np.ndarray, width: int, height: int, options,
                   stats: dict) -> VectorPicture:
    """A picture of the visible fragments: the fragments of one face and one 8-bit colour
    filled together as one path (their cuts are not seen); its lines are the drawing's
    edges (``lines``), not the paths' strokes."""
    n = frags.n_fragments
    key8 = to8(rgba).astype(np.int64)
    key = np.column_stack([frags.face, key8])
    if n:
        order = np.lexsort(key.T[::-1])
        new_group = np.ones(n, bool)
        new_group[1:] = np.any(key[order][1:] != key[order][:-1], axis=1)
    else:
        order, new_group = np.zeros(0, np.int64), np.zeros(0, bool)
    group_start = np.flatnonzero(new_group)
    return _grouped(frags, order, group_start, rgba, width, height, options, stats)


def _grouped(frags, order, group_start, rgba, width, height, options, stats):
    """The fragments of each group as the rings of one path, without a union: filled
    together, the cuts between them are not seen."""
    from ..model.batch import select_csr

    stats["merged"] = len(order) - len(group_start)
    # rings of the fragments in group order, then their points
    ring_of_frag_start, ring_idx = select_csr(frags.frag_start,
                                              np.arange(frags.frag_start[-1]), order)
    ring_start, point_idx = select_csr(frags.ring_start, np.arange(len(frags.xy)), ring_idx)
    path_start = ring_of_frag_start[np.append(group_start, len(order))]
    firsts = order[group_start]
    return _picture(frags.xy[point_idx], ring_start, path_start, rgba[firsts],
                    frags.face[firsts], width, height, options, False, stats)


def _picture(xy, ring_start, path_start, rgba, face, width, height, options, painter,
             stats) -> VectorPicture:
    style = _style(options)
    # a painter's polygons are stroked by the line options (Script 10.8.7); the visible
    # fragments are drawn with the drawing's edges instead (``lines``)
    stroke = style.stroke if painter else None
    stats.update(paths=len(path_start) - 1, rings=len(ring_start) - 1, points=len(xy))
    return VectorPicture(xy=np.ascontiguousarray(xy, np.float64), ring_start=ring_start,
                         path_start=path_start, rgba=rgba, face=face, width=width,
                         height=height, background=style.background, stroke=stroke,
                         stroke_width=style.stroke_width, painter=painter, stats=stats)


def colour(setup, polys, frags, workstation, stats: dict) -> VectorPicture:
    """The ``colour`` stage: the vector picture of a render (``pipeline.Setup``) whose last
    stage left the visible fragments ``frags`` (with the drawing's edges as its lines, and
    with ``--vector-textures image`` its textured paths' images, ``textures``), or else the
    ordered device ``polys``."""
    from dataclasses import replace

    from ..shading import shade
    from ..enums import Shading

    scene = setup.scene
    # any smooth shading is one colour per path in a vector file
    gouraud = setup.shading in (Shading.GOURAUD, Shading.PHONG)
    textured = _texture_means(scene)
    face_rgb = _glTF_faces(scene, setup.lighting, polys, textured)
    if face_rgb is None:
        face_rgb = shade.light_faces(polys.faces, setup.lighting)
    alpha = face_alpha(scene)
    width, height = setup.size
    style, name = setup.vector_style, setup.format_name
    if frags is not None:
        images = None
        if style.textures == "image" and setup.fill is None and textured[0] is not None \
                and not setup.lines_only:
            images = imaged(scene, textured[0])
        rgba = path_colours(frags.face, face_rgb, alpha, setup.fill)
        _warn_approximations(scene, frags.face, gouraud, setup, name, images)
        if setup.lines_only:
            frags, rgba = _no_fragments(frags), rgba[:0]
        picture = from_fragments(frags, rgba, width, height, style, stats)
        if images is not None:
            from .textures import texture_images

            layer = texture_images(setup, workstation, picture, images,
                                   texel_light(scene, setup.lighting, polys, textured))
            if layer is not None:
                stats["texture_images"] = {"images": len(layer),
                                           "pixels": int(layer.start[-1]),
                                           "worst_pixels": round(layer.worst, 3)}
                if layer.worst > 1.0:
                    warnings.warn(f"{name.upper()}: a texture image is placed up to "
                                  f"{layer.worst:.1f} pixels off its place (a perspective "
                                  "view bends a texture's map, which its triangles follow "
                                  "only so far)",
                                  ApproximationWarning, stacklevel=2)
                picture = replace(picture, textures=layer)
        return drawn_lines(setup, polys, workstation, picture, stats)
    rgba = path_colours(polys.face, face_rgb, alpha, setup.fill)
    _warn_approximations(scene, polys.face, gouraud, setup, name)
    return from_polygons(polys, rgba, width, height, style, stats)


def _no_fragments(frags):
    """The fragments of a drawing of lines only: none (the faces hide, but are not drawn)."""
    from dataclasses import replace

    return replace(frags, xy=frags.xy[:0], z=frags.z[:0], attr=frags.attr[:0],
                   ring_start=frags.ring_start[:1], frag_start=frags.frag_start[:1],
                   face=frags.face[:0], source=frags.source[:0])


def drawn_lines(setup, polys, workstation, picture: VectorPicture,
                stats: dict) -> VectorPicture:
    """``picture`` with the drawing's edges (``hsr.edges``) of the NPC batch ``polys`` as
    its lines: the visible ones when outlines are on (``setup.edges``), the hidden ones as
    ``--hidden-lines`` says."""
    from dataclasses import replace

    from . import lines
    from ..shading import hidden_lines

    hidden = hidden_lines.mode(setup) != "none"
    visible = bool(setup.edges) and setup.line_color[3] > 0
    if not (hidden or visible):
        return picture
    segments = hidden_lines.segments(setup, polys, workstation)
    sets = lines.line_sets(segments, setup, visible)
    stats["lines"] = {"pieces": len(segments.xy), "hidden": int(segments.hidden.sum()),
                           "polylines": [s.n_lines for s in sets]}
    return replace(picture, lines=sets)

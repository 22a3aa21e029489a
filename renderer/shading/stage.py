"""The shade stage of a render: from the visibility buffer to the RGBA8 picture.

In order: the opaque surfaces are shaded (``shade``); transparent surfaces, which the raster
stage left out of the visibility buffer, are peeled one layer at a time from the front and
composited over them; outlines are laid on top (``outline``), over the hidden lines when
they are asked for (``hidden_lines``; with ``--lines-only`` over the background alone); the
supersamples are averaged.

Transparency (VRML's Material.transparency, a texture's alpha, a vertex colour's alpha) is
blended in the order the backend gives:

- object-space backends (depth-sort, BSP) paint back to front, so a transparent polygon is
  blended over whatever was painted before it: at each pixel the transparent polygons drawn
  after the last opaque one, in drawing order;
- the z-buffer has no order, so its rule is depth peeling: at each pixel the transparent
  surfaces in front of the nearest opaque one, sorted by their depth at that pixel (exact for
  any arrangement, interpenetrating surfaces included).

Both composite the same way (front to back: C += (1 - A) a c, A += (1 - A) a), and stop with
an error past ``MAX_LAYERS`` overlapping transparent surfaces at one pixel.

glTF's alpha modes: an OPAQUE material is opaque whatever its alpha; a MASK material keeps a
sample where its alpha (factor x texel x vertex colour) is at least its cutoff and drops it
otherwise, in the depth test too. Its triangles are peeled after the opaque ones in the same
way (front to back in the backend's order, each layer only where nothing nearer was kept),
and a sample that passes the cutoff joins the visibility buffer as an opaque one: the
picture, the outlines, the depth and what the transparent surfaces blend over are then those
of an alpha-tested depth buffer, exact per sample.

A scene in linear light (glTF) is shaded in linear light, the background and line colours
decoded to it, and the picture sRGB-encoded as it is rounded to 8 bits.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from . import hidden_lines, outline, shade
from ..kernels.geometry import fan_triangles
from ..model.derived import derived
from ..stages import raster
from ..errors import RenderError
from .illumination import ALPHA_COLUMN, BLEND, MASK
from ..runtime.blocks import ROWS, over_range
from ..runtime.jit import kernel
from ..enums import HSR, Shading

@dataclass(frozen=True)
class Raster:
    """The raster stage's products, which the shade stage reads: the device batch
    (``polys``), its fan triangles (``tri``, (T, 3) vertex indices) and the polygon of each
    (``tri_poly``), the workstation transformation, the visibility buffer (``frame``) and
    the raster triangles left for peeling (``see_through``, None when none is
    transparent)."""

    polys: object
    tri: np.ndarray
    tri_poly: np.ndarray
    workstation: object
    frame: raster.Frame
    see_through: np.ndarray | None = None


#: transparent surfaces that may overlap at one pixel
MAX_LAYERS = 64
#: samples of alpha-masked surfaces (glTF's MASK) dropped in front of one another at a pixel
MAX_MASK_LAYERS = 256


def wants_barycentrics(s) -> bool:
    """Whether shading interpolates anything inside the triangles."""
    return s.shading is not Shading.FLAT or s.lighting.textured


def triangle_faces(r) -> np.ndarray:
    """(T,) the scene face of each raster triangle (a writable array: the kernels are
    compiled for those, and a read-only one would be another signature to compile)."""
    face = r.polys.face
    if len(r.tri_poly) == r.polys.n_faces:
        # every polygon is one triangle, in order: no gather, unless the batch still holds
        # the scene's read-only face ids (nothing was culled)
        return face if face.flags.writeable else face.copy()
    return face[r.tri_poly]


def transparent_faces(s) -> np.ndarray | None:
    """(F0,) bool of the scene faces that may be seen through, or None when none may (the
    faces of a material whose alpha mode is not BLEND never are)."""
    return _transparent_faces(s.scene, s.lighting.atlas is not None, lighting=s.lighting)


@derived
def _transparent_faces(scene, textured: bool, lighting) -> np.ndarray | None:
    blend = lighting.mats[:, ALPHA_COLUMN] == BLEND
    clear = np.zeros(len(blend), bool)
    if textured:
        tex = lighting.mats[:, 12].astype(np.int64)
        clear = np.array([t >= 0 and lighting.atlas.has_alpha[t] for t in tex], bool)
    if not lighting.coloured:
        # a face without colours of its own has its material's opacity
        # (``face_base_colours``): decided per material, then looked up per face
        clear |= lighting.material_alpha() < shade.OPAQUE_ALPHA
        return _faces_of_materials(scene, clear & blend)
    if not blend.any():
        return None
    maybe = lighting.face_base[:, 3] < shade.OPAQUE_ALPHA
    if scene.vertex_colors is not None and np.asarray(scene.vertex_colors).shape[1] == 4:
        low = np.asarray(scene.vertex_colors)[:, 3] < shade.OPAQUE_ALPHA
        if low.any():
            maybe |= np.maximum.reduceat(low[scene.poly_vert], scene.poly_start[:-1]) > 0
    maybe |= clear[scene.face_material]
    maybe &= blend[scene.face_material]
    return maybe if maybe.any() else None


def masked_faces(s) -> np.ndarray | None:
    """(F0,) bool of the scene faces of alpha-masked materials (glTF's MASK), or None."""
    return _masked_faces(s.scene, mats=s.lighting.mats)


@derived
def _masked_faces(scene, mats) -> np.ndarray | None:
    return _faces_of_materials(scene, mats[:, ALPHA_COLUMN] == MASK)


def _faces_of_materials(scene, chosen: np.ndarray) -> np.ndarray | None:
    """(F0,) bool of the scene faces whose material is ``chosen`` ((M,) bool), or None when
    no face's is (the per-face lookup is left out when no material is)."""
    if not chosen.any():
        return None
    faces = chosen[scene.face_material]
    return faces if faces.any() else None


def rasterize(s, polys, workstation) -> Raster:
    """The raster stage: the device batch's fan triangles, the opaque ones into the
    visibility buffer (all of them when nothing is transparent or masked), then the masked
    ones where their cutoff keeps them; the transparent ones are kept for peeling."""
    tri, tri_poly = fan_triangles(polys.start, polys.vert)
    r = Raster(polys, tri, tri_poly, workstation, None)
    depth_test = s.backend is HSR.ZBUFFER
    maybe, cut = transparent_faces(s), masked_faces(s)
    if maybe is None and cut is None:
        return replace(r, frame=_raster(s, r, polys.xyzw, tri, depth_test=depth_test))
    tri_face = triangle_faces(r)
    see = np.zeros(len(tri), bool) if maybe is None else maybe[tri_face]
    masked = np.zeros(len(tri), bool) if cut is None else cut[tri_face]
    if not (see.any() or masked.any()):
        return replace(r, frame=_raster(s, r, polys.xyzw, tri, depth_test=depth_test))
    opaque = np.flatnonzero(~(see | masked))
    frame = _raster(s, r, polys.xyzw, tri[opaque], depth_test=depth_test)
    # with no opaque triangle at all the buffer stays background, for the peeling
    if len(opaque):
        ids = frame.tri_id
        frame.tri_id = np.where(ids >= 0, opaque[np.maximum(ids, 0)], -1).astype(np.int32)
    r = replace(r, frame=frame)
    if masked.any():
        _merge_masked(s, r, np.flatnonzero(masked), tri_face)
    return replace(r, see_through=np.flatnonzero(see)) if see.any() else r


def _raster(s, r, xyzw, tri, depth_test, **kw):
    return raster.rasterize(xyzw, tri, s.width, s.height, depth_test=depth_test,
                            depth_bits=s.depth_bits if depth_test and not kw else 32,
                            want_bary=wants_barycentrics(s) or bool(kw),
                            workstation=r.workstation, **kw)


def _peel_setup(s, r, frame, idx):
    """What peeling the raster triangles ``idx`` over ``frame`` starts from: the vertices
    and triangles to raster with the depth test, and (H, W) float32 the depth of what is
    drawn already (-inf for the background). The z-buffer peels by depth; the painter's
    backends by the drawing order, each triangle its own vertices all at the depth of its
    rank (later is nearer). Returns (xyzw, triangles, depth floor, rank keys or None)."""
    polys = r.polys
    tri = r.tri[idx]
    if s.backend is HSR.ZBUFFER:
        if frame.depth.dtype == np.float32:
            init = frame.depth
        else:
            init = np.where(frame.depth >= 0, frame.depth / raster.DEPTH24, -np.inf)
        return polys.xyzw, tri, np.ascontiguousarray(init, np.float32), None
    n_all = len(r.tri)
    key = ((np.arange(n_all) + 1.0) / (n_all + 1.0)).astype(np.float64)
    xyzw = polys.xyzw[tri.reshape(-1)].copy()
    xyzw[:, 2] = np.repeat(key[idx], 3)
    tri_r = np.arange(3 * len(idx), dtype=np.int64).reshape(-1, 3)
    ids = frame.tri_id
    init = np.where(ids >= 0, key[np.maximum(ids, 0)], -np.inf)
    return xyzw, tri_r, np.ascontiguousarray(init, np.float32), key


def _merge_masked(s, r, idx, tri_face):
    """The alpha-masked raster triangles ``idx`` into ``frame``: peeled front to back in
    the backend's order, each sample kept (written into the visibility buffer, its depth
    and barycentrics) where its alpha reaches its material's cutoff, and the next layer
    looked for behind it where it is dropped."""
    frame = r.frame
    xyzw, tri_r, init, key = _peel_setup(s, r, frame, idx)
    depth_range = {"init": init.copy(), "ceiling": np.full(init.shape, np.inf, np.float32)}
    colour, uv, dev = vertex_columns(r)
    float_depth = frame.depth.dtype == np.float32
    for fr, hit, ids in _layers(s, r, xyzw, tri_r, idx, depth_range, MAX_MASK_LAYERS,
                                f"more than {MAX_MASK_LAYERS} alpha-masked surfaces are cut "
                                "away in front of one another at one pixel"):
        kept = shade.mask_kept(ids, fr.bary, r.tri, tri_face, r.polys, s.lighting, colour,
                               uv, dev)
        won = hit & kept
        if won.any():
            frame.tri_id[won] = ids[won]
            if frame.bary is not None:
                frame.bary[won] = fr.bary[won]
            depth = fr.depth if key is None else shade.npc_depth(ids, fr.bary, r.tri,
                                                                  r.polys.xyzw)
            if float_depth:
                frame.depth[won] = depth[won]
            else:
                frame.depth[won] = np.round(np.clip(depth[won], 0.0, 1.0)
                                            * raster.DEPTH24).astype(np.int32)
            # nothing behind a kept sample is looked for again
            depth_range["init"] = np.where(won, fr.depth, depth_range["init"]).astype(
                np.float32)


def vertex_columns(r):
    """(colour (V, 4) or no rows, uv (V, 2k) or no rows, device x, y and 1/w (V, 3) or no
    rows) of the batch's vertices, as the resolve kernels read them."""
    polys = r.polys
    colour = (np.column_stack([polys.columns("r", "g", "b"), polys.columns("a")])
              if "r" in polys.attr_names else np.zeros((0, 4)))
    uv = np.zeros((0, 2))
    if "u" in polys.attr_names:
        names = [n for n in polys.attr_names if n[:1] in "uv" and n[1:].isdigit() or
                 n in ("u", "v")]
        uv = np.ascontiguousarray(polys.columns(*names))
    dev = np.zeros((0, 3))
    if len(uv):
        ws, x = r.workstation, polys.xyzw
        with np.errstate(all="ignore"):  # vertices of no raster triangle may not be finite
            dev = np.column_stack([ws.offset_x + ws.scale_x * x[:, 0],
                                   ws.offset_y - ws.scale_y * x[:, 1], 1.0 / x[:, 3]])
    return colour, uv, dev


def surface(s, r, front) -> shade.Surface:
    """What ``shade.resolve`` needs for this render's batch."""
    polys, lighting = r.polys, s.lighting
    empty3, empty6 = np.zeros((0, 3)), np.zeros((0, 6))
    # the colours' type whether or not the vertices are lit: one signature of the kernels
    none = shade.VertexLight(np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32),
                             empty6, empty6)
    colour, uv, dev = vertex_columns(r)
    face_lit, face_fac = np.zeros((0, 3), np.float32), empty6
    normals = world = empty3
    vlight = none
    if lighting.unlit:
        # colours as given: texels, interpolated vertex colours, or the face's own
        mode = shade.UNLIT
        face_lit = shade.light_faces(polys.faces, lighting)
    elif s.shading is Shading.FLAT:
        mode = shade.FLAT
        face_lit, face_fac = shade.light_faces(polys.faces, lighting, factors=True)
    else:
        if s.shading is Shading.GOURAUD:
            mode = shade.GOURAUD
            vlight = vertex_light(s, r)
        else:
            mode = shade.UNLIT if lighting.unlit else shade.PHONG
            normals = polys.columns("nx", "ny", "nz")
            world = shade.world_positions(polys, s.viewing.clip_from_world)
    return shade.Surface(mode, face_lit, face_fac, vlight, normals, world, colour, uv, dev)


def vertex_light(s, r) -> shade.VertexLight:
    """Gouraud's lit vertices of the raster batch ``r.polys``: those its batch carries (lit before
    anything was cut, pipeline stage ``light``), or, with no light at all, the vertices'
    colours as they are."""
    carried = shade.carried_vertex_light(r.polys)
    if carried is not None:
        return carried
    polys, lighting = r.polys, s.lighting
    world = (shade.world_positions(polys, s.viewing.clip_from_world)
             if shade.needs_positions(lighting.lights, lighting.mats, lighting.eye)
             else None)
    return shade.light_vertices(polys, lighting, world, shade.vertex_materials(polys))


def shade_path(s, r) -> str:
    """Which of the shade stage's paths draws this picture:

    - ``flat8``: flat, untextured, opaque, one sample a pixel: each face's colour straight
      to 8 bits (twin of ``flat``, for the common case);
    - ``flat``: the same with supersamples, averaged in floats;
    - ``gouraud8``: Gouraud, untextured, opaque, no vertex alpha, one sample, no outlines:
      interpolated vertex colours straight to 8 bits (twin of ``gouraud``);
    - ``gouraud``: the same in floats (supersamples, outlines);
    - ``general``: any shading with textures, vertex alpha, masks or Phong
      (``shade.resolve``);
    - ``peeled``: the general path, then the transparent surfaces peeled front to back
      over it.

    A drawing with hidden lines or of lines only takes a float path."""
    lighting = s.lighting
    opaque = r.see_through is None
    direct = s.ssaa == 1 and not _drawing(s)
    if s.shading is Shading.FLAT and not lighting.textured and opaque:
        return "flat8" if direct else "flat"
    if (s.shading is Shading.GOURAUD and not lighting.textured and opaque
            and "a" not in r.polys.attr_names):
        return "gouraud8" if direct and not _outlined(s) else "gouraud"
    return "general" if opaque else "peeled"


def _outlined(s) -> bool:
    return bool(s.edges and s.line_color[3] > 0)


def _drawing(s) -> bool:
    """Hidden lines are drawn, or lines only."""
    return hidden_lines.mode(s) != "none" or s.lines_only


def shade_frame(s, r) -> np.ndarray:
    """The shade stage: (H, W, 4) uint8 picture of the raster stage's products ``r``, by
    the path ``shade_path`` names, with the outlines laid on top."""
    path = shade_path(s, r)
    lighting = s.lighting
    tri_face = triangle_faces(r)
    front = (shade.front_facing(r.polys, r.tri, tri_face, s.viewing.clip_from_world,
                                lighting.eye) if lighting.two_sided
             else np.ones(len(r.tri), np.bool_))
    joints = outline.smooth_joints(s.scene, s.crease) if _outlined(s) else None
    # the display's colours as they are for the 8-bit paths, in the picture's light else
    if path == "flat8":
        rgba = _flat8(s, r, tri_face)
        if joints is not None:
            outline.draw8(rgba, outlines(s, r, tri_face, front, joints), s.line_color)
        return rgba
    if path == "gouraud8":
        return _gouraud8(s, r, front)
    background = lighting.display(s.background)
    if path == "flat":
        pic = _flat(s, r, tri_face, background)
    elif path == "gouraud":
        pic = _gouraud(s, r, front, background)
    else:
        pic = _general(s, r, tri_face, front, background, peel=path == "peeled")
    if s.lines_only:
        # a drawing of lines only: the faces hid what is behind them, and are not drawn
        pic[:] = background
    if hidden_lines.mode(s) != "none":
        outline.draw(pic, hidden_lines.coverage(s, r), lighting.display(s.hidden_line_color))
    if joints is not None:
        outline.draw(pic, outlines(s, r, tri_face, front, joints),
                     lighting.display(s.line_color))
    return shade.to_rgba8(pic, s.ssaa, lighting.linear)


def _flat8(s, r, tri_face) -> np.ndarray:
    """Path ``flat8`` (twin of ``_flat``): each face's lit colour straight to 8 bits."""
    return shade.flat_picture8(r.frame.tri_id, tri_face, r.polys.faces, s.lighting,
                               np.asarray(s.background, np.float32))


def _flat(s, r, tri_face, background) -> np.ndarray:
    """Path ``flat`` (twin of ``_flat8``): each face's lit colour, in floats."""
    face_rgb = shade.light_faces(r.polys.faces, s.lighting)
    return shade.resolve_flat(r.frame.tri_id, tri_face, face_rgb, background)


def _gouraud8(s, r, front) -> np.ndarray:
    """Path ``gouraud8`` (twin of ``_gouraud``): lit vertex colours interpolated straight
    to 8 bits."""
    return shade.resolve_gouraud8(r.frame.tri_id, r.frame.bary, r.tri, vertex_light(s, r),
                                  front, np.asarray(s.background, np.float32),
                                  s.lighting.linear)


def _gouraud(s, r, front, background) -> np.ndarray:
    """Path ``gouraud`` (twin of ``_gouraud8``): lit vertex colours interpolated in
    floats."""
    return shade.resolve_gouraud(r.frame.tri_id, r.frame.bary, r.tri, vertex_light(s, r),
                                 front, background)


def _general(s, r, tri_face, front, background, peel: bool) -> np.ndarray:
    """Paths ``general`` and ``peeled``: ``shade.resolve`` of every sample (textures, vertex
    alpha, Phong, masks), and with ``peel`` the transparent surfaces blended over it."""
    surf = surface(s, r, front)
    pic, _ = shade.resolve(r.frame.tri_id, r.frame.bary, r.tri, tri_face, front, r.polys,
                           s.lighting, surf, background)
    if peel:
        pic = _blend_layers(s, r, pic, surf, front, tri_face, background)
    return pic


def outlines(s, r, tri_face, front, joints) -> np.ndarray:
    """(H, W) float32 outline coverage of the raster stage's products ``r``."""
    rays = outline.sample_rays(s.viewing.clip_from_world, r.workstation)
    return outline.coverage(r.frame.tri_id, r.frame.depth, tri_face, front, joints,
                            s.line_width * s.ssaa, rays, s.ssaa)


def _layers(s, r, xyzw, tri_r, idx, depth_range: dict, limit: int, too_many: str):
    """The layers of the raster triangles ``idx`` (as ``_peel_setup`` gives them), front
    to back: each nearest sample behind ``depth_range["ceiling"]`` and in front of
    ``depth_range["init"]`` (which the caller may move between layers), as (frame, hit,
    ids of the raster triangles seen); RenderError ``too_many`` past ``limit`` layers."""
    for layer in range(limit + 1):
        fr = _raster(s, r, xyzw, tri_r, True, depth_init=depth_range["init"],
                     depth_ceiling=depth_range["ceiling"])
        hit = fr.tri_id >= 0
        if not hit.any():
            return
        if layer == limit:
            raise RenderError(too_many)
        yield fr, hit, np.where(hit, idx[np.maximum(fr.tri_id, 0)], -1).astype(np.int32)
        depth_range["ceiling"] = np.where(hit, fr.depth, depth_range["ceiling"]).astype(
            np.float32)


def _blend_layers(s, r, opaque: np.ndarray, surf, front, tri_face, background) -> np.ndarray:
    """The transparent triangles ``r.see_through`` peeled front to back over ``opaque``."""
    frame, polys = r.frame, r.polys
    idx = r.see_through
    xyzw, tri_r, init, _ = _peel_setup(s, r, frame, idx)
    depth_range = {"init": init, "ceiling": np.full(init.shape, np.inf, np.float32)}
    acc = np.zeros(opaque.shape, np.float32)
    for fr, hit, ids in _layers(s, r, xyzw, tri_r, idx, depth_range, MAX_LAYERS,
                                f"more than {MAX_LAYERS} transparent surfaces overlap at one "
                                "pixel; make some of them opaque"):
        pic, alpha = shade.resolve(ids, fr.bary, r.tri, tri_face, front, polys, s.lighting,
                                   surf, background)
        over_range(_under, hit.shape[0], acc, pic, alpha, hit, min_block=ROWS)
    out = np.empty_like(opaque)
    over_range(_over, acc.shape[0], acc, opaque, out, min_block=ROWS)
    return out


@kernel
def _under(acc, pic, alpha, hit, lo, hi):
    """Composite a layer behind what is accumulated (front to back, premultiplied)."""
    H, W = hit.shape
    for y in range(lo, hi):
        for x in range(W):
            if hit[y, x]:
                k = (1.0 - acc[y, x, 3]) * alpha[y, x]
                for c in range(3):
                    acc[y, x, c] += k * pic[y, x, c]
                acc[y, x, 3] += k


@kernel
def _over(acc, opaque, out, lo, hi):
    """The accumulated transparent layers over the opaque picture (straight alpha out)."""
    H, W = acc.shape[0], acc.shape[1]
    for y in range(lo, hi):
        for x in range(W):
            a = acc[y, x, 3]
            oa = opaque[y, x, 3]
            total = a + (1.0 - a) * oa
            for c in range(3):
                premult = acc[y, x, c] + (1.0 - a) * opaque[y, x, c] * oa
                out[y, x, c] = premult / total if total > 0.0 else opaque[y, x, c]
            out[y, x, 3] = total

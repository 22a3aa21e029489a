"""Textured paths of a vector picture drawn with their textures (``--vector-textures image``).

A textured path (the visible fragments of one textured face) keeps its fill, the lit mean
colour of its texture over the face, which closes the seams between paths; over it, clipped
to the path moved out by half a seam (so that no seam opens between two images), goes an
image of the face's texture: the texels of the face's box in texture space (its crop),
lit as the face is, placed by the affine map of texture space to the drawing.

Texture space is that of the texture's first level after its transform: u = s' W, v =
(1 - t') H for (s', t') the transformed coordinates of an image W x H. On a planar face the
clip coordinates X, Y, W are affine functions of (u, v), so the map to device pixels is the
homography ``(X / W, Y / W)``, fitted to the face's corners. In a parallel view W is
constant and the map is affine: one image per path, exact. In a perspective view a face
is drawn as triangles (a fan of it, each side cut into ``level`` parts), each placed by
the affine map through its corners' true places and clipped to its own triangle (a
homography keeps lines straight, so the triangle is exact), until every triangle's map is
within ``TOL.vector_texture_error`` pixels of the homography over it.

A crop samples the texture with the picture's own filter (``texture.sample_transformed``):
one image pixel per texel where a texel covers a device pixel or more, else one per a few
texels (along u and along v apart), filtered from the mipmap level of that size, so an
image holds its texels or about one pixel per device pixel. A texel t is lit as A t + B,
the face's light (``vector.texel_light``: its diffuse and ambient terms scale the colour,
its specular and emissive ones add), in the scene's light (linear for glTF), and encoded
as the PNG encodes its pixels: exact for flat shading, the face's mean light for Gouraud
and Phong.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..kernels.scalars import larger
from ..runtime.jit import kernel
from ..shading.texture import sample_transformed
from ..tolerance import TOL
from .paths import SEAM_WIDTH

#: the largest side of a crop, in its pixels (a face whose texture repeats past it is drawn
#: with a coarser step)
MAX_SIDE = 2048
#: the most parts a side of a perspective face's triangle is cut into (its triangles then
#: number this squared)
MAX_SPLIT = 16
#: the longest a texel may be on the drawing, in extents of its face there (plus a pixel),
#: and in pixels: longer, the face's texture coordinates nearly meet in a line, or the face
#: lies within one texel, and its mean colour is its picture (SWF's bitmap matrices hold
#: at most 819 pixels per texel)
MAX_STRETCH = 8.0
MAX_TEXEL = 512.0
#: the longest a clip path's corner moves, in seam halves (a sharp corner's miter is long)
MITER_LIMIT = 4.0


@dataclass(frozen=True)
class TextureImages:
    """Images drawn over textured paths, each clipped to its path.

    path : (K,) int64 the path each image is clipped to, in drawing order: the smallest
    paths first, so that a sliver's clip, grown by half a seam, does not widen it over its
    neighbours (a path's images are consecutive: the triangles of a perspective face). size : (K, 2) int64 (width, height) of each image in pixels.
    start : (K + 1,) int64 CSR offsets of each image's pixels (row by row, top row first)
    into ``rgba``: (N, 4) uint8. matrix : (K, 2, 3) float64 affine map of image pixels
    (x right, y down; pixel (i, j) is the square [i, i + 1] x [j, j + 1]) to device pixels.
    triangle : (K, 3, 2) float64 an image's own clip in its pixels, a triangle (the part
    of its face it draws, in a perspective view), NaN for none.
    clip_xy : (N, 2) float64 the picture's ring points moved out by half a seam
    (``dilated``): the images' clip paths, so that no seam opens between two images.
    worst : the largest distance in pixels between a placed image and the texture's true
    place (0 in parallel views up to rounding)."""

    path: np.ndarray
    size: np.ndarray
    start: np.ndarray
    rgba: np.ndarray
    matrix: np.ndarray
    triangle: np.ndarray
    clip_xy: np.ndarray
    worst: float = 0.0

    def __len__(self) -> int:
        return len(self.path)

    def image(self, k: int) -> np.ndarray:
        """Image k as an (height, width, 4) uint8 array."""
        w, h = (int(v) for v in self.size[k])
        return self.rgba[self.start[k]:self.start[k + 1]].reshape(h, w, 4)

    def runs(self) -> tuple:
        """The paths in drawing order and where the images of each start (a path's images
        are consecutive)."""
        return runs(self.path)


def runs(path: np.ndarray) -> tuple:
    """The values of the runs of equal consecutive values of ``path`` and where each run
    starts."""
    first = np.flatnonzero(np.r_[True, path[1:] != path[:-1]]) if len(path) else path
    return path[first], first


class _Corners(NamedTuple):
    """The corners of the textured paths' faces, CSR ``cs`` over the paths (``owner``: the
    path of each corner): texture space (u, v) of their texture's first level, clip
    coordinates, device pixels; with each path's texture and the (T, 2) first-level sizes
    of the textures."""

    cs: np.ndarray
    owner: np.ndarray
    u: np.ndarray
    v: np.ndarray
    clip: np.ndarray
    device: np.ndarray
    tex: np.ndarray
    size0: np.ndarray


def texture_images(setup, workstation, picture, face_tex, light):
    """The ``TextureImages`` of a ``vector.VectorPicture``'s paths (their scene faces
    ``picture.face``) whose face's base colour texture is ``face_tex[face]`` (an index into
    ``attributes.scene_textures``'s atlas, -1 for none), lit as ``light`` says (A, B: the
    face's colour of its texel t is A t + B, ``vector.texel_light``), or None when no path
    can be drawn so. A face whose texture
    coordinates meet in a line (or a point) is a strip of the texels along it; a face with
    a corner behind the eye keeps its mean colour."""
    from ..shading import attributes

    scene = setup.scene
    atlas, _ = attributes.scene_textures(scene)
    paths = np.flatnonzero(face_tex[picture.face] >= 0)
    if atlas is None or len(paths) == 0:
        return None
    faces = picture.face[paths]
    c = _corners(setup, workstation, atlas, faces, face_tex[faces])
    homography, q, qq, ok, on_screen = _homographies(c, workstation)
    lo_u, lo_v, cols, rows, step, ok = _crop_boxes(c, homography, ok)
    face_fit, face_err, ok = _face_fits(c, homography, q, qq, step, ok)
    affine = bool(np.array_equal(np.asarray(setup.viewing.clip_from_world)[3],
                                 [0.0, 0.0, 0.0, 1.0]))
    keep = np.flatnonzero(ok)
    whole = np.ones(len(paths), bool)
    level = np.ones(len(paths), np.int64)
    if not affine:
        # a perspective face is drawn as triangles (a fan of it), each split into level^2
        # whose affine maps, exact at their corners, err by the face's error / level^2
        with np.errstate(all="ignore"):
            need = np.ceil(np.sqrt(np.maximum(face_err, 0.0) / TOL.vector_texture_error))
        level = np.clip(np.nan_to_num(need, nan=MAX_SPLIT, posinf=MAX_SPLIT), 1,
                        MAX_SPLIT).astype(np.int64)
        whole = (np.diff(c.cs) == 3) & (level == 1)
    # the draws of whole faces: the face's crop, placed by its fit; then the triangles
    k = keep[whole[keep]]
    draws = [(k, lo_u[k], lo_v[k], cols[k], rows[k], step[k], face_fit[k], face_err[k],
              np.full((len(k), 3, 2), np.nan))]
    split = keep[~whole[keep]]
    if len(split):
        draws.append(_triangle_draws(c, homography, split, level, step))
    k, origin_u, origin_v, w_img, h_img, step_k, fit_of, worst, triangle = (
        np.concatenate(x) for x in zip(*draws))
    # faces whose texture coordinates meet in a line (or a point) show the texture along
    # that line: a strip image, placed by the map of the drawing to the line
    line = ~ok & on_screen & (np.linalg.norm(np.nan_to_num(qq), axis=(1, 2)) > 0)
    s_k, s_uv0, s_uvd, s_margin, s_span, s_rows, s_matrix, s_err = _strip_draws(
        c.u, c.v, c.cs, c.owner, c.device, c.clip[:, 3], np.flatnonzero(line), step)
    if len(k) + len(s_k) == 0:
        return None
    every = np.concatenate([k, s_k])
    # the paths by their area on the drawing, smallest first
    area = np.add.reduceat(np.abs(picture.ring_areas()), picture.path_start[:-1])
    order = np.lexsort((np.arange(len(every)), every, area[paths[every]]))
    size = np.concatenate([np.column_stack([w_img, h_img]),
                           np.column_stack([np.full(len(s_k), 3), s_rows])])[order]
    img_start = np.zeros(len(every) + 1, np.int64)
    np.cumsum(size[:, 0] * size[:, 1], out=img_start[1:])
    offset = np.empty(len(every), np.int64)
    offset[order] = img_start[:-1]
    texels = np.empty((int(img_start[-1]), 4), np.float32)
    _crops(atlas.texels, atlas.levels, atlas.table, c.tex[k], origin_u, origin_v,
           np.ascontiguousarray(step_k), w_img, h_img, offset[:len(k)], c.size0, texels)
    _strips(atlas.texels, atlas.levels, atlas.table, c.tex[s_k], s_uv0, s_uvd, s_margin,
            s_span, s_rows, offset[len(k):], c.size0, texels)
    repeat = size[:, 0] * size[:, 1]
    face_of = faces[every[order]]
    return TextureImages(
        path=paths[every[order]], size=size, start=img_start,
        rgba=_lit(scene, texels, np.repeat(light[0][face_of], repeat, axis=0),
                  np.repeat(light[1][face_of], repeat, axis=0)),
        matrix=np.concatenate([_placements(fit_of, origin_u, origin_v, step_k),
                               s_matrix])[order],
        triangle=np.concatenate([triangle, np.full((len(s_k), 3, 2), np.nan)])[order],
        clip_xy=dilated(picture.xy, picture.ring_start, SEAM_WIDTH / 2.0),
        worst=float(np.nan_to_num(np.concatenate([worst, s_err]),
                                  nan=np.inf).max(initial=0.0)))


def _corners(setup, workstation, atlas, faces, tex) -> _Corners:
    """The ``_Corners`` of scene faces ``faces`` whose textures are ``tex``."""
    from ..shading import attributes

    scene = setup.scene
    start, pv = scene.poly_start, scene.poly_vert
    n = (start[faces + 1] - start[faces]).astype(np.int64)
    cs = np.zeros(len(faces) + 1, np.int64)
    np.cumsum(n, out=cs[1:])
    owner = np.repeat(np.arange(len(faces)), n)
    vert = pv[np.repeat(start[faces], n) + np.arange(cs[-1]) - np.repeat(cs[:-1], n)]
    table = atlas.table
    size0 = atlas.levels[table[:, 0].astype(np.int64), 1:3].astype(np.float64)
    ct = tex[owner]
    uv = attributes.texture_coordinates(scene)
    c0 = 2 * table[ct, 15].astype(np.int64)
    s, t = uv[vert, c0], uv[vert, c0 + 1]
    m = table[ct, 4:10]
    u = (m[:, 0] * s + m[:, 1] * t + m[:, 2]) * size0[ct, 0]
    v = (1.0 - (m[:, 3] * s + m[:, 4] * t + m[:, 5])) * size0[ct, 1]
    p = np.asarray(scene.positions, np.float64)[vert]
    clip = np.column_stack([p, np.ones(len(p))]) @ np.asarray(setup.viewing.clip_from_world,
                                                               np.float64).T
    with np.errstate(all="ignore"):
        device = workstation.apply(clip[:, :2] / np.where(clip[:, 3:4] > 0, clip[:, 3:4],
                                                          1.0))
    return _Corners(cs, owner, u, v, clip, device, tex, size0)


def _homographies(c: _Corners, workstation):
    """Per face the homography H (u, v, 1) -> device pixels (homogeneous), fitted to its
    corners' clip coordinates about its first corner (so that the normal equations are well
    scaled); the fit's design (q, the corners' (u, v, 1) about that corner, and qq, its
    normal matrices); which faces have one (texture coordinates not in a line, every corner
    in front of the eye) and which are in front of the eye."""
    cs, owner = c.cs, c.owner
    u_ref, v_ref = c.u[cs[:-1]], c.v[cs[:-1]]
    q = np.column_stack([c.u - u_ref[owner], c.v - v_ref[owner], np.ones(len(c.u))])
    qq = np.add.reduceat(q[:, :, None] * q[:, None, :], cs[:-1])
    qx = np.add.reduceat(q[:, :, None] * c.clip[:, [0, 1, 3]][:, None, :], cs[:-1])
    on_screen = np.logical_and.reduceat(c.clip[:, 3] > 0, cs[:-1])
    with np.errstate(all="ignore"):
        ok = (np.linalg.cond(qq) < 1e12) & on_screen
    fit = np.zeros((len(cs) - 1, 3, 3))
    fit[ok] = np.transpose(np.linalg.solve(qq[ok], qx[ok]), (0, 2, 1))
    shift = np.zeros((len(cs) - 1, 3, 3))
    shift[:, 0, 0] = shift[:, 1, 1] = shift[:, 2, 2] = 1.0
    shift[:, 0, 2], shift[:, 1, 2] = -u_ref, -v_ref
    to_device = np.array([[workstation.scale_x, 0.0, workstation.offset_x],
                          [0.0, -workstation.scale_y, workstation.offset_y],
                          [0.0, 0.0, 1.0]])
    return to_device @ fit @ shift, q, qq, ok, on_screen


def _crop_boxes(c: _Corners, homography, ok):
    """Each face's crop: its box in texture space at steps (along u and along v) that keep
    about one image pixel per device pixel (or one per texel), two steps wider each way (a
    pixel or more on the drawing) for the clip paths' half seam: its corner (lo_u, lo_v),
    columns, rows and (F, 2) steps; and ``ok`` less the faces without one."""
    cs = c.cs
    lo_u = np.floor(np.minimum.reduceat(c.u, cs[:-1]))
    lo_v = np.floor(np.minimum.reduceat(c.v, cs[:-1]))
    hi_u = np.ceil(np.maximum.reduceat(c.u, cs[:-1]))
    hi_v = np.ceil(np.maximum.reduceat(c.v, cs[:-1]))
    centre = np.column_stack([(lo_u + hi_u) / 2, (lo_v + hi_v) / 2])
    with np.errstate(all="ignore"):
        texel_px = _texel_lengths(homography, centre)
        step = np.maximum(1.0, 1.0 / np.maximum(texel_px, 1e-12))
    step = np.maximum(step, np.ceil(np.column_stack([hi_u - lo_u, hi_v - lo_v]) / MAX_SIDE))
    step = np.where(np.isfinite(step), step, 1.0)
    lo_u, hi_u = lo_u - 2 * step[:, 0], hi_u + 2 * step[:, 0]
    lo_v, hi_v = lo_v - 2 * step[:, 1], hi_v + 2 * step[:, 1]
    cols = np.ceil((hi_u - lo_u) / step[:, 0]).astype(np.int64)
    rows = np.ceil((hi_v - lo_v) / step[:, 1]).astype(np.int64)
    ok = ok & (cols > 0) & (rows > 0) & np.isfinite(texel_px).all(axis=1)
    return lo_u, lo_v, cols, rows, step, ok


def _face_fits(c: _Corners, homography, q, qq, step, ok):
    """Each face's affine map of texture space to device pixels through its corners' true
    places (exact for a parallel view; in a perspective one exact at a triangle's corners),
    its error over the face, and ``ok`` less the faces whose map stretches an image pixel
    far past the face (their texture coordinates nearly meet in a line, or the face lies
    within a texel: a strip draws them)."""
    cs, owner = c.cs, c.owner
    with np.errstate(all="ignore"):
        corner_px = _apply(homography[owner], np.column_stack([c.u, c.v]))
        ok = ok & np.logical_and.reduceat(np.isfinite(corner_px).all(axis=1), cs[:-1])
        fit = np.zeros((len(cs) - 1, 2, 3))
        qd = np.add.reduceat(q[:, :, None] * np.nan_to_num(corner_px)[:, None, :], cs[:-1])
        fit[ok] = np.transpose(np.linalg.solve(qq[ok], qd[ok]), (0, 2, 1))
        fit[:, :, 2] -= fit[:, :, 0] * c.u[cs[:-1]][:, None] + \
            fit[:, :, 1] * c.v[cs[:-1]][:, None]
        err = _face_error(homography, fit, c.u, c.v, cs, owner)
        extent = np.hypot(np.maximum.reduceat(c.device[:, 0], cs[:-1])
                          - np.minimum.reduceat(c.device[:, 0], cs[:-1]),
                          np.maximum.reduceat(c.device[:, 1], cs[:-1])
                          - np.minimum.reduceat(c.device[:, 1], cs[:-1]))
        pixel = np.nan_to_num(fit[:, :, :2] * step[:, None, :], nan=np.inf, posinf=np.inf)
        pixel_long = np.linalg.norm(pixel, ord=2, axis=(1, 2))
    ok &= pixel_long <= np.minimum(MAX_STRETCH * (extent + 1.0), MAX_TEXEL)
    return fit, err, ok


def _triangle_draws(c: _Corners, homography, split, level, step):
    """The draws of perspective faces ``split`` cut into triangles (``_split``): per
    triangle its face, crop (corner, columns, rows, steps), affine map, error and own clip
    in its image's pixels (its corners moved out by half a seam on the drawing)."""
    t_path, t_u, t_v, t_fit, t_err = _split(homography, c.u, c.v, c.cs, split, level)
    s_k = step[t_path]
    s_u, s_v = s_k[:, 0], s_k[:, 1]
    t_lo_u = np.floor(t_u.min(axis=1)) - 2 * s_u
    t_lo_v = np.floor(t_v.min(axis=1)) - 2 * s_v
    t_cols = np.ceil((np.ceil(t_u.max(axis=1)) + 2 * s_u - t_lo_u) / s_u).astype(np.int64)
    t_rows = np.ceil((np.ceil(t_v.max(axis=1)) + 2 * s_v - t_lo_v) / s_v).astype(np.int64)
    t_px = np.einsum("kij,knj->kni", t_fit, np.stack([t_u, t_v, np.ones_like(t_u)], 2))
    # each turned to a positive area, which ``dilated`` moves out
    area = (t_px[:, 1, 0] - t_px[:, 0, 0]) * (t_px[:, 2, 1] - t_px[:, 0, 1]) - \
        (t_px[:, 2, 0] - t_px[:, 0, 0]) * (t_px[:, 1, 1] - t_px[:, 0, 1])
    t_px[area < 0] = t_px[area < 0][:, ::-1]
    grown = dilated(t_px.reshape(-1, 2), np.arange(0, 3 * len(t_path) + 1, 3),
                    SEAM_WIDTH / 2.0).reshape(-1, 3, 2)
    t_tri = _to_image(t_fit, t_lo_u, t_lo_v, s_k, grown)
    # a sliver of a sliver may still stretch a pixel past what files hold: not drawn (its
    # face's fill shows there)
    with np.errstate(all="ignore"):
        fine = np.linalg.norm(np.nan_to_num(t_fit[:, :, :2] * s_k[:, None, :], nan=np.inf),
                              ord=2, axis=(1, 2)) <= MAX_TEXEL
    return tuple(x[fine] for x in (t_path, t_lo_u, t_lo_v, t_cols, t_rows, s_k, t_fit,
                                   t_err, t_tri))


def _lit(scene, texels, scale, offset) -> np.ndarray:
    """(N, 4) uint8 opaque pixels: ``texels`` (in the scene's light) lit, ``scale`` times
    them plus ``offset``, encoded as the picture encodes them."""
    rgb = texels[:, :3] * scale + offset
    if scene.linear:
        from ..kernels.srgb import encode

        rgb = encode(np.clip(rgb, 0.0, 1.0))
    rgba = np.empty((len(texels), 4), np.uint8)
    rgba[:, :3] = np.clip(np.rint(rgb * 255.0), 0, 255)
    rgba[:, 3] = 255
    return rgba


def _strip_draws(u, v, cs, owner, device, w, faces, step):
    """The strip images of ``faces`` (indices into the paths), whose corners (u, v) in
    texture space (CSR ``cs``; ``owner`` the face of each corner) meet in a line: the
    texels along the segment between the two corners farthest apart, one image row per
    texel or per device pixel along it, three equal columns wide. The map of the drawing to
    the segment is affine (the least-squares fit of the corners' device points ``device``
    to their parameters t along it); in a perspective view its error is measured at the
    edges' midpoints, where the true parameter follows the corners' clip w. Returns each
    strip's face, segment start and direction (texel space), margin and span in t, rows,
    (K, 2, 3) map of image pixels to device pixels and error in pixels."""
    empty = np.zeros(0, np.int64)
    if len(faces) == 0:
        return (empty, np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0), np.zeros(0), empty,
                np.zeros((0, 2, 3)), np.zeros(0))
    n = (cs[faces + 1] - cs[faces]).astype(np.int64)
    fs = np.zeros(len(faces) + 1, np.int64)
    np.cumsum(n, out=fs[1:])
    who = np.repeat(np.arange(len(faces)), n)
    idx = np.repeat(cs[faces], n) + np.arange(fs[-1]) - np.repeat(fs[:-1], n)
    uv = np.column_stack([u[idx], v[idx]])
    p = device[idx]
    # the segment: the corner farthest from the first, and the corner farthest from it
    far = _argmax_by(np.hypot(*(uv - uv[fs[:-1]][who]).T), who, fs)
    end = _argmax_by(np.hypot(*(uv - uv[far][who]).T), who, fs)
    uv0, uvd = uv[far], uv[end] - uv[far]
    length = np.hypot(*uvd.T)
    point = length < 1.0                  # within a texel: one colour
    uvd[point] = 0.0
    t = np.where(point[who], 0.0, ((uv - uv0[who]) * uvd[who]).sum(axis=1)
                 / np.maximum(length[who], 1e-300) ** 2)
    # t(p) = g . p + g0, least squares over the corners; a point's "t" runs down the face
    t = np.where(point[who], (p[:, 1] - np.minimum.reduceat(p[:, 1], fs[:-1])[who]), t)
    q = np.column_stack([p - p[fs[:-1]][who], np.ones(len(p))])
    qq = np.add.reduceat(q[:, :, None] * q[:, None, :], fs[:-1])
    qt = np.add.reduceat(q * t[:, None], fs[:-1])
    with np.errstate(all="ignore"):
        good = np.linalg.cond(qq) < 1e12
    g = np.zeros((len(faces), 3))
    g[good] = np.linalg.solve(qq[good], qt[good][:, :, None])[:, :, 0]
    g[:, 2] -= (g[:, :2] * p[fs[:-1]]).sum(axis=1)
    grad = np.hypot(g[:, 0], g[:, 1])
    good &= grad > 0
    # the error of the affine t at the edges' device midpoints: there the true t is the
    # corners' t weighted by their clip w's counterparts (a perspective-correct midpoint)
    nxt = np.arange(1, len(p) + 1)
    nxt[fs[1:] - 1] = fs[:-1]
    wa, wb = w[idx], w[idx][nxt]
    true_t = t + wa / (wa + wb) * (t[nxt] - t)
    mid = (p + p[nxt]) / 2
    near_t = (g[who, :2] * mid).sum(axis=1) + g[who, 2]
    err_px = np.zeros(len(faces))
    with np.errstate(all="ignore"):
        np.maximum.at(err_px, who, np.abs(true_t - near_t) / grad[who])
    # the rows: over t in [-margin, 1 + margin] (two pixels past each end)
    with np.errstate(all="ignore"):
        device_len = 1.0 / grad                                  # pixels per unit t
        margin = 2.0 / np.maximum(device_len, 1e-300)
        t_hi = np.where(point, np.maximum.reduceat(t, fs[:-1]), 1.0)
        span = t_hi + 2 * margin
        texels_along = np.where(point, 1.0, length / np.maximum(step.min(axis=1)[faces], 1))
        rows = np.ceil(span * np.minimum(texels_along, device_len * span) /
                       np.maximum(span, 1e-300))
    rows = np.clip(np.nan_to_num(rows, nan=1.0, posinf=MAX_SIDE), 1, MAX_SIDE).astype(
        np.int64)
    good &= np.isfinite(err_px) & np.isfinite(span) & (span > 0)
    # across the line: i in [1, 2] over the face's extent across it, two pixels wider
    across = np.column_stack([-g[:, 1], g[:, 0]]) / np.where(grad > 0, grad, 1.0)[:, None]
    c = (p * across[who]).sum(axis=1)
    c0 = np.minimum.reduceat(c, fs[:-1]) - 2.0
    width = np.maximum.reduceat(c, fs[:-1]) + 2.0 - c0
    to_image = np.zeros((len(faces), 3, 3))
    to_image[:, 0, :2] = across / width[:, None]
    to_image[:, 0, 2] = 1.0 - c0 / width
    to_image[:, 1, :2] = g[:, :2] * (rows / span)[:, None]
    to_image[:, 1, 2] = (g[:, 2] + margin) * rows / span
    to_image[:, 2, 2] = 1.0
    with np.errstate(all="ignore"):
        good &= np.abs(np.linalg.det(to_image)) > 1e-12
    matrix = np.zeros((len(faces), 2, 3))
    matrix[good] = np.linalg.inv(to_image[good])[:, :2]
    keep = np.flatnonzero(good)
    return (faces[keep], uv0[keep], uvd[keep], margin[keep], span[keep], rows[keep],
            matrix[keep], err_px[keep])


def _argmax_by(values, group, group_start) -> np.ndarray:
    """The index of the largest of ``values`` in each group (CSR ``group_start``)."""
    order = np.lexsort((-values, group))
    return order[group_start[:-1]]


def dilated(xy: np.ndarray, ring_start: np.ndarray, d: float) -> np.ndarray:
    """(N, 2) the points of CSR rings moved ``d`` pixels out of the region they bound
    (outer rings have a positive signed area, holes a negative one, so one rule serves
    both): each point along its two edges' outward normals, their miter, at most ``MITER_LIMIT`` d."""
    n = len(xy)
    if n == 0:
        return xy.copy()
    idx = np.arange(n)
    size = np.diff(ring_start)
    first = np.repeat(ring_start[:-1], size)
    nxt = np.where(idx + 1 == np.repeat(ring_start[1:], size), first, idx + 1)
    prv = np.empty(n, np.int64)
    prv[nxt] = idx
    edge = xy[nxt] - xy
    length = np.hypot(*edge.T)
    with np.errstate(all="ignore"):
        normal = np.column_stack([edge[:, 1], -edge[:, 0]]) / length[:, None]
    normal[~(length > 0)] = 0.0
    a, b = normal[prv], normal
    a = np.where((np.abs(a).sum(axis=1) == 0)[:, None], b, a)
    b = np.where((np.abs(b).sum(axis=1) == 0)[:, None], a, b)
    # the miter (a + b) / (1 + a.b) moves both edges out by d; at a sharp corner it is long,
    # and is cut to MITER_LIMIT d (the corner's edges then move a little less there)
    miter = (a + b) / np.maximum(1.0 + (a * b).sum(axis=1), 1e-9)[:, None]
    length = np.hypot(*miter.T)
    miter *= (np.minimum(length, MITER_LIMIT) / np.maximum(length, 1e-12))[:, None]
    return xy + d * miter


def _texel_lengths(homography, uv) -> np.ndarray:
    """(K, 2) the device lengths of a texel's sides along u and along v at texture points
    ``uv``: where one is below a pixel, crops take one pixel per several texels along it."""
    d_u = _apply(homography, uv + [0.5, 0.0]) - _apply(homography, uv - [0.5, 0.0])
    d_v = _apply(homography, uv + [0.0, 0.5]) - _apply(homography, uv - [0.0, 0.5])
    return np.column_stack([np.hypot(*d_u.T), np.hypot(*d_v.T)])


def _apply(homography, uv) -> np.ndarray:
    """(K, 2) device points of (K, 2) texture points under (K, 3, 3) homographies."""
    h = np.einsum("kij,kj->ki", homography, np.column_stack([uv, np.ones(len(uv))]))
    return h[:, :2] / h[:, 2:3]


def _face_error(homography, fit, u, v, cs, owner) -> np.ndarray:
    """(F,) the largest distance between each face's affine map ``fit`` and its homography
    at its corners, its edges' midpoints and its centroid (in texture space u, v: CSR
    ``cs``)."""
    nxt = np.arange(1, len(u) + 1)
    nxt[cs[1:] - 1] = cs[:-1]
    n = np.diff(cs)
    centroid = np.column_stack([np.add.reduceat(u, cs[:-1]) / n,
                                np.add.reduceat(v, cs[:-1]) / n])
    worst = np.zeros(len(cs) - 1)
    for pts, who in ((np.column_stack([(u + u[nxt]) / 2, (v + v[nxt]) / 2]), owner),
                     (np.column_stack([u, v]), owner),
                     (centroid, np.arange(len(cs) - 1))):
        exact = _apply(homography[who], pts)
        near = np.einsum("kij,kj->ki", fit[who], np.column_stack([pts, np.ones(len(pts))]))
        gap = np.nan_to_num(np.hypot(*(exact - near).T), nan=np.inf)
        np.maximum.at(worst, who, gap)
    return worst


def _split(homography, u, v, cs, paths, level):
    """The triangles of faces ``paths`` (``_sub_triangles``) at ``level`` parts a side,
    more where a face's triangles still err by more than ``TOL.vector_texture_error`` (the
    error's square law is only near), up to ``MAX_SPLIT``: each triangle's path, corners
    (u, v), affine map and error."""
    level = level.copy()
    todo = paths
    parts = []
    for _ in range(4):
        t_path, t_u, t_v = _sub_triangles(u, v, cs, todo, level[todo])
        with np.errstate(all="ignore"):
            t_fit = _triangle_fit(homography[t_path], t_u, t_v)
            t_err = _triangle_error(homography[t_path], t_fit, t_u, t_v)
        worst = np.zeros(len(level))
        np.maximum.at(worst, t_path, t_err)
        again = todo[(worst[todo] > TOL.vector_texture_error) & (level[todo] < MAX_SPLIT)]
        done = ~np.isin(t_path, again)
        parts.append((t_path[done], t_u[done], t_v[done], t_fit[done], t_err[done]))
        if len(again) == 0:
            break
        with np.errstate(all="ignore"):
            grow = np.ceil(level[again] * np.sqrt(worst[again] / TOL.vector_texture_error))
        level[again] = np.clip(np.nan_to_num(grow, nan=MAX_SPLIT, posinf=MAX_SPLIT),
                               level[again] + 1, MAX_SPLIT).astype(np.int64)
        todo = again
    else:
        parts.append((t_path[~done], t_u[~done], t_v[~done], t_fit[~done], t_err[~done]))
    return tuple(np.concatenate(x) for x in zip(*parts))


def _sub_triangles(u, v, cs, paths, level):
    """The triangles a perspective face is drawn as: its fan from its first corner, each
    triangle cut into level^2 (every side into ``level`` parts). Returns (T,) the path of
    each and (T, 3) its corners' u and v."""
    n = np.diff(cs)[paths]
    fans = n - 2
    fan_path = np.repeat(paths, fans)
    j = np.arange(fans.sum()) - np.repeat(np.cumsum(fans) - fans, fans)
    a = cs[fan_path]
    corners = np.stack([a, a + 1 + j, a + 2 + j], axis=1)
    fan_level = level[np.repeat(np.arange(len(paths)), fans)]
    out_path, out_u, out_v = [], [], []
    for lv in np.unique(fan_level).tolist():
        sel = np.flatnonzero(fan_level == lv)
        bary = _subdivision(lv)                                   # (m, 3, 3) weights
        cu, cv = u[corners[sel]], v[corners[sel]]                  # (s, 3)
        out_u.append(np.einsum("mcw,sw->smc", bary, cu).reshape(-1, 3))
        out_v.append(np.einsum("mcw,sw->smc", bary, cv).reshape(-1, 3))
        out_path.append(np.repeat(fan_path[sel], len(bary)))
    return np.concatenate(out_path), np.concatenate(out_u), np.concatenate(out_v)


def _subdivision(level: int) -> np.ndarray:
    """(level^2, 3, 3) the barycentric weights of the corners of the triangles that cut a
    triangle's every side into ``level`` parts."""
    tris = []
    for i in range(level):
        for j in range(level - i):
            tris.append([(i, j), (i + 1, j), (i, j + 1)])
            if i + j < level - 1:
                tris.append([(i + 1, j), (i + 1, j + 1), (i, j + 1)])
    ij = np.asarray(tris, np.float64) / level                    # (m, 3, 2)
    return np.concatenate([1.0 - ij.sum(axis=2, keepdims=True), ij], axis=2)


def _triangle_fit(homography, t_u, t_v) -> np.ndarray:
    """(T, 2, 3) the affine maps of texture points to device pixels through the
    homographies' images of each triangle's three corners."""
    q = np.stack([t_u, t_v, np.ones_like(t_u)], axis=2)               # (T, 3, 3)
    h = np.einsum("kij,knj->kni", homography, q)
    dev = h[:, :, :2] / h[:, :, 2:3]
    return np.transpose(np.linalg.solve(q, dev), (0, 2, 1))


def _triangle_error(homography, fit, t_u, t_v) -> np.ndarray:
    """(T,) the largest distance between each triangle's affine map and its homography at
    its sides' midpoints and its centroid (the map is exact at its corners)."""
    pu = np.column_stack([(t_u + np.roll(t_u, -1, axis=1)) / 2, t_u.mean(axis=1)])
    pv = np.column_stack([(t_v + np.roll(t_v, -1, axis=1)) / 2, t_v.mean(axis=1)])
    q = np.stack([pu, pv, np.ones_like(pu)], axis=2)
    h = np.einsum("kij,knj->kni", homography, q)
    exact = h[:, :, :2] / h[:, :, 2:3]
    near = np.einsum("kij,knj->kni", fit, q)
    return np.nan_to_num(np.hypot(*(exact - near).transpose(2, 0, 1)).max(axis=1),
                         nan=np.inf)


def _to_image(fit, u0, v0, step, device) -> np.ndarray:
    """(T, 3, 2) device points (T, 3, 2) in the pixels of the images placed by ``fit``
    whose pixel (0, 0) starts at texture point (u0, v0) and spans ``step`` texels ((T, 2):
    along u, along v)."""
    a = fit[:, :, :2] * step[:, None, :]
    b = fit[:, :, 0] * u0[:, None] + fit[:, :, 1] * v0[:, None] + fit[:, :, 2]
    return np.einsum("kij,knj->kni", np.linalg.inv(a), device - b[:, None, :])


def _placements(fit, u0, v0, step) -> np.ndarray:
    """(K, 2, 3) the maps of image pixels to device pixels of images whose pixel (0, 0)
    starts at texture point (u0, v0) and spans ``step`` texels ((K, 2): along u, along v),
    placed by the affine maps
    ``fit`` of texture points to device pixels."""
    out = np.empty_like(fit)
    out[:, :, 0] = fit[:, :, 0] * step[:, 0:1]
    out[:, :, 1] = fit[:, :, 1] * step[:, 1:2]
    out[:, :, 2] = fit[:, :, 0] * u0[:, None] + fit[:, :, 1] * v0[:, None] + fit[:, :, 2]
    return out


@kernel
def _crops(texels, levels, table, tex, origin_u, origin_v, step, width, height, offset,
           size0, out):
    """out[offset[k]:offset[k] + width[k] height[k]] = image k's pixels, row by row:
    texture tex[k] sampled at the centres of a grid of step[k, 0] x step[k, 1] texels from
    (origin_u[k], origin_v[k]), filtered at the larger step."""
    acc = np.empty(5)
    for k in range(len(tex)):
        t = tex[k]
        w0 = size0[t, 0]
        h0 = size0[t, 1]
        rho = larger(step[k, 0], step[k, 1])
        for j in range(height[k]):
            v = origin_v[k] + (j + 0.5) * step[k, 1]
            for i in range(width[k]):
                u = origin_u[k] + (i + 0.5) * step[k, 0]
                sample_transformed(texels, levels, table, t, u / w0, 1.0 - v / h0, rho, acc)
                row = offset[k] + j * width[k] + i
                for c in range(4):
                    out[row, c] = acc[c]


@kernel
def _strips(texels, levels, table, tex, uv0, uvd, margin, span, rows, offset, size0, out):
    """out[offset[k]:offset[k] + 3 rows[k]] = strip k's pixels: row j is texture tex[k] at
    uv0[k] + t uvd[k] (texel space), t = (j + 0.5) span[k] / rows[k] - margin[k], three
    times."""
    acc = np.empty(5)
    for k in range(len(tex)):
        t = tex[k]
        w0 = size0[t, 0]
        h0 = size0[t, 1]
        length = math.sqrt(uvd[k, 0] ** 2 + uvd[k, 1] ** 2)
        rho = larger(1.0, length * span[k] / rows[k])
        for j in range(rows[k]):
            f = (j + 0.5) * span[k] / rows[k] - margin[k]
            u = uv0[k, 0] + f * uvd[k, 0]
            v = uv0[k, 1] + f * uvd[k, 1]
            sample_transformed(texels, levels, table, t, u / w0, 1.0 - v / h0, rho, acc)
            for i in range(3):
                for c in range(4):
                    out[offset[k] + 3 * j + i, c] = acc[c]

"""Texture mapping (§10.7.4, §10.7.6): texture coordinates, TextureTransform, mipmaps and
filtered sampling.

Texture coordinates (s, t) have their origin at the lower left of the image, as in VRML and
OBJ (images are stored top row first). A TextureTransform node stores the inverse of the map
the image undergoes (§10.7.6): its fields transform the texture coordinates, by VRML97's

    Tc' = -C x S x R x C x T x Tc        (the rightmost first: translate, move by the
                                          centre, rotate, scale, move back)

repeatS / repeatT wrap the coordinates (repeat) or clamp them to [0, 1] (the edge texels);
glTF's MIRRORED_REPEAT wraps them with every other repeat mirrored, which is a repeat of the
image beside its mirror image at half the frequency (``mirrored``: the atlas packs that, so
the samplers only repeat). Samples are bilinear;
where the texture is minified the mipmap level is chosen from the derivatives of (s, t)
across the pixel and two levels are blended (trilinear), so that a distant checkerboard turns
grey instead of shimmering. A glTF sampler may ask for other filters: nearest texels where the
texture is magnified, and nearest or linear texels within a level, no mipmaps or the nearest
level where it is minified (``scene.MIN_FILTERS``).

A texture of a scene in linear light (glTF) is sRGB-decoded when it is packed, before its
mipmaps are made, so that it is filtered and lit in linear light; its alpha stays as it is.
"""
from __future__ import annotations

import math

import numpy as np

from ..kernels.scalars import larger, smaller
from ..runtime.blocks import over_items
from ..runtime.jit import items_kernel
from ..model.scene import MAG_FILTERS, MIN_FILTERS
from ..kernels.srgb import decode as srgb_decode

#: columns of the texture table: first level row, number of levels, repeat s, repeat t,
#: the six coefficients of the affine map of (s, t): s' = m0 s + m1 t + m2, t' = m3 s + ...,
#: mirror s, mirror t (the image is packed beside its mirror image: ``mirrored``), the
#: magnification filter (``NEAREST`` or ``LINEAR``), the texel filter
#: and the mipmap filter of minification (``NEAREST``, ``LINEAR``; mipmaps also ``NO_MIPMAP``)
#: and the texture coordinate set the texture reads
TEXTURE_COLUMNS = ("level", "levels", "repeat_s", "repeat_t", "m0", "m1", "m2", "m3", "m4",
                   "m5", "mirror_s", "mirror_t", "mag", "min", "mip", "uv_set")
NO_MIPMAP, NEAREST, LINEAR = -1, 0, 1
_FILTER_CODES = {None: NO_MIPMAP, "nearest": NEAREST, "linear": LINEAR}


def transform_matrix(transform) -> np.ndarray:
    """(2, 3) affine map of texture coordinates of a TextureTransform (VRML97's equation),
    the identity for None; a ``matrix`` given on the transform is taken as it is."""
    if transform is None:
        return np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    explicit = getattr(transform, "matrix", None)
    if explicit is not None:
        return np.asarray(explicit, np.float64).reshape(2, 3)

    def h(m):
        out = np.eye(3)
        out[:2] = m
        return out

    cs, ct = transform.center
    ts, tt = transform.translation
    ss, st = transform.scale
    a = transform.rotation
    ca, sa = math.cos(a), math.sin(a)
    minus_c = h([[1, 0, -cs], [0, 1, -ct]])
    scale = h([[ss, 0, 0], [0, st, 0]])
    rotate = h([[ca, -sa, 0], [sa, ca, 0]])
    plus_c = h([[1, 0, cs], [0, 1, ct]])
    translate = h([[1, 0, ts], [0, 1, tt]])
    return (minus_c @ scale @ rotate @ plus_c @ translate)[:2]


def default_mapping(points: np.ndarray) -> np.ndarray:
    """(n, 2) VRML97's default texture coordinates of an IndexedFaceSet (§10.7.6): s along
    the longest side of the bounding box, from 0 to 1; t along the second longest, from 0 to
    its length over the longest (the image keeps its proportions); ties go to x, y, z in
    that order."""
    p = np.asarray(points, np.float64)
    lo, hi = p.min(axis=0), p.max(axis=0)
    size = hi - lo
    order = sorted(range(3), key=lambda k: (-size[k], k))
    s_axis, t_axis = order[0], order[1]
    span = size[s_axis] if size[s_axis] > 0 else 1.0
    return np.column_stack([(p[:, s_axis] - lo[s_axis]) / span,
                            (p[:, t_axis] - lo[t_axis]) / span])


#: linear light of each 8-bit sRGB level
_DECODE8 = srgb_decode(np.arange(256) / 255.0).astype(np.float32)


def mip_levels(image: np.ndarray, linear: bool = False) -> list:
    """The mipmap pyramid of an (h, w, 4) uint8 image: float32 levels in 0..1, each the 2 x 2
    box average of the one before, down to 1 x 1; with ``linear`` the colours are
    sRGB-decoded first (the alpha is not)."""
    if linear:
        level = np.empty(image.shape, np.float32)
        level[..., :3] = _DECODE8[image[..., :3]]
        level[..., 3] = image[..., 3] / np.float32(255.0)
    else:
        level = np.ascontiguousarray(image, np.float32) / 255.0
    out = [level]
    while level.shape[0] > 1 or level.shape[1] > 1:
        h, w = level.shape[:2]
        # an odd row or column is folded into its neighbour, so every texel counts
        if h > 1 and h % 2:
            level = np.concatenate([level[:-2], level[-2:].mean(axis=0, keepdims=True)])
        if w > 1 and w % 2:
            level = np.concatenate([level[:, :-2], level[:, -2:].mean(axis=1, keepdims=True)],
                                   axis=1)
        h, w = level.shape[:2]
        level = level.reshape(max(h // 2, 1), 2 if h > 1 else 1,
                              max(w // 2, 1), 2 if w > 1 else 1, 4).mean(axis=(1, 3))
        out.append(np.ascontiguousarray(level, np.float32))
    return out


def mirrored(image: np.ndarray, s: bool, t: bool) -> np.ndarray:
    """The image beside its mirror image along s (columns) and/or t (rows; t runs up, so
    the image stays at the bottom): repeated, it is the image under MIRRORED_REPEAT, so the
    samplers need only repeat."""
    if s:
        image = np.concatenate([image, image[:, ::-1]], axis=1)
    if t:
        image = np.concatenate([image[::-1], image], axis=0)
    return image


class Atlas:
    """Every texture of a scene, packed for the kernels.

    texels : (N, 4) float32 RGBA of every level of every image; levels : (L, 3) int64
    offset, width, height of each level; table : (T, 16) float64 per texture, columns
    ``TEXTURE_COLUMNS``; has_alpha : (T,) bool, the texture is not opaque everywhere.
    Textures that share an image (the same array: one glTF image under several samplers,
    sets or transforms) share its levels. ``linear``: the images are sRGB-decoded.
    """

    def __init__(self, textures, linear: bool = False):
        texels, levels, table, alpha = [], [], [], []
        offset = 0
        packed: dict = {}
        for tex in textures:
            ms, mt = bool(tex.repeat_s and tex.mirror_s), bool(tex.repeat_t and tex.mirror_t)
            key = (id(tex.image), ms, mt)
            if key not in packed:
                pyramid = mip_levels(mirrored(tex.image, ms, mt), linear)
                first = len(levels)
                for lv in pyramid:
                    levels.append((offset, lv.shape[1], lv.shape[0]))
                    texels.append(lv.reshape(-1, 4))
                    offset += lv.shape[0] * lv.shape[1]
                packed[key] = (first, len(pyramid), bool((tex.image[..., 3] < 255).any()))
            first, n_levels, clear = packed[key]
            m = transform_matrix(tex.transform)
            # a mirrored axis is a repeat of the image and its mirror image: half a period
            m[0] *= 0.5 if ms else 1.0
            m[1] *= 0.5 if mt else 1.0
            texel_filter, mip_filter = MIN_FILTERS.get(tex.min_filter, ("linear", "linear"))
            table.append([first, n_levels, float(tex.repeat_s), float(tex.repeat_t),
                          *m[0], *m[1], float(ms), float(mt),
                          _FILTER_CODES[tex.mag_filter if tex.mag_filter in MAG_FILTERS
                                        else "linear"],
                          _FILTER_CODES[texel_filter], _FILTER_CODES[mip_filter],
                          float(tex.uv_set)])
            alpha.append(clear)
        self.texels = np.concatenate(texels) if texels else np.zeros((1, 4), np.float32)
        self.levels = np.asarray(levels, np.int64).reshape(-1, 3)
        self.table = np.asarray(table, np.float64).reshape(-1, len(TEXTURE_COLUMNS))
        self.has_alpha = np.asarray(alpha, np.bool_)

    def __len__(self) -> int:
        return len(self.table)


@items_kernel
def _texel(texels, levels, lv, i, j, rs, rt, out):
    """Add texel (column i, row j, from the top) of level lv to out with weight out[4]."""
    w = levels[lv, 1]
    h = levels[lv, 2]
    if rs:
        i = i % w
    else:
        i = smaller(larger(i, 0), w - 1)
    if rt:
        j = j % h
    else:
        j = smaller(larger(j, 0), h - 1)
    k = levels[lv, 0] + j * w + i
    for c in range(4):
        out[c] += out[4] * texels[k, c]


@items_kernel
def _bilinear(texels, levels, lv, s, t, rs, rt, weight, acc):
    w = levels[lv, 1]
    h = levels[lv, 2]
    x = s * w - 0.5
    y = (1.0 - t) * h - 0.5
    x0 = math.floor(x)
    y0 = math.floor(y)
    fx = x - x0
    fy = y - y0
    i0 = int(x0)
    j0 = int(y0)
    acc[4] = weight * (1.0 - fx) * (1.0 - fy)
    _texel(texels, levels, lv, i0, j0, rs, rt, acc)
    acc[4] = weight * fx * (1.0 - fy)
    _texel(texels, levels, lv, i0 + 1, j0, rs, rt, acc)
    acc[4] = weight * (1.0 - fx) * fy
    _texel(texels, levels, lv, i0, j0 + 1, rs, rt, acc)
    acc[4] = weight * fx * fy
    _texel(texels, levels, lv, i0 + 1, j0 + 1, rs, rt, acc)


@items_kernel
def _nearest(texels, levels, lv, s, t, rs, rt, weight, acc):
    """Add level lv's texel nearest to (s, t) to acc with ``weight``."""
    w = levels[lv, 1]
    h = levels[lv, 2]
    acc[4] = weight
    _texel(texels, levels, lv, int(math.floor(s * w)), int(math.floor((1.0 - t) * h)),
           rs, rt, acc)


@items_kernel
def sample(texels, levels, table, tex, s, t, dsdx, dtdx, dsdy, dtdy, acc):
    """acc[0:4] = the filtered RGBA of texture ``tex`` at (s, t), with the derivatives of
    (s, t) along the pixel's x and y (before the texture transform) choosing the level."""
    m0, m1 = table[tex, 4], table[tex, 5]
    m3, m4 = table[tex, 7], table[tex, 8]
    ss = m0 * s + m1 * t + table[tex, 6]
    tt = m3 * s + m4 * t + table[tex, 9]
    first = int(table[tex, 0])
    w0 = levels[first, 1]
    h0 = levels[first, 2]
    ax = (m0 * dsdx + m1 * dtdx) * w0
    ay = (m3 * dsdx + m4 * dtdx) * h0
    bx = (m0 * dsdy + m1 * dtdy) * w0
    by = (m3 * dsdy + m4 * dtdy) * h0
    rho = larger(math.sqrt(ax * ax + ay * ay), math.sqrt(bx * bx + by * by))
    sample_transformed(texels, levels, table, tex, ss, tt, rho, acc)


@items_kernel
def sample_transformed(texels, levels, table, tex, ss, tt, rho, acc):
    """acc[0:4] = the filtered RGBA of texture ``tex`` at (ss, tt), coordinates after its
    transform, where a sample spans ``rho`` texels of its first level (choosing the
    mipmap level: magnified up to 1)."""
    rs = table[tex, 2] != 0.0
    rt = table[tex, 3] != 0.0
    if not rs:
        ss = smaller(larger(ss, 0.0), 1.0)
    else:
        ss = ss - math.floor(ss)
    if not rt:
        tt = smaller(larger(tt, 0.0), 1.0)
    else:
        tt = tt - math.floor(tt)
    first = int(table[tex, 0])
    n_levels = int(table[tex, 1])
    for c in range(5):
        acc[c] = 0.0
    # the filters VRML's textures always have (bilinear, trilinear) call _bilinear directly
    if not rho > 1.0:
        if table[tex, 12] != 0.0:
            _bilinear(texels, levels, first, ss, tt, rs, rt, 1.0, acc)
        else:
            _nearest(texels, levels, first, ss, tt, rs, rt, 1.0, acc)
        return
    linear = table[tex, 13] != 0.0
    mip = table[tex, 14]
    if n_levels == 1 or mip < 0.0:
        l0, frac = 0, 0.0
    else:
        lod = smaller(math.log2(rho), n_levels - 1.0)
        if mip == 0.0:
            # the nearest level (OpenGL: the one of lod rounded half down)
            l0, frac = int(math.ceil(lod - 0.5)), 0.0
        else:
            l0 = int(math.floor(lod))
            frac = lod - l0
    if linear:
        _bilinear(texels, levels, first + l0, ss, tt, rs, rt, 1.0 - frac, acc)
    else:
        _nearest(texels, levels, first + l0, ss, tt, rs, rt, 1.0 - frac, acc)
    if frac > 0.0 and l0 + 1 < n_levels:
        if linear:
            _bilinear(texels, levels, first + l0 + 1, ss, tt, rs, rt, frac, acc)
        else:
            _nearest(texels, levels, first + l0 + 1, ss, tt, rs, rt, frac, acc)


@items_kernel
def _sample_many(texels, levels, table, tex, st, out, acc, lo, hi):
    """Points lo..hi-1 (a block of ``over_items``; ``acc`` its working memory of 5)."""
    for k in range(lo, hi):
        sample(texels, levels, table, tex, st[k, 0], st[k, 1], 0.0, 0.0, 0.0, 0.0, acc)
        for c in range(4):
            out[k, c] = acc[c]


def sample_points(atlas: Atlas, tex: int, st: np.ndarray) -> np.ndarray:
    """(n, 4) bilinear RGBA of texture ``tex`` at (n, 2) texture coordinates (level 0)."""
    st = np.ascontiguousarray(st, np.float64).reshape(-1, 2)
    out = np.empty((len(st), 4))
    over_items(_sample_many, len(st), atlas.texels, atlas.levels, atlas.table, int(tex), st,
               out, scratch=lambda: (np.empty(5),))
    return out


@items_kernel
def _face_means(texels, levels, table, face_tex, uv, start, vert, out, acc, lo, hi):
    """out[f] = texture face_tex[f]'s mean over face f of lo..hi-1 (``face_means``; a block
    of ``over_items``, ``acc`` its working memory of 5); untouched where face_tex[f] < 0."""
    for f in range(lo, hi):
        tex = face_tex[f]
        if tex < 0:
            continue
        c0 = 2 * int(table[tex, 15])
        s0 = t0 = 1e300
        s1 = t1 = -1e300
        ss = tt = 0.0
        for k in range(start[f], start[f + 1]):
            s, t = uv[vert[k], c0], uv[vert[k], c0 + 1]
            ss += s
            tt += t
            s0, s1 = smaller(s0, s), larger(s1, s)
            t0, t1 = smaller(t0, t), larger(t1, t)
        n = start[f + 1] - start[f]
        sample(texels, levels, table, tex, ss / n, tt / n, s1 - s0, 0.0, 0.0, t1 - t0, acc)
        for c in range(4):
            out[f, c] = acc[c]


def face_means(atlas: Atlas, face_tex: np.ndarray, uv: np.ndarray, start: np.ndarray,
               vert: np.ndarray) -> np.ndarray:
    """(F, 4) RGBA of texture ``face_tex[f]`` (-1: none, a row of ones) averaged over each
    face: sampled at the centre of its texture coordinates from the mipmap level whose
    texels are as large as their extent, the colour one fill gives a textured face."""
    out = np.ones((len(start) - 1, 4))
    over_items(_face_means, len(start) - 1, atlas.texels, atlas.levels, atlas.table,
               np.ascontiguousarray(face_tex, np.int64), np.ascontiguousarray(uv, np.float64),
               np.ascontiguousarray(start, np.int64), np.ascontiguousarray(vert, np.int64),
               out, scratch=lambda: (np.empty(5),))
    return out

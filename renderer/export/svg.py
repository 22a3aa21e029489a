"""SVG: the vector picture as filled paths (SPEC §7).

The root's ``width`` and ``height`` are ``--size`` in pixels; its ``viewBox`` counts tenths
of a pixel, so that every coordinate is a short integer (``paths.fixed``). Each ring is
``M x y l dx dy ... z`` (relative steps are shorter) and each path of the picture is one
``<path>`` filled with the non-zero rule: the merged visible fragments of one face, or a
painter's polygon (back to front). Outlines are the stroke
of a group around all paths (round joins, as Flash draws them); without outlines, opaque
paths are stroked thinly in their own colour (``paths.SEAM_WIDTH``) so that no
background shows between adjacent ones. The background, unless
transparent, is a rectangle under everything. Nothing depends on the time or the machine:
the same picture gives the same bytes.
"""
from __future__ import annotations

import base64

import numpy as np

from ..runtime.jit import inline_kernel, kernel
from .paths import fixed, hex_colour, opacity, path_rings, seam_width
from .png import png_bytes

#: viewBox units per pixel
PER_PIXEL = 10
#: zlib's level for the texture images a drawing embeds (opaque RGB): its default, as a
#: drawing is written once and kept, where a frame's PNG takes the fastest
IMAGE_ZLIB_LEVEL = 6


def write(products, options, exporter) -> bytes:
    """The registry's entry point: the one picture of ``products`` as SVG."""
    (picture,) = products
    return encode(picture)


def encode(picture) -> bytes:
    """The bytes of an SVG document drawing ``picture`` (a vector.VectorPicture)."""
    w, h = picture.width, picture.height
    xlink = ' xmlns:xlink="http://www.w3.org/1999/xlink"' if picture.textures else ""
    out = ['<?xml version="1.0" encoding="UTF-8"?>\n',
           f'<svg xmlns="http://www.w3.org/2000/svg"{xlink} width="{w}" height="{h}" '
           f'viewBox="0 0 {w * PER_PIXEL} {h * PER_PIXEL}">\n']
    bg = picture.background
    if bg[3] > 0:
        level = np.clip(np.rint(np.asarray(bg) * 255), 0, 255).astype(int)
        alpha = f' fill-opacity="{opacity(level[3])}"' if level[3] < 255 else ""
        out.append(f'<rect width="100%" height="100%" fill="{hex_colour(level)}"{alpha}/>\n')
    if picture.stroke is not None:
        level = np.clip(np.rint(np.asarray(picture.stroke) * 255), 0, 255).astype(int)
        alpha = f' stroke-opacity="{opacity(level[3])}"' if level[3] < 255 else ""
        width = f"{picture.stroke_width * PER_PIXEL:.2f}".rstrip("0").rstrip(".")
        out.append(f'<g stroke="{hex_colour(level)}"{alpha} stroke-width="{width}" '
                   'stroke-linejoin="round" stroke-linecap="round">\n')
    elif seam_width(picture):
        width = f"{seam_width(picture) * PER_PIXEL:.2f}".rstrip("0").rstrip(".")
        out.append(f'<g stroke-width="{width}" stroke-linejoin="round">\n')
    else:
        out.append("<g>\n")
    out.append(_paths(picture))
    out.append("</g>\n")
    if picture.textures:
        out.append(_texture_images(picture))
    out += [_lines(line_set) for line_set in picture.lines if line_set.n_lines]
    out.append("</svg>\n")
    return b"".join(o if isinstance(o, bytes) else o.encode("ascii") for o in out)


def _paths(picture) -> bytes:
    """Every ``<path>`` element: one per path of the picture, its rings as path data."""
    ints = fixed(picture.xy, PER_PIXEL)
    rs = picture.ring_start
    step = np.empty_like(ints)
    step[1:] = ints[1:] - ints[:-1]
    step[rs[:-1]] = ints[rs[:-1]]
    return _path_text(np.ascontiguousarray(picture.rgba8(), np.int64),
                      seam_width(picture) is not None, _OPACITY, _OPACITY_START, step,
                      np.ascontiguousarray(rs, np.int64),
                      np.ascontiguousarray(picture.path_start, np.int64)).tobytes()


def _texture_images(picture) -> bytes:
    """The textured paths' images (``textures.TextureImages``): each textured path's shape
    as a ``<clipPath>``, then per path a group clipped to it holding its images, each a PNG
    placed by its affine map (clipped to its own triangle where it has one). They come
    after the fills, which stay under them as their seams' closure."""
    layer = picture.textures
    paths, first = layer.runs()
    last = np.append(first[1:], len(layer))
    shapes = _subpicture_paths(picture, paths, layer.clip_xy)
    out = [b"<defs>\n"]
    for p, shape in zip(paths.tolist(), shapes):
        out.append(f'<clipPath id="c{p}">'.encode("ascii") + shape + b"</clipPath>\n")
    # an image's own triangle, in its pixels (the image's transform places it)
    own = np.flatnonzero(np.isfinite(layer.triangle[:, 0, 0]))
    for k in own.tolist():
        (ax, ay), (bx, by), (cx, cy) = (_number3(c) for c in layer.triangle[k])
        out.append(f'<clipPath id="s{k}"><path d="M{ax} {ay}L{bx} {by}L{cx} {cy}z"/>'
                   '</clipPath>\n'.encode("ascii"))
    out.append(b"</defs>\n")
    for i, p in enumerate(paths.tolist()):
        out.append(f'<g clip-path="url(#c{p})">'.encode("ascii"))
        for k in range(first[i], last[i]):
            w, h = (int(v) for v in layer.size[k])
            m = layer.matrix[k] * PER_PIXEL
            nums = " ".join([_number6(m[0, 0]), _number6(m[1, 0]), _number6(m[0, 1]),
                             _number6(m[1, 1]), _number(m[0, 2]), _number(m[1, 2])])
            clip = (f' clip-path="url(#s{k})"' if np.isfinite(layer.triangle[k, 0, 0])
                    else "")
            out.append(f'<image width="{w}" height="{h}" preserveAspectRatio="none" '
                       f'transform="matrix({nums})"{clip} xlink:href="data:image/png;base64,'
                       .encode("ascii") + base64.b64encode(
                           png_bytes(layer.image(k)[..., :3], level=IMAGE_ZLIB_LEVEL))
                       + b'"/>')
        out.append(b"</g>\n")
    return b"".join(out)


def _number3(point) -> tuple:
    """A point of an image's own clip, in its pixels, to a thousandth."""
    return tuple(f"{c:.3f}".rstrip("0").rstrip(".") for c in point)


def _number6(value: float) -> str:
    """A coefficient of an image's map, to a millionth."""
    text = f"{value:.6f}".rstrip("0").rstrip(".")
    return "0" if text in ("", "-0") else text


def _subpicture_paths(picture, paths, xy) -> list:
    """The ``<path>`` elements (without their newlines) of the picture's paths ``paths``,
    their points ``xy`` (the picture's, or moved)."""
    points, ring_start, n_rings = path_rings(picture, paths)
    sub = fixed(xy, PER_PIXEL)[points]
    path_start = np.zeros(len(paths) + 1, np.int64)
    np.cumsum(n_rings, out=path_start[1:])
    step = np.empty_like(sub)
    step[1:] = sub[1:] - sub[:-1]
    step[ring_start[:-1]] = sub[ring_start[:-1]]
    black = np.zeros((len(paths), 4), np.int64)
    black[:, 3] = 255
    text = _path_text(black, False, _OPACITY, _OPACITY_START, step, ring_start,
                      path_start).tobytes()
    return text.split(b"\n")[:-1]


#: ``opacity(level)`` of every 8-bit level, as ASCII: level a is
#: _OPACITY[_OPACITY_START[a]:_OPACITY_START[a + 1]]
_OPACITY = np.frombuffer("".join(opacity(a) for a in range(256)).encode("ascii"), np.uint8)
_OPACITY_START = np.cumsum([0] + [len(opacity(a)) for a in range(256)]).astype(np.int64)
_FILL = np.frombuffer(b'<path fill="#', np.uint8)
_FILL_OPACITY = np.frombuffer(b'" fill-opacity="', np.uint8)
_STROKE = np.frombuffer(b'" stroke="#', np.uint8)
_DATA = np.frombuffer(b'" d="', np.uint8)
_HEX_DIGITS = np.frombuffer(b"0123456789abcdef", np.uint8)


@inline_kernel
def _put(out, n, text):
    for k in range(text.shape[0]):
        out[n + k] = text[k]
    return n + text.shape[0]


@inline_kernel
def _put_hex(out, n, rgba8):
    """'rrggbb' of the first three 8-bit levels of ``rgba8``."""
    for c in range(3):
        out[n] = _HEX_DIGITS[rgba8[c] >> 4]
        out[n + 1] = _HEX_DIGITS[rgba8[c] & 15]
        n += 2
    return n


@inline_kernel
def _put_pair(out, n, x, y):
    """``x y``: two integers and the space between them."""
    n = _put_int(out, n, x)
    out[n] = 32
    return _put_int(out, n + 1, y)


@inline_kernel
def _put_int(out, n, value):
    """The decimal digits of ``value`` at out[n:]. Returns the new length."""
    if value < 0:
        out[n] = 45  # '-'
        n += 1
        value = -value
    digits = 1
    rest = value // 10
    while rest > 0:
        digits += 1
        rest //= 10
    for k in range(digits - 1, -1, -1):
        out[n + k] = 48 + value % 10
        value //= 10
    return n + digits


@kernel
def _path_text(rgba8, seams, opacities, opacity_start, step, ring_start, path_start):
    """(B,) uint8 ASCII text of every path element: ``<path fill="#rrggbb"``, its
    ``fill-opacity`` when translucent, else a stroke in its colour when ``seams``, then the
    data: each ring as ``M x y l dx dy ... z`` from the (N, 2) int64 steps (absolute at a
    ring's first point), then ``"/>`` and a newline."""
    # a number is at most 20 characters and its separator 1; an opening under 64
    out = np.empty(21 * 2 * step.shape[0] + 4 * ring_start.shape[0]
                   + 68 * path_start.shape[0], np.uint8)
    n = 0
    for p in range(path_start.shape[0] - 1):
        n = _put(out, n, _FILL)
        n = _put_hex(out, n, rgba8[p])
        a8 = rgba8[p, 3]
        if a8 < 255:
            n = _put(out, n, _FILL_OPACITY)
            n = _put(out, n, opacities[opacity_start[a8]:opacity_start[a8 + 1]])
        elif seams:
            n = _put(out, n, _STROKE)
            n = _put_hex(out, n, rgba8[p])
        n = _put(out, n, _DATA)
        for r in range(path_start[p], path_start[p + 1]):
            a, b = ring_start[r], ring_start[r + 1]
            out[n] = 77  # 'M'
            n += 1
            for v in range(a, b):
                if v == a + 1:
                    out[n] = 108  # 'l'
                    n += 1
                elif v > a:
                    out[n] = 32
                    n += 1
                n = _put_pair(out, n, step[v, 0], step[v, 1])
            if b - a == 1:
                out[n] = 108
                n += 1
            out[n] = 122  # 'z'
            n += 1
        for c in (34, 47, 62, 10):  # '"/>' and a newline
            out[n] = c
            n += 1
    return out[:n]


def _number(value: float) -> str:
    return f"{value:.2f}".rstrip("0").rstrip(".")


def _lines(line_set) -> bytes:
    """One unfilled ``<path>`` of a ``lines.LineSet``: its style, then its polylines."""
    level = np.clip(np.rint(np.asarray(line_set.rgba) * 255), 0, 255).astype(int)
    alpha = f' stroke-opacity="{opacity(level[3])}"' if level[3] < 255 else ""
    dash = (f' stroke-dasharray="{_number(line_set.dash[0] * PER_PIXEL)} '
            f'{_number(line_set.dash[1] * PER_PIXEL)}"' if line_set.dash else "")
    head = (f'<path fill="none" stroke="{hex_colour(level)}"{alpha} stroke-width='
            f'"{_number(line_set.width * PER_PIXEL)}" stroke-linejoin="round" '
            f'stroke-linecap="round"{dash} d="').encode("ascii")
    ints = fixed(line_set.xy, PER_PIXEL)
    st = line_set.start
    step = np.empty_like(ints)
    step[1:] = ints[1:] - ints[:-1]
    step[st[:-1]] = ints[st[:-1]]
    return head + _polyline_text(step, np.ascontiguousarray(st, np.int64)).tobytes() \
        + b'"/>\n'


@kernel
def _polyline_text(step, start):
    """(B,) uint8 ASCII path data of polylines: each ``M x y l dx dy ...`` from the (N, 2)
    int64 steps (absolute at a polyline's first point); steps of zero are left out."""
    out = np.empty(21 * 2 * step.shape[0] + 4 * start.shape[0] + 8, np.uint8)
    n = 0
    for k in range(start.shape[0] - 1):
        a, b = start[k], start[k + 1]
        if k > 0:
            out[n] = 32
            n += 1
        out[n] = 77  # 'M'
        n += 1
        n = _put_int(out, n, step[a, 0])
        out[n] = 32
        n += 1
        n = _put_int(out, n, step[a, 1])
        out[n] = 108  # 'l'
        n += 1
        wrote = False
        for v in range(a + 1, b):
            if step[v, 0] == 0 and step[v, 1] == 0:
                continue
            if wrote:
                out[n] = 32
                n += 1
            n = _put_pair(out, n, step[v, 0], step[v, 1])
            wrote = True
        if not wrote:
            # a line shorter than the grid: a dot, which the round cap draws
            out[n] = 48
            out[n + 1] = 32
            out[n + 2] = 48
            n += 3
    return out[:n]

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

import numpy as np

from .paths import fixed, hex_colour, hex_colours, opacity, seam_width

#: viewBox units per pixel
PER_PIXEL = 10


def write(products, options, exporter) -> bytes:
    """The registry's entry point: the one picture of ``products`` as SVG."""
    (picture,) = products
    return encode(picture)


def encode(picture) -> bytes:
    """The bytes of an SVG document drawing ``picture`` (a vector.VectorPicture)."""
    w, h = picture.width, picture.height
    out = ['<?xml version="1.0" encoding="UTF-8"?>\n',
           f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" '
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
    seams = seam_width(picture) is not None
    ring_text = _ring_texts(picture)
    ps = picture.path_start
    rgba8 = picture.rgba8()
    for p, (colour, a) in enumerate(zip(hex_colours(rgba8), rgba8[:, 3].tolist())):
        d = "".join(ring_text[ps[p]:ps[p + 1]])
        alpha = f' fill-opacity="{opacity(a)}"' if a < 255 else (
            f' stroke="{colour}"' if seams else "")
        out.append(f'<path fill="{colour}"{alpha} d="{d}"/>\n')
    out.append("</g>\n</svg>\n")
    return "".join(out).encode("ascii")


def _ring_texts(picture) -> list:
    """Path data of every ring: an absolute move to its first point, relative steps."""
    ints = fixed(picture.xy, PER_PIXEL)
    rs = picture.ring_start
    step = np.empty_like(ints)
    step[1:] = ints[1:] - ints[:-1]
    step[rs[:-1]] = ints[rs[:-1]]
    points = [f"{x} {y}" for x, y in zip(step[:, 0].tolist(), step[:, 1].tolist())]
    return [f"M{points[a]}l{' '.join(points[a + 1:b])}z"
            for a, b in zip(rs[:-1].tolist(), rs[1:].tolist())]

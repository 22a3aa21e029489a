"""PDF: the vector picture as a one-page document, for figures in documents (LaTeX).

A small writer of PDF 1.4 (ISO 32000-1 subset): catalog, one page whose MediaBox is the
picture's size with one point per pixel, one content stream (Flate-compressed), and an
ExtGState per fill or stroke opacity that is not 1. The content maps device pixels to the
page once (``0.1 0 0 -0.1 0 H cm``: tenths of a pixel, y down) so that every coordinate is
an integer, then fills each path with the non-zero rule (``f``) or fills and strokes it
(``B``, round joins); opaque paths without outlines get a thin stroke in their
own colour (``paths.SEAM_WIDTH``), so that no background shows between adjacent ones. The drawing's edges (``picture.lines``) follow, one stroked path
(``S``) per line style, hidden lines with a dash pattern (``d``). A textured path's images
(``export/textures.py``) are image XObjects drawn over the fills, clipped to the path. No
dates, and the file ID is a digest of the content: the same picture gives the same bytes.
"""
from __future__ import annotations

import hashlib
import zlib

import numpy as np

from .paths import fixed, seam_width

#: content-stream units per pixel
PER_PIXEL = 10


def write(products, options, exporter) -> bytes:
    """The registry's entry point: the one picture of ``products`` as a one-page PDF."""
    (picture,) = products
    return encode(picture)


def _rgb(levels) -> str:
    return " ".join(f"{c / 255:.4f}".rstrip("0").rstrip(".") or "0" for c in levels[:3])


def encode(picture) -> bytes:
    w, h = picture.width, picture.height
    states: dict = {}   # (fill alpha, stroke alpha) -> name

    def state(fill_a: int, stroke_a: int) -> str:
        key = (fill_a, stroke_a)
        if key not in states:
            states[key] = f"G{len(states)}"
        return states[key]

    ops = [f"{1 / PER_PIXEL:g} 0 0 {-1 / PER_PIXEL:g} 0 {h} cm"]
    bg = picture.background
    if bg[3] > 0:
        level = np.clip(np.rint(np.asarray(bg) * 255), 0, 255).astype(int)
        if level[3] < 255:
            ops.append(f"/{state(int(level[3]), 255)} gs")
        ops.append(f"{_rgb(level)} rg 0 0 {w * PER_PIXEL} {h * PER_PIXEL} re f")
    stroke_a = 255
    paint = "f"
    if picture.stroke is not None:
        level = np.clip(np.rint(np.asarray(picture.stroke) * 255), 0, 255).astype(int)
        stroke_a = int(level[3])
        ops.append(f"{_rgb(level)} RG {picture.stroke_width * PER_PIXEL:g} w 1 j 1 J")
        paint = "B"
    seams = seam_width(picture)
    if seams:
        ops.append(f"{seams * PER_PIXEL:g} w 1 j")
    ints = fixed(picture.xy, PER_PIXEL)
    points = [f"{x} {y}" for x, y in zip(ints[:, 0].tolist(), ints[:, 1].tolist())]
    rs, ps = picture.ring_start.tolist(), picture.path_start.tolist()
    rings = [f"{points[a]} m {' l '.join(points[a + 1:b])} l h"
             for a, b in zip(rs[:-1], rs[1:])]
    current = None
    for p, rgba8 in enumerate(picture.rgba8()):
        gs = state(int(rgba8[3]), stroke_a)
        if gs != current:
            ops.append(f"/{gs} gs")
            current = gs
        fill = f"{_rgb(rgba8)} rg "
        op = paint
        if seams and rgba8[3] == 255:
            # the seam-closing stroke in the fill's own colour
            fill += f"{_rgb(rgba8)} RG "
            op = "B"
        ops.append(fill + " ".join(rings[ps[p]:ps[p + 1]]) + f" {op}")
    images = []
    if picture.textures:
        ops.append(f"/{state(255, 255)} gs")
        images = _texture_images(picture, ops)
    for line_set in picture.lines:
        if line_set.n_lines:
            level = np.clip(np.rint(np.asarray(line_set.rgba) * 255), 0, 255).astype(int)
            ops.append(_lines(line_set, level, "/" + state(255, int(level[3]))))
    content = zlib.compress("\n".join(ops).encode("ascii"), 9)
    gstates = " ".join(f"/{name} << /ca {fa / 255:.4f} /CA {sa / 255:.4f} >>"
                       for (fa, sa), name in states.items())
    # the images are the objects after the content stream
    xobjects = (" /XObject << " + " ".join(f"/I{k} {5 + k} 0 R" for k in range(len(images)))
                + " >>") if images else ""
    objects = [
        b"<< /Type /Catalog /Pages 2 0 R >>",
        b"<< /Type /Pages /Kids [3 0 R] /Count 1 >>",
        (f"<< /Type /Page /Parent 2 0 R /MediaBox [0 0 {w} {h}] /Contents 4 0 R "
         f"/Resources << /ExtGState << {gstates} >>{xobjects} >> >>").encode("ascii"),
        f"<< /Length {len(content)} /Filter /FlateDecode >>\nstream\n".encode("ascii")
        + content + b"\nendstream",
    ] + images
    out = [b"%PDF-1.4\n%\xe2\xe3\xcf\xd3\n"]
    offsets = []
    size = len(out[0])
    for i, body in enumerate(objects, start=1):
        chunk = f"{i} 0 obj\n".encode("ascii") + body + b"\nendobj\n"
        offsets.append(size)
        out.append(chunk)
        size += len(chunk)
    digest = hashlib.md5(b"".join(out)).hexdigest()
    xref = [f"xref\n0 {len(objects) + 1}\n0000000000 65535 f \n"]
    xref += [f"{o:010d} 00000 n \n" for o in offsets]
    trailer = (f"trailer\n<< /Size {len(objects) + 1} /Root 1 0 R /ID [<{digest}> <{digest}>] "
               f">>\nstartxref\n{size}\n%%EOF\n")
    return b"".join(out) + "".join(xref).encode("ascii") + trailer.encode("ascii")


def _texture_images(picture, ops: list) -> list:
    """The textured paths' images (``textures.TextureImages``) as image XObjects (Flate
    RGB, interpolated), and their operators appended to ``ops``: per textured path ``q``,
    its shape as the clip (``W n``), per image ``q <map> cm /Ik Do Q``, ``Q``. They come
    after the fills, which stay under them as their seams' closure."""
    layer = picture.textures
    ints = fixed(layer.clip_xy, PER_PIXEL)
    rs, ps = picture.ring_start, picture.path_start
    paths, first = layer.runs()
    last = np.append(first[1:], len(layer))
    bodies = []
    for i, p in enumerate(paths.tolist()):
        shape = []
        for r in range(ps[p], ps[p + 1]):
            pts = [f"{x} {y}" for x, y in ints[rs[r]:rs[r + 1]].tolist()]
            shape.append(f"{pts[0]} m {' l '.join(pts[1:])} l h")
        ops.append("q " + " ".join(shape) + " W n")
        for k in range(first[i], last[i]):
            w, h = (int(v) for v in layer.size[k])
            m = layer.matrix[k] * PER_PIXEL
            # the unit square of image space (its first row at the top) to the image's place
            nums = (m[0, 0] * w, m[1, 0] * w, -m[0, 1] * h, -m[1, 1] * h,
                    m[0, 1] * h + m[0, 2], m[1, 1] * h + m[1, 2])
            own = ""
            if np.isfinite(layer.triangle[k, 0, 0]):
                # the image's own triangle, on the page
                tri = layer.triangle[k] @ m[:, :2].T + m[:, 2]
                pts = [f"{x:.1f} {y:.1f}" for x, y in tri.tolist()]
                own = f"q {pts[0]} m {pts[1]} l {pts[2]} l h W n "
            ops.append(own + "q " + " ".join(f"{v:.4f}".rstrip("0").rstrip(".") for v in nums)
                       + f" cm /I{len(bodies)} Do Q" + (" Q" if own else ""))
            data = zlib.compress(np.ascontiguousarray(layer.image(k)[..., :3]).tobytes(), 6)
            bodies.append((f"<< /Type /XObject /Subtype /Image /Width {w} /Height {h} "
                           "/ColorSpace /DeviceRGB /BitsPerComponent 8 /Interpolate true "
                           f"/Filter /FlateDecode /Length {len(data)} >>\nstream\n"
                           ).encode("ascii") + data + b"\nendstream")
        ops.append("Q")
    return bodies


def _lines(line_set, level, gs: str) -> str:
    """The operators stroking a ``lines.LineSet`` (in a q ... Q of its own)."""
    dash = (f"[{line_set.dash[0] * PER_PIXEL:g} {line_set.dash[1] * PER_PIXEL:g}] 0 d"
            if line_set.dash else "[] 0 d")
    ints = fixed(line_set.xy, PER_PIXEL)
    points = [f"{x} {y}" for x, y in zip(ints[:, 0].tolist(), ints[:, 1].tolist())]
    st = line_set.start.tolist()
    paths = []
    for a, b in zip(st[:-1], st[1:]):
        rest = points[a + 1:b] or [points[a]]
        paths.append(f"{points[a]} m {' l '.join(rest)} l")
    return (f"q {gs} gs {_rgb(level)} RG {line_set.width * PER_PIXEL:g} w 1 J 1 j {dash}\n"
            + "\n".join(paths) + " S Q")

"""SWF: the vector picture as a Flash movie, one frame per view (Script 10.8.7, Figure 10.55).

Written from the SWF file format specification (version 10), without a library:

    header     'CWS' (zlib, the default) or 'FWS', version 10, file length, frame RECT in
               twips (1/20 pixel; 0..width x 0..height), frame rate (8.8 fixed), frame count
    tags       FileAttributes (required from version 8: no scripts, no network),
               SetBackgroundColor, then per frame: DefineShape3 (RGBA fill and line styles:
               FILLCOLOR, LINECOLOR, LINESIZE), RemoveObject2 of the last frame's shapes,
               PlaceObject2, ShowFrame; End.

Fill and line styles hold 8-bit RGBA (DefineShape3); an outline is one LINESTYLE of width
``--line-width`` pixels in twips. Every ring of the picture has a positive signed area in
device coordinates (y down, as in SWF), which puts its inside on the right of its edges, so
each ring fills with FillStyle1 and leaves FillStyle0 empty, holes included. Edges are
StraightEdgeRecords with the fewest bits for their deltas (general, horizontal or vertical),
encoded by a numba kernel into one bit stream.

A textured path's image (``export/textures.py``) is a part of a DefineBitsLossless2 bitmap
(the images are packed into few) and a clipped bitmap fill of the path's rings, in shapes
over the fills; the triangles of a face in a perspective view are each a bitmap fill of its
own triangle, under a mask (ClipDepth) of the path's rings.

The drawing's edges (``picture.lines``) are one more shape per line style over the fills,
with one LINESTYLE and no fill; a dashed style is written as its dashes (SWF has no dash
patterns).

Visible fragments are disjoint: a frame is one shape of all of them (several when there are
more than 65,535 colours, the size of a FILLSTYLEARRAY). A painter's polygons overlap and
Flash does not draw one shape's fills in order, so each polygon is a shape of its own, placed
at its depth back to front (at most 65,535 per frame, the depths SWF has).
"""
from __future__ import annotations

import struct
import zlib

import numpy as np

from ..errors import RenderError
from ..kernels.scalars import larger
from ..runtime.jit import kernel
from .paths import fixed, path_rings, seam_width
from .textures import runs

VERSION = 10
TWIPS = 20
#: frames per second when --frame-rate is not given
DEFAULT_FRAME_RATE = 12.0
#: character ids and depths are 16-bit; a shape's style indices are at most 15 bits wide
#: (NumFillBits and NumLineBits are 4-bit fields)
MAX_ID = 65535
MAX_STYLES = 32767
#: a StraightEdgeRecord's NumBits field (4 bits, + 2) allows deltas of 17-bit signed numbers
MAX_DELTA = 65535

END, SHOW_FRAME, SET_BACKGROUND_COLOR, PLACE_OBJECT2, REMOVE_OBJECT2 = 0, 1, 9, 26, 28
DEFINE_SHAPE3, DEFINE_BITS_LOSSLESS2, FILE_ATTRIBUTES = 32, 36, 69
#: FillStyleType of a clipped bitmap fill, smoothed
CLIPPED_BITMAP = 0x41


def write(products, options, exporter) -> bytes:
    """The registry's entry point: the pictures of ``products`` as the frames of a movie."""
    rate = options.frame_rate if options.frame_rate is not None else DEFAULT_FRAME_RATE
    return encode(products, rate, compress=options.swf_compress)


def encode(pictures: list, frame_rate: float = DEFAULT_FRAME_RATE, compress: bool = True
               ) -> bytes:
    """A SWF movie with one frame per vector.VectorPicture (all of one size)."""
    first = pictures[0]
    w, h = first.width, first.height
    if any((p.width, p.height) != (w, h) for p in pictures):
        raise RenderError("the frames of one SWF movie must all have one size")
    body = [rect(0, w * TWIPS, 0, h * TWIPS),
            struct.pack("<HH", int(round(frame_rate * 256)), len(pictures))]
    body.append(tag(FILE_ATTRIBUTES, struct.pack("<I", 0)))
    bg = np.clip(np.rint(np.asarray(first.background[:3]) * 255), 0, 255).astype(np.uint8)
    body.append(tag(SET_BACKGROUND_COLOR, bg.tobytes()))
    next_id, placed = 1, 0
    for picture in pictures:
        bitmaps, packed = _bitmaps(picture)
        if next_id + len(bitmaps) > MAX_ID + 1:
            raise RenderError(f"a SWF movie holds at most {MAX_ID:,} characters; use "
                              "--vector-textures mean or fewer views")
        for k, payload in enumerate(bitmaps):
            body.append(tag(DEFINE_BITS_LOSSLESS2, struct.pack("<H", next_id + k) + payload))
        shapes = list(_shapes(picture, (next_id, packed)))
        next_id += len(bitmaps)
        if len(shapes) > MAX_ID:
            raise RenderError(f"a SWF frame holds at most {MAX_ID:,} shapes, this picture "
                              f"has {len(shapes):,} polygons; use --vector fragments")
        if next_id + len(shapes) > MAX_ID + 1:
            raise RenderError(f"a SWF movie holds at most {MAX_ID:,} shapes; use fewer "
                              "views or --vector fragments")
        body += [tag(REMOVE_OBJECT2, struct.pack("<H", d)) for d in range(1, placed + 1)]
        for depth, shape in enumerate(shapes, start=1):
            masks = 0
            if isinstance(shape, tuple):
                shape, masks = shape
            body.append(tag(DEFINE_SHAPE3, struct.pack("<H", next_id) + shape))
            if masks:
                # a mask: HasClipDepth | HasMatrix | HasCharacter, clipping the next shapes
                body.append(tag(PLACE_OBJECT2, struct.pack("<BHH", 0x46, depth, next_id)
                                + b"\0" + struct.pack("<H", depth + masks)))
            else:
                # HasMatrix | HasCharacter; the identity MATRIX is one zero byte
                body.append(tag(PLACE_OBJECT2, struct.pack("<BHH", 0x06, depth, next_id)
                                + b"\0"))
            next_id += 1
        placed = len(shapes)
        body.append(tag(SHOW_FRAME, b""))
    body.append(tag(END, b""))
    data = b"".join(body)
    length = 8 + len(data)
    if length >= 2 ** 32:
        raise RenderError("the SWF movie would exceed 4 GB")
    if compress:
        return b"CWS" + struct.pack("<BI", VERSION, length) + zlib.compress(data, 9)
    return b"FWS" + struct.pack("<BI", VERSION, length) + data


def tag(code: int, payload: bytes) -> bytes:
    """A tag with its RECORDHEADER (the long form from 63 bytes on)."""
    if len(payload) < 63:
        return struct.pack("<H", (code << 6) | len(payload)) + payload
    return struct.pack("<HI", (code << 6) | 0x3F, len(payload)) + payload


def signed_bits(*values: int) -> int:
    """The fewest bits of a two's complement field holding every value."""
    return max([1] + [(v if v >= 0 else ~v).bit_length() + 1 for v in values])


def rect(xmin: int, xmax: int, ymin: int, ymax: int) -> bytes:
    """A RECT: 5 bits of field size, four signed fields, padded to a byte."""
    n = signed_bits(xmin, xmax, ymin, ymax)
    bits = (n << (4 * n)) | ((xmin & ((1 << n) - 1)) << (3 * n)) \
        | ((xmax & ((1 << n) - 1)) << (2 * n)) | ((ymin & ((1 << n) - 1)) << n) \
        | (ymax & ((1 << n) - 1))
    total = 5 + 4 * n
    nbytes = (total + 7) // 8
    return (bits << (8 * nbytes - total)).to_bytes(nbytes, "big")


def _style_array(count: int) -> bytes:
    return struct.pack("<B", count) if count < 255 else struct.pack("<BH", 255, count)


#: the side of the bitmaps a picture's texture images are packed into (players keep few
#: bitmaps well: Ruffle in a browser fails to register thousands)
ATLAS_SIDE = 2048


def _atlases(layer) -> tuple:
    """The picture's texture images packed into few bitmaps (shelves of ``ATLAS_SIDE``
    pixels, a pixel of gap between images): (list of (h, w, 4) uint8 bitmaps, (K,) bitmap
    of each image, (K, 2) its top-left corner there). An image larger than a bitmap's
    side is a bitmap of its own."""
    k_all = len(layer)
    size = layer.size
    order = np.lexsort((-size[:, 0], -size[:, 1]))          # tall first
    where = np.zeros((k_all, 2), np.int64)
    which = np.zeros(k_all, np.int64)
    shapes, x, y, shelf, current = [], 0, 0, 0, -1
    for k in order.tolist():
        w, h = int(size[k, 0]), int(size[k, 1])
        if w + 1 > ATLAS_SIDE or h + 1 > ATLAS_SIDE:
            shapes.append((h, w))
            which[k] = len(shapes) - 1
            continue
        if current < 0 or x + w + 1 > ATLAS_SIDE:
            x, y, shelf = 0, y + shelf, 0
        if current < 0 or y + h + 1 > ATLAS_SIDE:
            shapes.append([0, 0])
            current, x, y, shelf = len(shapes) - 1, 0, 0, 0
        where[k] = (x, y)
        which[k] = current
        shapes[current][0] = max(shapes[current][0], y + h + 1)
        shapes[current][1] = max(shapes[current][1], x + w + 1)
        x, shelf = x + w + 1, max(shelf, h + 1)
    bitmaps = [np.zeros((h, w, 4), np.uint8) for h, w in shapes]
    for k in range(k_all):
        w, h = int(size[k, 0]), int(size[k, 1])
        x0, y0 = where[k]
        bitmaps[which[k]][y0:y0 + h, x0:x0 + w] = layer.image(k)
    return bitmaps, which, where


def _bitmaps(picture) -> tuple:
    """The DefineBitsLossless2 payloads (after the character id) of the picture's texture
    images, packed (``_atlases``): 32-bit ARGB (format 5), zlib-compressed; and each
    image's bitmap and place there."""
    layer = picture.textures
    if not layer:
        return [], None
    bitmaps, which, where = _atlases(layer)
    out = []
    for image in bitmaps:
        h, w = image.shape[:2]
        argb = np.ascontiguousarray(image[..., [3, 0, 1, 2]])
        out.append(struct.pack("<BHH", 5, w, h) + zlib.compress(argb.tobytes(), 6))
    return out, (which, where)


def matrix(a: float, b: float, c: float, d: float, tx: int, ty: int) -> bytes:
    """A MATRIX record of x' = a x + c y + tx, y' = b x + d y + ty (a, b, c, d as 16.16
    fixed-point numbers, tx and ty in twips), padded to a byte."""
    fixed16 = [int(round(v * 65536)) for v in (a, d, b, c)]
    fields = []
    for pair in (fixed16[:2], fixed16[2:]):     # HasScale, then HasRotate
        n = signed_bits(*pair)
        if n > 31:
            raise RenderError("a SWF bitmap is scaled past what its MATRIX holds "
                              "(16,384 twips a pixel); use --vector-textures mean")
        fields += [(1, 1), (n, 5), (pair[0], n), (pair[1], n)]
    n = signed_bits(tx, ty)
    fields += [(n, 5), (tx, n), (ty, n)]
    bits, total = 0, 0
    for value, width in fields:
        bits = (bits << width) | (value & ((1 << width) - 1))
        total += width
    nbytes = (total + 7) // 8
    return (bits << (8 * nbytes - total)).to_bytes(nbytes, "big")


def _texture_shapes(picture, bitmaps):
    """The SHAPEWITHSTYLE bodies of the picture's texture images: an image of a whole face
    is a clipped bitmap fill (its map to the drawing in twips) of its path's rings moved
    out by half a seam (``textures.TextureImages.clip_xy``), at most ``MAX_STYLES`` a
    shape; the images of a face drawn as triangles (a perspective view) are each a bitmap
    fill of its own triangle, under a mask of the path's rings: the mask comes as
    (body, number of shapes it clips)."""
    layer = picture.textures
    if not layer:
        return
    pts_all = fixed(layer.clip_xy, TWIPS)
    own = np.isfinite(layer.triangle[:, 0, 0])
    whole = np.flatnonzero(~own)
    for lo in range(0, len(whole), MAX_STYLES):
        ks = whole[lo:lo + MAX_STYLES]
        pts, ring_start, n_rings = _path_rings(picture, pts_all, layer.path[ks])
        ring_fill = np.repeat(np.arange(1, len(ks) + 1), n_rings).astype(np.int64)
        yield _filled(pts, ring_start, ring_fill,
                      [_bitmap_fill(layer, k, bitmaps) for k in ks.tolist()])
    split = np.flatnonzero(own)
    paths, first = runs(layer.path[split])
    last = np.append(first[1:], len(split))
    for p, a, b in zip(paths.tolist(), first.tolist(), last.tolist()):
        pts, ring_start, n_rings = _path_rings(picture, pts_all, np.array([p]))
        mask = _filled(pts, ring_start, np.ones(len(ring_start) - 1, np.int64),
                       [b"\0\0\0\0\xff"])
        yield mask, b - a
        for k in split[a:b].tolist():
            m = layer.matrix[k]
            tri = fixed(layer.triangle[k] @ m[:, :2].T + m[:, 2], TWIPS)
            yield _filled(tri, np.array([0, 3], np.int64), np.ones(1, np.int64),
                          [_bitmap_fill(layer, k, bitmaps)])


def _bitmap_fill(layer, k: int, bitmaps) -> bytes:
    """The FILLSTYLE of image k: a clipped bitmap fill of its packed bitmap (``bitmaps``:
    the first bitmap's id and ``_bitmaps``'s places), its map to the drawing in twips."""
    first_bitmap, (which, where) = bitmaps
    m = layer.matrix[k].copy()
    # the bitmap's pixels to the image's: less the image's corner in the bitmap
    m[:, 2] -= m[:, :2] @ where[k]
    m *= TWIPS
    return struct.pack("<BH", CLIPPED_BITMAP, first_bitmap + int(which[k])) + matrix(
        m[0, 0], m[1, 0], m[0, 1], m[1, 1], int(round(m[0, 2])), int(round(m[1, 2])))


def _path_rings(picture, pts_all, paths):
    """The points (twips) of the rings of ``paths``, their CSR offsets and each path's ring
    count."""
    points, ring_start, n_rings = path_rings(picture, paths)
    return pts_all[points], ring_start, n_rings


def _filled(pts, ring_start, ring_fill, fill_styles: list) -> bytes:
    """A SHAPEWITHSTYLE body of rings filled with the given FILLSTYLEs (ring r with style
    ring_fill[r], from 1), no lines."""
    fill_bits = max(1, int(len(fill_styles)).bit_length())
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    bounds = rect(int(lo[0]), int(hi[0]), int(lo[1]), int(hi[1]))
    records = _records(np.ascontiguousarray(pts), ring_start, ring_fill,
                       np.zeros(len(ring_fill), np.int64), fill_bits, 0)
    return (bounds + _style_array(len(fill_styles)) + b"".join(fill_styles)
            + _style_array(0) + bytes([fill_bits << 4]) + records)


def _shapes(picture, bitmaps=(1, None)):
    """The SHAPEWITHSTYLE bodies (after the shape id) of one picture's shapes: its fills,
    its texture images (``bitmaps``: their bitmaps' first id and places), its lines."""
    pts = fixed(picture.xy, TWIPS)
    rgba8 = picture.rgba8()
    ps, rs = picture.path_start, picture.ring_start
    stroke = None
    if picture.stroke is not None:
        level = np.clip(np.rint(np.asarray(picture.stroke) * 255), 0, 255).astype(np.uint8)
        width = max(1, min(65535, int(round(picture.stroke_width * TWIPS))))
        stroke = struct.pack("<H", width) + level.tobytes()
    if picture.painter:
        groups = [np.array([p]) for p in range(picture.n_paths)]
    else:
        groups = [np.arange(a, min(a + MAX_STYLES, picture.n_paths))
                  for a in range(0, picture.n_paths, MAX_STYLES)]
    for paths in groups:
        # one fill style per colour of the group, numbered from 1 in order of appearance
        key = rgba8[paths].astype(np.int64) @ np.array([1 << 24, 1 << 16, 1 << 8, 1])
        _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
        rank = np.argsort(np.argsort(first))
        style_of_path = rank[inverse] + 1
        colours = rgba8[paths][np.sort(first)]
        fills = _style_array(len(colours)) + b"".join(b"\0" + c.tobytes() for c in colours)
        ring_lo, ring_hi = int(ps[paths[0]]), int(ps[paths[-1] + 1])
        ring_start = rs[ring_lo:ring_hi + 1]
        ring_fill = np.repeat(style_of_path, np.diff(ps[paths[0]:paths[-1] + 2])).astype(
            np.int64)
        fill_bits = max(1, int(len(colours)).bit_length())
        if stroke is not None:
            lines = _style_array(1) + stroke
            ring_line = np.ones(len(ring_fill), np.int64)
            line_bits, width_px = 1, picture.stroke_width
        else:
            # the seams between adjacent opaque fills closed by a line of their own colour
            # (paths.seam_width); translucent fills get none, they would show it twice
            seam = max(1, int(round(seam_width(picture) * TWIPS)))
            opaque = colours[:, 3] == 255
            lines = _style_array(int(opaque.sum())) + b"".join(
                struct.pack("<H", seam) + c.tobytes() for c in colours[opaque])
            line_of_style = np.zeros(len(colours) + 1, np.int64)
            line_of_style[1:][opaque] = np.arange(1, int(opaque.sum()) + 1)
            ring_line = line_of_style[ring_fill]
            line_bits = int(opaque.sum()).bit_length()
            width_px = seam_width(picture) if opaque.any() else 0.0
        used = pts[ring_start[0]:ring_start[-1]]
        if len(used) == 0:
            continue
        half = (int(round(width_px * TWIPS)) + 1) // 2
        lo, hi = used.min(axis=0) - half, used.max(axis=0) + half
        bounds = rect(int(lo[0]), int(hi[0]), int(lo[1]), int(hi[1]))
        records = _records(pts, ring_start, ring_fill, ring_line, fill_bits, line_bits)
        yield bounds + fills + lines + bytes([(fill_bits << 4) | line_bits]) + records
    yield from _texture_shapes(picture, bitmaps)
    for line_set in picture.lines:
        if line_set.n_lines:
            yield _line_shape(line_set)


def _line_shape(line_set) -> bytes:
    """The SHAPEWITHSTYLE body of a ``lines.LineSet``: no fill, one line style, each
    polyline a move and its edges, left open; SWF has no dash patterns, so a dashed set is
    written as its dashes."""
    from ..kernels.polylines import dashes

    xy, start = line_set.xy, line_set.start
    if line_set.dash:
        xy, start = dashes(xy, start, *line_set.dash)
    pts = fixed(xy, TWIPS)
    level = np.clip(np.rint(np.asarray(line_set.rgba) * 255), 0, 255).astype(np.uint8)
    width = max(1, min(65535, int(round(line_set.width * TWIPS))))
    half = (width + 1) // 2
    lo, hi = pts.min(axis=0) - half, pts.max(axis=0) + half
    bounds = rect(int(lo[0]), int(hi[0]), int(lo[1]), int(hi[1]))
    styles = _style_array(0) + _style_array(1) + struct.pack("<H", width) + level.tobytes()
    span = int(np.abs(pts).max())
    pieces = 2 + 2 * span // MAX_DELTA
    out = np.zeros((len(start) * 110 + len(pts) * pieces * 41 + 64) // 8 + 8, np.uint8)
    nbytes = _encode_lines(np.ascontiguousarray(pts), np.ascontiguousarray(start, np.int64),
                           out)
    return bounds + styles + bytes([0x01]) + out[:nbytes].tobytes()


@kernel
def _encode_lines(pts, start, out):
    """SHAPERECORDs of open polylines in line style 1 (no fill bits, one line bit): per
    polyline a StyleChangeRecord moving to its first point (the line style set on the
    first), its edges; then the EndShapeRecord. Returns the byte count."""
    pos = 0
    for k in range(len(start) - 1):
        a, b = start[k], start[k + 1]
        x0, y0 = pts[a, 0], pts[a, 1]
        pos = _put(out, pos, 0, 2)                          # TypeFlag, StateNewStyles
        pos = _put(out, pos, 1 if k == 0 else 0, 1)         # StateLineStyle
        pos = _put(out, pos, 0, 2)                          # StateFillStyle1, 0
        pos = _put(out, pos, 1, 1)                          # StateMoveTo
        mb = larger(2, _sbits(x0), _sbits(y0))
        pos = _put(out, pos, mb, 5)
        pos = _put(out, pos, x0, mb)
        pos = _put(out, pos, y0, mb)
        if k == 0:
            pos = _put(out, pos, 1, 1)                      # LineStyle 1
        for v in range(a, b - 1):
            pos = _long_edge(out, pos, pts[v + 1, 0] - pts[v, 0], pts[v + 1, 1] - pts[v, 1])
    pos = _put(out, pos, 0, 6)                              # EndShapeRecord
    return (pos + 7) >> 3


def _records(pts, ring_start, ring_fill, ring_line, fill_bits, line_bits) -> bytes:
    n_rings = len(ring_start) - 1
    n_points = int(ring_start[-1] - ring_start[0])
    span = int(np.abs(pts).max()) if len(pts) else 0
    # a style change is at most 6 + 5 + 2 * 32 + 2 * 16 + 1 bits, an edge 7 + 2 * 17 bits,
    # and an edge longer than MAX_DELTA is split into that many pieces
    pieces = 2 + 2 * span // MAX_DELTA
    out = np.zeros((n_rings * 110 + n_points * pieces * 41 + 64) // 8 + 8, np.uint8)
    nbytes = _encode_records(np.ascontiguousarray(pts), np.ascontiguousarray(ring_start),
                             ring_fill, ring_line, fill_bits, line_bits, out)
    return out[:nbytes].tobytes()


@kernel
def _put(out, pos, value, nbits):
    """Write the low ``nbits`` of ``value`` at bit ``pos``, most significant first."""
    for k in range(nbits - 1, -1, -1):
        if (value >> k) & 1:
            out[pos >> 3] |= np.uint8(128 >> (pos & 7))
        pos += 1
    return pos


@kernel
def _sbits(v):
    """Bits of the two's complement field holding v."""
    u = v if v >= 0 else -v - 1
    n = 1
    while u > 0:
        u >>= 1
        n += 1
    return n


@kernel
def _long_edge(out, pos, dx, dy):
    """An edge of any length as StraightEdgeRecords of at most 65535 twips each (the
    longest delta a record's 16 + 2 bits hold), the pieces' ends on the integer grid."""
    longest = larger(abs(dx), abs(dy))
    n = (longest + 65534) // 65535 if longest > 65535 else 1
    sx = 0
    sy = 0
    for i in range(1, n + 1):
        tx = (dx * i) // n
        ty = (dy * i) // n
        pos = _edge(out, pos, tx - sx, ty - sy)
        sx = tx
        sy = ty
    return pos


@kernel
def _edge(out, pos, dx, dy):
    """One StraightEdgeRecord (general, or vertical / horizontal when a delta is 0)."""
    if dx == 0 and dy == 0:
        return pos
    nb = larger(2, larger(_sbits(dx), _sbits(dy)))
    pos = _put(out, pos, 3, 2)            # TypeFlag 1 (edge), StraightFlag 1
    pos = _put(out, pos, nb - 2, 4)       # NumBits
    if dx != 0 and dy != 0:
        pos = _put(out, pos, 1, 1)        # GeneralLineFlag
        pos = _put(out, pos, dx, nb)
        pos = _put(out, pos, dy, nb)
    elif dx == 0:
        pos = _put(out, pos, 1, 2)        # GeneralLineFlag 0, VertLineFlag 1
        pos = _put(out, pos, dy, nb)
    else:
        pos = _put(out, pos, 0, 2)        # GeneralLineFlag 0, VertLineFlag 0
        pos = _put(out, pos, dx, nb)
    return pos


@kernel
def _encode_records(pts, ring_start, ring_fill, ring_line, fill_bits, line_bits, out):
    """SHAPERECORDs of the rings: per ring a StyleChangeRecord (move to its first point,
    FillStyle1 and the line style when they change, FillStyle0 once), its edges, closing the
    ring; then the EndShapeRecord. Returns the byte count (the last byte padded)."""
    pos = 0
    prev_fill = -1
    prev_line = -1
    for r in range(len(ring_start) - 1):
        a, b = ring_start[r], ring_start[r + 1]
        x0, y0 = pts[a, 0], pts[a, 1]
        first = r == 0
        fill = ring_fill[r]
        new_fill = fill != prev_fill
        line = ring_line[r]
        new_line = line_bits > 0 and line != prev_line
        pos = _put(out, pos, 0, 2)                           # TypeFlag, StateNewStyles
        pos = _put(out, pos, 1 if new_line else 0, 1)        # StateLineStyle
        pos = _put(out, pos, 1 if new_fill else 0, 1)        # StateFillStyle1
        pos = _put(out, pos, 1 if first else 0, 1)           # StateFillStyle0
        pos = _put(out, pos, 1, 1)                           # StateMoveTo
        # at least two bits: some readers take a one-bit signed field as unsigned, and
        # would move to +1 where -1 is written
        mb = larger(2, _sbits(x0), _sbits(y0))
        pos = _put(out, pos, mb, 5)
        pos = _put(out, pos, x0, mb)
        pos = _put(out, pos, y0, mb)
        if first:
            pos = _put(out, pos, 0, fill_bits)               # FillStyle0: none
        if new_fill:
            pos = _put(out, pos, fill, fill_bits)
        if new_line:
            pos = _put(out, pos, line, line_bits)
        prev_fill = fill
        prev_line = line
        for k in range(a, b):
            nxt = k + 1 if k + 1 < b else a
            pos = _long_edge(out, pos, pts[nxt, 0] - pts[k, 0], pts[nxt, 1] - pts[k, 1])
    pos = _put(out, pos, 0, 6)                               # EndShapeRecord
    return (pos + 7) >> 3

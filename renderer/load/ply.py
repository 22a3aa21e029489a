"""PLY meshes read straight from the file's bytes: binary triangle meshes, and triangle
strips (``element tristrips``, binary or ASCII), as classic range scans ship them.

A binary PLY whose faces are all triangles is two fixed-size tables, the vertices and the
faces, so both are read as numpy record arrays over the file's bytes (``np.frombuffer``)
and their columns taken from them: no Python step per vertex or face. Vertex positions,
normals and colours, and colours per face, become the scene's arrays as they are.

Triangle strips are lists of vertex indices of any length, where -1 restarts the strip:
a kernel walks their rows (the counts inline, in the file's integer types and byte order;
or the numbers of an ASCII body), and another cuts each strip into its triangles, turning
every other one over so that all keep the strip's first winding (OpenGL's
GL_TRIANGLE_STRIP: triangle j of a strip is v[j], v[j+1], v[j+2] for even j and
v[j+1], v[j], v[j+2] for odd j). The degenerate triangles a strip is joined by (two equal
indices) are no faces and are left out without a word. trimesh reads such a file as a
point cloud.

Anything else (ASCII files without strips, faces of other sizes, list properties besides
the face's and the strips' vertex indices, texture coordinates or a texture file, colours of
another type, colours per vertex and per face together, a body whose length the header does
not account for) is left to trimesh, whose reading of it ``mesh.load_mesh`` keeps with every
check: ``read`` then returns None.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import SceneError
from ..runtime.blocks import over_items
from ..runtime.jit import inline_kernel, items_kernel, kernel
from ..model.scene import Material, make_scene

#: PLY's scalar types as numpy's (without the byte order)
TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2",
         "int16": "i2", "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4",
         "uint": "u4", "uint32": "u4", "float": "f4", "float32": "f4", "double": "f8",
         "float64": "f8"}
POSITION = ("x", "y", "z")
NORMAL = ("nx", "ny", "nz")
COLOUR = ("red", "green", "blue")
#: vertex properties that would make the file's vertices textured: trimesh's reading
UV_NAMES = {"s", "t", "u", "v", "texture_u", "texture_v", "texture_s", "texture_t"}
#: the largest header read: a longer one is not a mesh file this reader takes
MAX_HEADER = 1 << 16
#: the list properties that hold a face's or a strip's vertex indices
INDEX_LISTS = ("vertex_indices", "vertex_index")
#: the index that ends one strip and starts the next within a row
RESTART = -1


def read(path: Path):
    """The Scene of a binary triangle PLY or of a PLY of triangle strips, or None when the
    file is not one this reader takes (trimesh reads it then)."""
    with open(path, "rb") as fh:
        head = fh.read(MAX_HEADER)
    header = _header(head)
    if header is None:
        return None
    order, elements, body = header
    strips = any(name == "tristrips" for name, _, _ in elements)
    if order == "ascii":
        return _ascii(path, elements, path.read_bytes()[body:]) if strips else None
    data = path.read_bytes()
    tables, offset, strip_items = {}, body, []
    for name, count, props in elements:
        if _single_list(props) and name != "face":
            # rows of any length (a face table of triangles is fixed records, below)
            extent = _binary_list_extent(data, offset, count, order, props[0][1])
            if extent is None:
                return None  # truncated, or of types no index has: trimesh says how
            if name == "tristrips" and props[0][0] in INDEX_LISTS:
                strip_items.append(_binary_list_items(data, offset, count, order,
                                                      props[0][1], extent[0]))
            offset = extent[1]
            continue
        dtype = _record(order, props, name)
        if dtype is None:
            return None
        size = dtype.itemsize * count
        if offset + size > len(data):
            return None  # truncated: trimesh says how
        tables[name] = (np.frombuffer(data, dtype, count, offset), offset)
        offset += size
    if offset != len(data) or "vertex" not in tables or not ("face" in tables or strips):
        return None
    return _scene(path, data, tables["vertex"], tables.get("face"), strip_items)


def _single_list(props) -> bool:
    """Whether an element's rows are one list each (a strip, or faces without colours)."""
    return len(props) == 1 and isinstance(props[0][1], tuple)


def _header(head: bytes):
    """(byte order '<' or '>', or 'ascii'; [(element, count, [(name, type or ('list', count
    type, item type))])]; offset of the body), or None for an unusual header."""
    end = head.find(b"end_header")
    if not head.startswith(b"ply") or end < 0:
        return None
    newline = head.find(b"\n", end)
    if newline < 0:
        return None
    order, elements = None, []
    for line in head[:end].decode("ascii", errors="replace").splitlines()[1:]:
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            if len(words) > 1 and words[0] == "comment" and words[1].lower() == "texturefile":
                return None
            continue
        if words[0] == "format":
            order = {"binary_little_endian": "<", "binary_big_endian": ">",
                     "ascii": "ascii"}.get(words[1] if len(words) > 1 else "")
            if order is None:
                return None
        elif words[0] == "element" and len(words) == 3 and words[2].isdigit():
            elements.append((words[1], int(words[2]), []))
        elif words[0] == "property" and elements:
            if len(words) == 5 and words[1] == "list":
                elements[-1][2].append((words[4], ("list", words[2], words[3])))
            elif len(words) == 3:
                elements[-1][2].append((words[2], words[1]))
            else:
                return None
        else:
            return None
    if order is None:
        return None
    return order, elements, newline + 1


def _integer_type(name: str):
    """(size in bytes, signed) of a PLY integer type, or None for a float or no type."""
    t = TYPES.get(name)
    if t is None or t[0] == "f":
        return None
    return int(t[1]), t[0] == "i"


def _binary_list_extent(data: bytes, offset: int, rows: int, order: str, kind):
    """(items, end offset) of ``rows`` binary list rows from ``offset``, or None when they
    run past the file, a count is negative, or the types are not integers."""
    count, item = _integer_type(kind[1]), _integer_type(kind[2])
    if count is None or item is None:
        return None
    buf = np.frombuffer(data, np.uint8)
    total, end = _list_extent(buf, offset, rows, count[0], count[1], item[0], order == ">")
    return None if end < 0 else (int(total), int(end))


def _binary_list_items(data: bytes, offset: int, rows: int, order: str, kind, total: int):
    """(items (N,) int64, row_start (rows + 1,) int64) of binary list rows."""
    count, item = _integer_type(kind[1]), _integer_type(kind[2])
    items = np.empty(total, np.int64)
    row_start = np.empty(rows + 1, np.int64)
    _list_items(np.frombuffer(data, np.uint8), offset, rows, count[0], item[0], item[1],
                order == ">", items, row_start)
    return items, row_start


@inline_kernel
def _unsigned(buf, pos, size, big):
    """The unsigned integer of ``size`` bytes at ``buf[pos]``, in either byte order."""
    v = np.int64(0)
    for i in range(size):
        byte = buf[pos + size - 1 - i] if big else buf[pos + i]
        v |= np.int64(byte) << (8 * i)
    return v


@kernel
def _list_extent(buf, offset, rows, count_size, count_signed, item_size, big):
    """(items, end) of list rows from ``offset``: the sum of their counts and the offset
    after the last; end -1 when a row runs past the buffer or a count is negative."""
    pos = np.int64(offset)
    total = np.int64(0)
    n_bytes = buf.shape[0]
    for _ in range(rows):
        if pos + count_size > n_bytes:
            return total, np.int64(-1)
        n = _unsigned(buf, pos, count_size, big)
        if count_signed and n >= np.int64(1) << (8 * count_size - 1):
            return total, np.int64(-1)
        pos += count_size + n * item_size
        total += n
        if pos > n_bytes:
            return total, np.int64(-1)
    return total, pos


@kernel
def _list_items(buf, offset, rows, count_size, item_size, item_signed, big, items, row_start):
    """The items of list rows (checked by ``_list_extent``) into ``items``, each row's first
    at ``row_start``."""
    pos = np.int64(offset)
    k = 0
    half = np.int64(1) << (8 * item_size - 1)
    for r in range(rows):
        n = _unsigned(buf, pos, count_size, big)
        pos += count_size
        row_start[r] = k
        for _ in range(n):
            v = _unsigned(buf, pos, item_size, big)
            if item_signed and v >= half:
                v -= half << 1
            items[k] = v
            k += 1
            pos += item_size
    row_start[rows] = k


@kernel
def _text_list_extent(numbers, start, rows):
    """(items, end) of list rows among the numbers of an ASCII body from ``start``; end -1
    when a row runs past them or a count is not a whole number from 0."""
    pos = np.int64(start)
    total = np.int64(0)
    for _ in range(rows):
        if pos >= numbers.shape[0]:
            return total, np.int64(-1)
        n = numbers[pos]
        if not (n >= 0 and n == np.floor(n)):
            return total, np.int64(-1)
        pos += 1 + np.int64(n)
        total += np.int64(n)
        if pos > numbers.shape[0]:
            return total, np.int64(-1)
    return total, pos


@kernel
def _text_list_items(numbers, start, rows, items, row_start):
    """The items of ASCII list rows (checked by ``_text_list_extent``); False when one is
    not a whole number."""
    pos = np.int64(start)
    k = 0
    whole = True
    for r in range(rows):
        n = np.int64(numbers[pos])
        pos += 1
        row_start[r] = k
        for _ in range(n):
            v = numbers[pos]
            whole &= v == np.floor(v)
            items[k] = np.int64(v)
            k += 1
            pos += 1
    row_start[rows] = k
    return whole


@kernel
def strip_triangles(items, row_start):
    """(3T,) int64 corners of the triangles of triangle strips: rows of vertex indices, -1
    restarting the strip within a row. Triangle j of a strip is (v[j], v[j+1], v[j+2]) for
    even j and (v[j+1], v[j], v[j+2]) for odd j, so that all keep the first one's winding;
    a triangle with two equal indices (a strip's joint) is left out, and counts for the
    parity all the same."""
    out = np.empty(3 * items.shape[0], np.int64)
    t = 0
    for r in range(row_start.shape[0] - 1):
        k = 0
        a = np.int64(-1)
        b = np.int64(-1)
        for i in range(row_start[r], row_start[r + 1]):
            c = items[i]
            if c == RESTART:
                k = 0
                continue
            if k >= 2 and a != b and b != c and a != c:
                if k % 2 == 0:
                    out[3 * t], out[3 * t + 1] = a, b
                else:
                    out[3 * t], out[3 * t + 1] = b, a
                out[3 * t + 2] = c
                t += 1
            a, b = b, c
            k += 1
    return out[:3 * t]


def _strip_corners(strip_items) -> np.ndarray:
    parts = [strip_triangles(items, row_start) for items, row_start in strip_items]
    return np.concatenate(parts) if parts else np.zeros(0, np.int64)


# ---- ASCII files of strips -------------------------------------------------------------

def _ascii(path: Path, elements, body: bytes):
    """The Scene of an ASCII PLY of triangle strips (and triangles), or None for one this
    reader does not take (then trimesh's)."""
    try:
        numbers = np.fromstring(body.decode("ascii"), dtype=np.float64, sep=" ")
    except (UnicodeDecodeError, ValueError):
        return None
    pos, vertex, face_rows, strip_items = 0, None, None, []
    for name, count, props in elements:
        if _single_list(props):
            if _integer_type(props[0][1][1]) is None or _integer_type(props[0][1][2]) is None:
                return None
            total, end = _text_list_extent(numbers, pos, count)
            if end < 0:
                raise SceneError(path, f"truncated or malformed ASCII PLY: the {count} "
                                       f"{name} rows do not fit in its numbers")
            items = np.empty(total, np.int64)
            row_start = np.empty(count + 1, np.int64)
            if not _text_list_items(numbers, pos, count, items, row_start):
                raise SceneError(path, f"malformed ASCII PLY: a {name} index is not a whole "
                                       "number")
            if props[0][0] in INDEX_LISTS and name == "tristrips":
                strip_items.append((items, row_start))
            elif props[0][0] in INDEX_LISTS and name == "face":
                if not np.all(np.diff(row_start) == 3):
                    return None  # polygons: trimesh triangulates them
                face_rows = items
            pos = int(end)
            continue
        if any(isinstance(kind, tuple) for _, kind in props):
            return None
        width = len(props)
        if pos + width * count > len(numbers):
            raise SceneError(path, f"truncated ASCII PLY: the {count} {name} rows do not fit "
                                   "in its numbers")
        table = numbers[pos:pos + width * count].reshape(count, width)
        if name == "vertex":
            vertex = {prop: table[:, j] for j, (prop, _) in enumerate(props)}
            kinds = {prop: kind for prop, kind in props}
        pos += width * count
    if vertex is None or not set(POSITION) <= set(vertex) or UV_NAMES & set(vertex):
        return None
    colours = None
    if set(COLOUR) <= set(vertex):
        channels = COLOUR + (("alpha",) if "alpha" in vertex else ())
        if any(kinds[c] not in ("uchar", "uint8") for c in channels):
            return None
        colours = np.ones((len(vertex["x"]), 4), np.float32)
        for j, c in enumerate(channels):
            colours[:, j] = vertex[c] / 255.0
    positions = np.column_stack([vertex[a] for a in POSITION])
    normals = None
    if set(NORMAL) <= set(vertex):
        normals = _unit(np.column_stack([vertex[a] for a in NORMAL]))
    corners = _strip_corners(strip_items)
    if face_rows is not None:
        corners = np.concatenate([face_rows, corners])
    return make_scene(path.stem, positions, None, corners, np.zeros(len(corners) // 3,
                                                                    np.int32),
                      (Material(),), source=str(path), vertex_colors=colours,
                      vertex_normals=normals, part_names=(path.name,))


def _unit(normals: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(length > 0, normals / length, (0.0, 0.0, 1.0))


def _record(order: str, props, element: str):
    """The numpy record of one row of an element, with a face's vertex list read as three
    indices after its count; None where a row has no fixed size this reader takes."""
    fields = []
    for name, kind in props:
        if isinstance(kind, tuple):
            if element != "face" or name not in ("vertex_indices", "vertex_index") or \
                    kind[1] not in TYPES or kind[2] not in TYPES or \
                    TYPES[kind[2]][0] == "f" or TYPES[kind[1]][0] == "f":
                return None
            fields += [("count", order + TYPES[kind[1]]), ("index", order + TYPES[kind[2]], (3,))]
        elif kind in TYPES:
            fields.append((name, order + TYPES[kind]))
        else:
            return None
    names = [f[0] for f in fields]
    if len(set(names)) != len(names):
        return None
    if element == "face" and "index" not in names:
        return None
    return np.dtype(fields)


def _scene(path: Path, data: bytes, vertex_table, face_table, strip_items=()):
    vertex = vertex_table[0]
    names = vertex.dtype.names
    if not set(POSITION) <= set(names) or UV_NAMES & set(names):
        return None
    corners = []
    face_colors = None
    if face_table is not None:
        poly_vert = _triangles(data, *face_table)
        if poly_vert is None:
            return None  # polygons of other sizes: trimesh triangulates them
        corners.append(poly_vert)
        face_colors = _colours(data, *face_table)
        if face_colors is not None and strip_items:
            return None  # colours for the faces but none for the strips' triangles
    if strip_items:
        corners.append(_strip_corners(strip_items))
    poly_vert = corners[0] if len(corners) == 1 else np.concatenate(corners)
    vertex_colors = _colours(data, *vertex_table)
    if vertex_colors is False or face_colors is False or (
            vertex_colors is not None and face_colors is not None):
        return None
    positions = _vectors(data, *vertex_table, POSITION)
    normals = None
    if set(NORMAL) <= set(names):
        normals = _unit(_vectors(data, *vertex_table, NORMAL))
    n_faces = len(poly_vert) // 3
    return make_scene(path.stem, positions, None, poly_vert, np.zeros(n_faces, np.int32),
                      (Material(),), source=str(path), vertex_colors=vertex_colors,
                      vertex_normals=normals, face_colors=face_colors, part_names=(path.name,))


def _vectors(data: bytes, table, offset: int, axes) -> np.ndarray:
    """(n, 3) float64 of a table's three columns ``axes``: in one pass when they are three
    consecutive fields of one type (x, y, z as PLY writers put them), else column by
    column."""
    out = np.empty((len(table), 3))
    columns = _side_by_side(data, table, offset, axes)
    if columns is not None:
        out[:] = columns
        return out
    for j, axis in enumerate(axes):
        out[:, j] = table[axis]
    return out


def _side_by_side(data: bytes, table, offset: int, names):
    """An (n, len(names)) view of a table's fields ``names`` when they are consecutive
    fields of one type, else None."""
    fields = table.dtype.fields
    kinds = {fields[name][0] for name in names}
    if len(kinds) != 1:
        return None
    kind = kinds.pop()
    at = [fields[name][1] for name in names]
    if any(b != a + kind.itemsize for a, b in zip(at, at[1:])):
        return None
    return np.ndarray((len(table), len(names)), kind, data, offset + at[0],
                      (table.dtype.itemsize, kind.itemsize))


def _triangles(data: bytes, face, offset: int):
    """(3F,) int64 vertex indices of the triangles of a face table, or None when a face has
    another number of corners. Read by ``_triangle_records`` straight from the file's bytes
    when the count is one byte and the indices four little-endian ones (``list uchar int``,
    as nearly every writer puts it), else through numpy."""
    fields = face.dtype.fields
    count_type, count_at = fields["count"][:2]
    index_type, index_at = fields["index"][:2]
    item = index_type.base
    stride = face.dtype.itemsize
    poly_vert = np.empty(3 * len(face), np.int64)
    if count_type.itemsize == 1 and item.itemsize == 4 and item.kind in "iu" and \
            item.byteorder != ">":
        # unaligned views of the records' fields: the kernel reads them where they lie
        counts = np.ndarray((len(face),), np.uint8, data, offset + count_at, (stride,))
        corners = np.ndarray((len(face), 3), np.int32, data, offset + index_at, (stride, 4))
        others = sum(over_items(_triangle_records, len(face), counts, corners, poly_vert))
        if item.kind == "u" and others == 0 and (poly_vert < 0).any():
            others = None  # indices from 2^31, read as int32: decoded again below
    else:
        others = None
    if others is None:
        others = int((face["count"] != 3).sum())
        poly_vert.reshape(-1, 3)[:] = face["index"]
    return poly_vert if others == 0 else None


@items_kernel
def _triangle_records(counts, corners, vert, lo, hi):
    """The (F, 3) ``corners`` of face records lo..hi-1 of a binary PLY (a block of
    ``over_items``) into ``vert``, row after row; returns how many of their ``counts`` are
    not 3."""
    others = 0
    for f in range(lo, hi):
        others += counts[f] != 3
        vert[3 * f] = corners[f, 0]
        vert[3 * f + 1] = corners[f, 1]
        vert[3 * f + 2] = corners[f, 2]
    return others


def _colours(data: bytes, table, offset: int):
    """(n, 4) float32 RGBA in 0..1 of a table's red, green, blue (and alpha) uchar columns;
    None without colours, False for colours of another type (trimesh's reading then)."""
    names = table.dtype.names
    if not set(COLOUR) <= set(names):
        return None
    channels = COLOUR + (("alpha",) if "alpha" in names else ())
    if any(table.dtype[c] != np.uint8 for c in channels):
        return False
    out = np.empty((len(table), 4), np.float32)
    if len(channels) == 3:
        out[:, 3] = 1.0
    columns = _side_by_side(data, table, offset, channels)
    if columns is None:
        for j, c in enumerate(channels):
            out[:, j] = table[c]
        columns = out[:, :len(channels)]
    np.divide(columns, np.float32(255.0), out=out[:, :len(channels)], dtype=np.float32)
    return out

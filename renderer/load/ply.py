"""Binary PLY triangle meshes read straight from the file's bytes.

A binary PLY whose faces are all triangles is two fixed-size tables, the vertices and the
faces, so both are read as numpy record arrays over the file's bytes (``np.frombuffer``)
and their columns taken from them: no Python step per vertex or face. Vertex positions,
normals and colours, and colours per face, become the scene's arrays as they are.

Anything else (ASCII files, faces of other sizes, list properties besides the face's
vertex indices, texture coordinates or a texture file, colours of another type, colours per
vertex and per face together, a body whose length the header does not account for) is left
to trimesh, whose reading of it ``mesh.load_mesh`` keeps with every check: ``read`` then
returns None.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..jit import parallel_kernel, prange
from ..scene import Material, make_scene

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


def read(path: Path):
    """The Scene of a binary triangle PLY, or None when the file is not one this reader
    takes (trimesh reads it then)."""
    with open(path, "rb") as fh:
        head = fh.read(MAX_HEADER)
    header = _header(head)
    if header is None:
        return None
    order, elements, body = header
    data = path.read_bytes()
    tables, offset = {}, body
    for name, count, props in elements:
        dtype = _record(order, props, name)
        if dtype is None:
            return None
        size = dtype.itemsize * count
        if offset + size > len(data):
            return None  # truncated: trimesh says how
        tables[name] = (np.frombuffer(data, dtype, count, offset), offset)
        offset += size
    if offset != len(data) or "vertex" not in tables or "face" not in tables:
        return None
    return _scene(path, data, tables["vertex"], tables["face"])


def _header(head: bytes):
    """(byte order '<' or '>', [(element, count, [(name, type or ('list', count type,
    item type))])], offset of the body), or None for an ASCII or unusual header."""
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
            order = {"binary_little_endian": "<", "binary_big_endian": ">"}.get(
                words[1] if len(words) > 1 else "")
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


def _scene(path: Path, data: bytes, vertex_table, face_table):
    vertex, face = vertex_table[0], face_table[0]
    names = vertex.dtype.names
    if not set(POSITION) <= set(names) or UV_NAMES & set(names):
        return None
    poly_vert = _triangles(data, *face_table)
    if poly_vert is None:
        return None  # polygons of other sizes: trimesh triangulates them
    vertex_colors = _colours(data, *vertex_table)
    face_colors = _colours(data, *face_table)
    if vertex_colors is False or face_colors is False or (
            vertex_colors is not None and face_colors is not None):
        return None
    positions = _vectors(data, *vertex_table, POSITION)
    normals = None
    if set(NORMAL) <= set(names):
        normals = _vectors(data, *vertex_table, NORMAL)
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            normals = np.where(length > 0, normals / length, (0.0, 0.0, 1.0))
    n_faces = len(face)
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
        others = _triangle_records(counts, corners, poly_vert)
        if item.kind == "u" and others == 0 and (poly_vert < 0).any():
            others = None  # indices from 2^31, read as int32: decoded again below
    else:
        others = None
    if others is None:
        others = int((face["count"] != 3).sum())
        poly_vert.reshape(-1, 3)[:] = face["index"]
    return poly_vert if others == 0 else None


@parallel_kernel
def _triangle_records(counts, corners, vert):
    """The (F, 3) ``corners`` of the face records of a binary PLY into ``vert``, row after
    row; returns how many of the records' ``counts`` are not 3."""
    others = 0
    for f in prange(corners.shape[0]):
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

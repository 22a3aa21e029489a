"""glTF 2.0 accessors read into numpy arrays (glTF 2.0, "Accessors", "Sparse Accessors").

An accessor is ``count`` elements of a type (SCALAR, VEC2..4, MAT2..4) of one component type
(signed or unsigned 8-, 16- or 32-bit integers, or 32-bit floats), laid out in a buffer view
from a byte offset, ``byteStride`` bytes apart (tightly packed when the view gives none). The
reader makes a numpy view of the buffer's bytes for it (strided when the elements are not
packed), never a Python loop over elements, and:

- reads a normalised integer accessor as floats: c / (2^b - 1) unsigned, max(c / (2^(b-1) - 1),
  -1) signed, as the specification's "Animations" table and KHR_mesh_quantization say;
- applies a sparse accessor's substitutions (its indices and values, each from a buffer view)
  on a copy of its base data, or on zeros when it has no buffer view;
- pads the columns of MAT2 / MAT3 matrices of 1- and 2-byte components to 4 bytes, as the
  specification's data alignment rule lays them out.

Any component type is accepted for any attribute (KHR_mesh_quantization stores positions,
normals and texture coordinates as 8- and 16-bit integers); the node transforms that undo the
quantisation are applied by the loader as for any other mesh. Every offset and length is
checked against the data before a view is made, so a malformed file is refused with a
:class:`AccessorError` naming the accessor instead of reading outside its buffer.
"""
from __future__ import annotations

import numpy as np

COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
DTYPES = {5120: np.dtype("<i1"), 5121: np.dtype("<u1"), 5122: np.dtype("<i2"),
          5123: np.dtype("<u2"), 5125: np.dtype("<u4"), 5126: np.dtype("<f4")}
#: component types sparse indices may have
INDEX_TYPES = (5121, 5123, 5125)


class AccessorError(ValueError):
    """An accessor the data cannot hold; the message names it."""


def is_index(i, items) -> bool:
    """Whether ``i`` is an index of the JSON list ``items`` (a whole number, not a boolean)."""
    return isinstance(i, int) and not isinstance(i, bool) and 0 <= i < len(items)


def element(items: list, i, kind: str, missing: str, error=None) -> dict:
    """``items[i]``, a JSON object of the kind ``kind`` ("accessor", "material"), raising
    ``error`` (AccessorError by default) with ``missing`` when ``i`` is not an index of
    ``items``, or saying that it is not an object."""
    error = error or AccessorError
    if not is_index(i, items):
        raise error(missing)
    item = items[i]
    if not isinstance(item, dict):
        raise error(f"{kind} {i} is not an object")
    return item


def _whole(value, what) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or value < 0:
        raise AccessorError(f"{what} is {value!r}, not a whole number")
    return value


class Accessors:
    """The accessors of one glTF document over its buffers' bytes.

    doc : the parsed JSON; buffers : one bytes-like object per buffer (the GLB's binary
    chunk, an external file's bytes, a decoded data URI). ``read(i)`` gives accessor i as
    stored, ``floats(i)`` as float32 with normalisation applied; both are kept, so accessors
    shared by several primitives or nodes are read once.
    """

    def __init__(self, doc: dict, buffers: list):
        self.doc = doc
        self.buffers = [memoryview(b).cast("B") for b in buffers]
        self.accessors = doc.get("accessors") or []
        self.views = doc.get("bufferViews") or []
        if not isinstance(self.accessors, list) or not isinstance(self.views, list):
            raise AccessorError("'accessors' and 'bufferViews' must be lists")
        self._raw: dict = {}
        self._floats: dict = {}

    # ---- the pieces of an accessor ----------------------------------------------------

    def accessor(self, i) -> dict:
        return element(self.accessors, i, "accessor",
                       f"accessor {i!r} does not exist (there are {len(self.accessors)})")

    def view_bytes(self, v, what: str = "an image"):
        """(bytes of buffer view v, its byteStride or None)."""
        view = element(self.views, v, "buffer view",
                       f"{what} refers to buffer view {v!r}, but there are {len(self.views)}")
        b = view.get("buffer")
        if not is_index(b, self.buffers):
            raise AccessorError(f"buffer view {v} refers to buffer {b!r}, but there are "
                                f"{len(self.buffers)}")
        offset = _whole(view.get("byteOffset", 0), f"buffer view {v} byteOffset")
        length = _whole(view.get("byteLength"), f"buffer view {v} byteLength")
        data = self.buffers[b]
        if offset + length > len(data):
            raise AccessorError(f"buffer view {v} ends at byte {offset + length}, beyond the "
                                f"{len(data)} bytes of buffer {b}")
        stride = view.get("byteStride")
        if stride is not None:
            stride = _whole(stride, f"buffer view {v} byteStride")
            if stride == 0:
                stride = None
        return data[offset:offset + length], stride

    @staticmethod
    def _layout(kind, ctype, what: str):
        """(components, numpy dtype, element bytes, column padding: (columns, rows, column
        bytes) or None)."""
        if kind not in COMPONENTS or ctype not in DTYPES:
            raise AccessorError(f"{what} has type {kind!r} and componentType {ctype!r}")
        n = COMPONENTS[kind]
        dtype = DTYPES[ctype]
        pad = None
        if kind in ("MAT2", "MAT3") and dtype.itemsize < 4:
            rows = 2 if kind == "MAT2" else 3
            column = rows * dtype.itemsize
            if column % 4:
                column += 4 - column % 4
                pad = (rows, rows, column)
        element = n * dtype.itemsize if pad is None else pad[0] * pad[2]
        return n, dtype, element, pad

    def _strided(self, data, offset, count, n, dtype, element, stride, pad, what):
        """(count, n) view of ``count`` elements from ``offset`` of ``data``."""
        step = element if stride is None else stride
        if stride is not None and stride < element:
            raise AccessorError(f"{what}: byteStride {stride} is less than its element's "
                                f"{element} bytes")
        need = offset + (step * (count - 1) + element if count else 0)
        if need > len(data):
            raise AccessorError(f"{what} needs {need} bytes of its buffer view, which holds "
                                f"{len(data)}")
        if count == 0:
            return np.zeros((0, n), dtype)
        buf = np.frombuffer(data, np.uint8)
        if pad is None:
            if step == element:
                return np.frombuffer(data, dtype, count * n, offset).reshape(count, n)
            return np.ndarray((count, n), dtype, buf, offset, (step, dtype.itemsize))
        rows, cols, column = pad
        # column-major, each column padded to ``column`` bytes: the padding is skipped
        m = np.ndarray((count, cols, rows), dtype, buf, offset,
                       (step, column, dtype.itemsize))
        return m.reshape(count, cols * rows)

    # ---- reading ----------------------------------------------------------------------

    def read(self, i) -> np.ndarray:
        """(count, components) accessor i in its own component type (read-only when it is
        a view of the buffer)."""
        if i in self._raw:
            return self._raw[i]
        acc = self.accessor(i)
        what = f"accessor {i}"
        n, dtype, element, pad = self._layout(acc.get("type"), acc.get("componentType"), what)
        count = _whole(acc.get("count"), f"{what} count")
        if count == 0:
            raise AccessorError(f"{what} has no elements (count 0)")
        offset = _whole(acc.get("byteOffset", 0), f"{what} byteOffset")
        if acc.get("bufferView") is None:
            if offset:
                raise AccessorError(f"{what} has a byteOffset but no buffer view")
            out = np.zeros((count, n), dtype)
        else:
            data, stride = self.view_bytes(acc["bufferView"], what)
            out = self._strided(data, offset, count, n, dtype, element, stride, pad, what)
        sparse = acc.get("sparse")
        if sparse is not None:
            # on a copy of the view's data, or on the zeros an accessor without one has
            out = self._sparse(out, sparse, count, n, dtype, what)
        self._raw[i] = out
        return out

    def _sparse(self, base, sparse, count, n, dtype, what) -> np.ndarray:
        """A copy of ``base`` with the sparse accessor's values at its indices."""
        if not isinstance(sparse, dict):
            raise AccessorError(f"{what}: 'sparse' is not an object")
        k = _whole(sparse.get("count"), f"{what} sparse count")
        if k == 0:
            raise AccessorError(f"{what}: sparse count is 0")
        if k > count:
            raise AccessorError(f"{what}: {k} sparse substitutions for {count} elements")
        idx, val = sparse.get("indices"), sparse.get("values")
        if not isinstance(idx, dict) or not isinstance(val, dict):
            raise AccessorError(f"{what}: sparse indices and values must be objects")
        itype = idx.get("componentType")
        if itype not in INDEX_TYPES:
            raise AccessorError(f"{what}: sparse indices have componentType {itype!r} "
                                "(5121, 5123 or 5125)")
        data, _ = self.view_bytes(idx.get("bufferView"), f"{what} sparse indices")
        ioff = _whole(idx.get("byteOffset", 0), f"{what} sparse indices byteOffset")
        idt = DTYPES[itype]
        indices = self._strided(data, ioff, k, 1, idt, idt.itemsize, None, None,
                                f"{what} sparse indices")[:, 0]
        if int(indices.max()) >= count:
            raise AccessorError(f"{what}: a sparse index is {int(indices.max())}, beyond its "
                                f"{count} elements")
        data, _ = self.view_bytes(val.get("bufferView"), f"{what} sparse values")
        voff = _whole(val.get("byteOffset", 0), f"{what} sparse values byteOffset")
        values = self._strided(data, voff, k, n, dtype, n * dtype.itemsize, None, None,
                               f"{what} sparse values")
        out = np.array(base, dtype, copy=True)
        out[indices.astype(np.int64)] = values
        return out

    def floats(self, i) -> np.ndarray:
        """(count, components) float32 of accessor i: floats as they are, integers as
        numbers, or normalised to 0..1 (unsigned) or -1..1 (signed) when the accessor says
        ``normalized``."""
        if i in self._floats:
            return self._floats[i]
        raw = self.read(i)
        acc = self.accessor(i)
        if raw.dtype == np.float32:
            out = raw
        elif acc.get("normalized") is True:
            out = normalised(raw)
        else:
            out = raw.astype(np.float32)
        self._floats[i] = out
        return out

    def indices(self, i) -> np.ndarray:
        """(count,) accessor i as vertex indices: an unsigned integer SCALAR accessor."""
        acc = self.accessor(i)
        if acc.get("type") != "SCALAR" or acc.get("componentType") not in INDEX_TYPES:
            raise AccessorError(f"accessor {i} is used as indices but has type "
                                f"{acc.get('type')!r} and componentType "
                                f"{acc.get('componentType')!r} (unsigned SCALAR)")
        return self.read(i)[:, 0]


def normalised(raw: np.ndarray) -> np.ndarray:
    """float32 of normalised integers (glTF 2.0's conversion; 32-bit ones as well)."""
    info = np.iinfo(raw.dtype)
    if info.min < 0:
        return np.maximum(raw.astype(np.float32) / np.float32(info.max), np.float32(-1.0))
    return raw.astype(np.float32) / np.float32(info.max)

"""Small glTF 2.0 files made in the tests: buffers, views, accessors (sparse, normalised,
strided), images, samplers, textures, materials, meshes and nodes, written as .gltf (data
URIs) or .glb."""
from __future__ import annotations

import base64
import io
import json
import struct

import numpy as np

CTYPES = {np.dtype("int8"): 5120, np.dtype("uint8"): 5121, np.dtype("int16"): 5122,
          np.dtype("uint16"): 5123, np.dtype("uint32"): 5125, np.dtype("float32"): 5126}
KINDS = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4"}


class Gltf:
    """A glTF document under construction; each add_* returns the new item's index."""

    def __init__(self):
        self.doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": []}],
                    "nodes": [], "meshes": [], "accessors": [], "bufferViews": [],
                    "buffers": []}
        self.data = bytearray()

    def _add(self, key, item) -> int:
        self.doc.setdefault(key, []).append(item)
        return len(self.doc[key]) - 1

    def view(self, data: bytes, stride: int | None = None) -> int:
        self.data += b"\0" * (-len(self.data) % 4)
        v = {"buffer": 0, "byteOffset": len(self.data), "byteLength": len(data)}
        if stride:
            v["byteStride"] = stride
        self.data += data
        return self._add("bufferViews", v)

    def accessor(self, array, normalized: bool = False, view: int | None = None,
                 byte_offset: int = 0, count: int | None = None, kind: str | None = None,
                 ctype: int | None = None, sparse: dict | None = None, bounds=False) -> int:
        """An accessor of ``array`` ((n,) or (n, k)), in a view of its own unless ``view``
        is given (then ``count``, ``kind`` and ``ctype`` describe it)."""
        a = None if array is None else np.asarray(array)
        if a is not None:
            a2 = a.reshape(len(a), -1)
            kind = kind or KINDS[a2.shape[1]]
            ctype = ctype or CTYPES[a.dtype]
            count = count if count is not None else len(a)
            if view is None:
                view = self.view(np.ascontiguousarray(a).tobytes())
        acc = {"componentType": ctype, "count": count, "type": kind}
        if view is not None:
            acc["bufferView"] = view
        if byte_offset:
            acc["byteOffset"] = byte_offset
        if normalized:
            acc["normalized"] = True
        if sparse is not None:
            acc["sparse"] = sparse
        if bounds and a is not None:
            acc["min"] = a2.min(axis=0).tolist()
            acc["max"] = a2.max(axis=0).tolist()
        return self._add("accessors", acc)

    def sparse(self, indices, values) -> dict:
        """The ``sparse`` object of substitutions ``values`` at ``indices``."""
        i = np.asarray(indices)
        v = np.asarray(values)
        return {"count": len(i),
                "indices": {"bufferView": self.view(i.tobytes()), "componentType": CTYPES[i.dtype]},
                "values": {"bufferView": self.view(np.ascontiguousarray(v).tobytes())}}

    def image(self, rgba) -> int:
        from PIL import Image

        png = io.BytesIO()
        Image.fromarray(np.asarray(rgba, np.uint8)).save(png, format="PNG")
        return self._add("images", {"bufferView": self.view(png.getvalue()),
                                    "mimeType": "image/png"})

    def texture(self, image: int, sampler: dict | None = None) -> int:
        t = {"source": image}
        if sampler is not None:
            t["sampler"] = self._add("samplers", sampler)
        return self._add("textures", t)

    def material(self, **m) -> int:
        return self._add("materials", m)

    def mesh(self, *primitives) -> int:
        return self._add("meshes", {"primitives": list(primitives)})

    def node(self, root: bool = True, **n) -> int:
        i = self._add("nodes", n)
        if root:
            self.doc["scenes"][0]["nodes"].append(i)
        return i

    def quad(self, x0=0.0, y0=0.0, size=1.0, z=0.0, material=None, uv=True, flip=False,
             **attributes) -> dict:
        """A primitive of a square in the plane z, facing +z (or -z with ``flip``), with
        texture coordinates (0, 0) at its top left, as glTF's v runs down."""
        p = np.array([[x0, y0, z], [x0 + size, y0, z], [x0 + size, y0 + size, z],
                      [x0, y0 + size, z]], np.float32)
        index = np.array([0, 1, 2, 0, 2, 3] if not flip else [0, 2, 1, 0, 3, 2], np.uint16)
        attrs = {"POSITION": self.accessor(p, bounds=True)}
        if uv:
            attrs["TEXCOORD_0"] = self.accessor(np.array([[0, 1], [1, 1], [1, 0], [0, 0]],
                                                         np.float32))
        attrs.update(attributes)
        prim = {"attributes": attrs, "indices": self.accessor(index)}
        if material is not None:
            prim["material"] = material
        return prim

    # ---- writing ----------------------------------------------------------------------

    def _finish(self, uri: bool) -> dict:
        doc = json.loads(json.dumps(self.doc))
        doc = {k: v for k, v in doc.items() if v != [] or k in ("scenes", "nodes")}
        buf = {"byteLength": len(self.data)}
        if uri:
            buf["uri"] = ("data:application/octet-stream;base64,"
                          + base64.b64encode(bytes(self.data)).decode())
        doc["buffers"] = [buf]
        return doc

    def gltf(self, path) -> None:
        path.write_text(json.dumps(self._finish(True)))

    def glb(self, path) -> None:
        text = json.dumps(self._finish(False)).encode()
        text += b" " * (-len(text) % 4)
        data = bytes(self.data) + b"\0" * (-len(self.data) % 4)
        body = struct.pack("<II", len(text), 0x4E4F534A) + text + \
            struct.pack("<II", len(data), 0x004E4942) + data
        path.write_bytes(struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body)

"""glTF 2.0 (.gltf, .glb) checked here and read by our own reader (``gltf``); PLY, STL and OFF
through trimesh, placed node by node (binary triangle PLY and binary STL, once checked here,
by our own readers in ``ply`` and ``stl``).

trimesh is imported only here and only when such a file is loaded, so the built-in scenes,
OBJ and glTF files do not pay for it. trimesh gives a scene graph; each node that carries
geometry becomes one part, its vertices moved by the node's world matrix. A matrix with a
negative determinant mirrors the mesh, which turns counter-clockwise faces clockwise: such
faces are reversed here so that every face stays counter-clockwise seen from outside, and
normals go through the inverse transpose, which mirrors them too. A trimesh object given to
the Python API (``from_trimesh``) is converted the same way, its PBR materials approximated
as ``gltf_material.vrml_fields`` says, in VRML's display colours.

A glTF file's JSON is read here and every buffer and image URI checked before anything else:
only ``data:`` URIs and relative paths inside the file's folder are allowed, so loading a
scene never reaches the network or other folders; and every declared size is checked against
the data it claims.
"""
from __future__ import annotations

import json
import mmap
import os
import re
import struct
import urllib.parse
import warnings
from pathlib import Path, PureWindowsPath

import numpy as np

from ..kernels import geometry
from ..errors import SceneError
from ..model.scene import Material, SceneWarning, Texture, make_scene, unique_part_names

FORMATS = {".gltf": "glTF", ".glb": "glb", ".ply": "PLY", ".stl": "STL", ".off": "OFF"}

#: vertices of a mesh below which numpy checks it (a kernel's start costs more)
SMALL_MESH = 1 << 16
#: a .glb at least this long is mapped into memory rather than read into a copy
MAP_BYTES = 1 << 22


def load_mesh(path, own_readers: bool = True, folder=None) -> "Scene":
    """Read a glTF/glb/PLY/STL/OFF file into a Scene, one part per placed node.

    glTF is read by :mod:`.gltf` once its JSON, URIs and sizes are checked here. For the
    formats trimesh reads, normals are kept only where the file gives them; when some parts
    have them, the others get the area-weighted normals of their faces
    (``geometry.vertex_normals``).

    Binary triangle PLY and binary STL are read by our own readers (:mod:`.ply`,
    :mod:`.stl`) unless ``own_readers`` is False (trimesh reads everything then, which the
    tests compare with). ``folder`` is where a glTF's relative files are (its own folder
    when None; a scene read from standard input has none of its own).

    Raises SceneError for unsafe URIs, truncated or malformed files and empty scenes.
    """
    path = Path(path)
    ext = path.suffix.lower()
    fmt = FORMATS[ext]
    source = str(path)
    sources = [str(path)]
    folder = Path(folder) if folder is not None else path.parent
    if ext in (".glb", ".gltf"):
        from . import gltf

        if ext == ".glb":
            doc, bin_chunk = _glb_json(path)
        else:
            doc, bin_chunk = _gltf_json(path), None
        gltf.check_required(path, doc)
        sources += _check_gltf(path, doc, None if bin_chunk is None else len(bin_chunk),
                               folder)
        return gltf.load(path, doc, bin_chunk, folder).with_labels(sources=tuple(sources))
    if ext == ".stl":
        source = _check_stl(path)
    elif ext == ".off":
        source = _check_off(path)
    elif ext == ".ply":
        _check_ply(path)
    fast = None
    if not own_readers:
        pass
    elif ext == ".ply":
        from . import ply

        fast = ply.read(path)
    elif ext == ".stl" and source == str(path):
        from . import stl

        fast = stl.read(path)
    if fast is not None:
        return fast.with_labels(sources=tuple(sources))

    import trimesh  # here, not at module level: built-in scenes must not pay for it

    # numpy's floating-point warnings from inside trimesh would reach the user as
    # "render: warning: invalid value encountered in ..." about no line of any file
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            loaded = trimesh.load_scene(source, file_type=ext[1:], process=False,
                                        resolver=trimesh.resolvers.FilePathResolver(
                                            str(folder)))
        except SceneError:
            raise
        except Exception as exc:  # trimesh raises anything from KeyError to struct.error
            raise SceneError(path, f"truncated or malformed {fmt}: {_describe(exc)}") from None
        try:
            return _to_scene(path, loaded, trimesh).with_labels(sources=tuple(sources))
        except SceneError:
            raise
        except Exception as exc:
            raise SceneError(path, f"malformed {fmt}: {_describe(exc)}") from None


def from_trimesh(obj, name: str = "trimesh") -> "Scene":
    """A Scene from a ``trimesh.Trimesh`` or ``trimesh.Scene`` in memory, placed node by
    node exactly as a file of the same geometry is (the Python API's ``vrender.load``)."""
    import trimesh

    if isinstance(obj, trimesh.Trimesh):
        obj = trimesh.Scene(obj)
    if not isinstance(obj, trimesh.Scene):
        raise SceneError(name, f"a {type(obj).__name__} is not a trimesh.Trimesh or "
                               "trimesh.Scene")
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        scene = _to_scene(Path(name), obj, trimesh)
    # an object in memory has no file format to tell its convention: its coordinates are
    # taken as they are (the same as an STL file of it); up_axis= turns them
    return scene.replace(up_axis="+z", up_reason="a trimesh object has no file format to "
                                                  "say; its coordinates are taken as they are")


# ------------------------------------------------------------------------- glTF checks

def _glb_json(path: Path):
    """The JSON chunk of a .glb and its BIN chunk (a memoryview of the file's bytes, None
    without one), after checking the 12-byte header and that every chunk lies inside the
    declared length."""
    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        if size >= MAP_BYTES:
            # the accessors are views of the file's pages, not of a copy of them
            data = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
        else:
            data = fh.read()
    head = data[:20]
    if len(head) < 12:
        raise SceneError(path, f"truncated glb: {len(head)} bytes, the header alone needs 12")
    magic, version, length = struct.unpack("<4sII", head[:12])
    if magic != b"glTF":
        raise SceneError(path, f"not a glb file (starts with {magic!r}, not b'glTF')")
    if version != 2:
        raise SceneError(path, f"glb version {version} is not supported (only glTF 2.0)")
    if length > size:
        raise SceneError(path, f"truncated glb: header says {length} bytes, file has {size}")
    if len(head) < 20:
        raise SceneError(path, "truncated glb: no JSON chunk after the header")
    chunk_len, chunk_type = struct.unpack("<II", head[12:20])
    if chunk_type != 0x4E4F534A:
        raise SceneError(path, "malformed glb: the first chunk is not JSON")
    if 20 + chunk_len > length:
        raise SceneError(path, f"truncated glb: JSON chunk says {chunk_len} bytes, "
                               f"{length - 20} remain")
    text = data[20:20 + chunk_len]
    # the chunks after the JSON: each header must fit, and its length stay in the file
    view = memoryview(data)
    bin_chunk, offset, index = None, 20 + chunk_len, 1
    while offset < length:
        if offset + 8 > length:
            raise SceneError(path, f"truncated glb: chunk {index} has no complete header")
        chunk_len, chunk_type = struct.unpack("<II", data[offset:offset + 8])
        if offset + 8 + chunk_len > length:
            raise SceneError(path, f"truncated glb: chunk {index} says {chunk_len} bytes, "
                                   f"{length - offset - 8} remain")
        if chunk_type == 0x004E4942 and bin_chunk is None:
            bin_chunk = view[offset + 8:offset + 8 + chunk_len]
        offset += 8 + chunk_len
        index += 1
    return _parse_json(path, text), bin_chunk


def _gltf_json(path: Path) -> dict:
    try:
        text = path.read_bytes()
    except OSError as exc:
        raise SceneError(path, f"cannot read: {exc.strerror or exc}") from None
    return _parse_json(path, text)


def _parse_json(path, text: bytes) -> dict:
    try:
        doc = json.loads(text.decode("utf-8-sig"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SceneError(path, f"truncated or malformed glTF: {_describe(exc)}") from None
    if not isinstance(doc, dict):
        raise SceneError(path, "malformed glTF: the JSON is not an object")
    version = str((doc.get("asset") or {}).get("version", ""))
    if not version.startswith("2"):
        raise SceneError(path, f"glTF version {version or '?'} is not supported (only 2.0)")
    return doc


def _check_gltf(path: Path, doc: dict, bin_length: int | None, folder=None) -> list:
    """Refuse URIs that leave the file's folder (``folder``, by default the one it is in) and
    extensions whose data trimesh cannot read, and declared sizes that the data does not have
    (``bin_length``: the glb's BIN chunk). Returns the external files the glTF refers to
    (buffers and images beside it)."""
    files = []
    folder = Path(folder if folder is not None else path.parent).resolve()
    for kind in ("buffers", "images"):
        items = doc.get(kind) or []
        if not isinstance(items, list):
            raise SceneError(path, f"malformed glTF: '{kind}' is not a list")
        for i, item in enumerate(items):
            uri = item.get("uri") if isinstance(item, dict) else None
            if uri is None:
                continue
            what = f"{kind[:-1]} {i}"
            if not isinstance(uri, str):
                raise SceneError(path, f"malformed glTF: {what} has a non-text uri")
            if uri.startswith("data:"):
                continue
            parts = urllib.parse.urlsplit(uri)
            if parts.scheme or parts.netloc:
                raise SceneError(path, f"{what} refers to {uri!r}: URLs are not fetched, only "
                                       "files beside the scene")
            rel = urllib.parse.unquote(parts.path)
            if rel.startswith(("/", "\\")) or PureWindowsPath(rel).drive or os.path.isabs(rel):
                raise SceneError(path, f"{what} refers to the absolute path {uri!r}; only "
                                       "relative paths inside the scene's folder are read")
            target = (folder / rel).resolve()
            if not target.is_relative_to(folder):
                raise SceneError(path, f"{what} refers to {uri!r}, outside the scene's folder")
            if not target.is_file():
                if kind == "buffers":
                    raise SceneError(path, f"{what}: file {rel!r} not found")
                warnings.warn(f"{path}: image file {rel!r} not found; rendering without it",
                              SceneWarning, stacklevel=4)
            else:
                files.append(str(target))
    _check_sizes(path, doc, bin_length, folder)
    return files


_COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_COMPONENT_BYTES = {5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4}


def _check_sizes(path: Path, doc: dict, bin_length: int | None, folder: Path) -> None:
    """Every accessor inside its buffer view, every view inside its buffer, every buffer no
    longer than its data: a file cannot make the reader allocate what it does not hold."""
    def whole(value, what):
        if not isinstance(value, int) or isinstance(value, bool) or value < 0:
            raise SceneError(path, f"malformed glTF: {what} is {value!r}, not a count of bytes")
        return value

    buffers = []
    for i, buf in enumerate(doc.get("buffers") or []):
        if not isinstance(buf, dict):
            raise SceneError(path, f"malformed glTF: buffer {i} is not an object")
        declared = whole(buf.get("byteLength"), f"buffer {i} byteLength")
        uri = buf.get("uri")
        if uri is None:
            have = bin_length if i == 0 else None
            if have is None:
                raise SceneError(path, f"malformed glTF: buffer {i} has no uri and no "
                                       "binary chunk")
        elif uri.startswith("data:"):
            have = _data_uri_length(uri)
        else:
            rel = urllib.parse.unquote(urllib.parse.urlsplit(uri).path)
            have = (folder / rel).stat().st_size
        if have is not None and have < declared:
            raise SceneError(path, f"truncated glTF: buffer {i} holds {have} bytes, the file "
                                   f"declares {declared}")
        buffers.append(declared)
    views = []
    for i, view in enumerate(doc.get("bufferViews") or []):
        if not isinstance(view, dict):
            raise SceneError(path, f"malformed glTF: buffer view {i} is not an object")
        b = view.get("buffer")
        if not isinstance(b, int) or not 0 <= b < len(buffers):
            raise SceneError(path, f"malformed glTF: buffer view {i} refers to buffer {b!r}, "
                                   f"but there are {len(buffers)}")
        offset = whole(view.get("byteOffset", 0), f"buffer view {i} byteOffset")
        length = whole(view.get("byteLength"), f"buffer view {i} byteLength")
        if offset + length > buffers[b]:
            raise SceneError(path, f"malformed glTF: buffer view {i} ends at byte "
                                   f"{offset + length}, beyond the {buffers[b]} of buffer {b}")
        views.append((length, view.get("byteStride")))
    for i, acc in enumerate(doc.get("accessors") or []):
        if not isinstance(acc, dict):
            raise SceneError(path, f"malformed glTF: accessor {i} is not an object")
        count = whole(acc.get("count"), f"accessor {i} count")
        v = acc.get("bufferView")
        if v is None or count == 0:
            continue  # all zeros, or sparse only: nothing is read from a view
        if not isinstance(v, int) or not 0 <= v < len(views):
            raise SceneError(path, f"malformed glTF: accessor {i} refers to buffer view {v!r}, "
                                   f"but there are {len(views)}")
        kind, ctype = acc.get("type"), acc.get("componentType")
        if kind not in _COMPONENTS or ctype not in _COMPONENT_BYTES:
            raise SceneError(path, f"malformed glTF: accessor {i} has type {kind!r} and "
                                   f"componentType {ctype!r}")
        element = _COMPONENTS[kind] * _COMPONENT_BYTES[ctype]
        length, stride = views[v]
        stride = stride if isinstance(stride, int) and stride > 0 else element
        need = whole(acc.get("byteOffset", 0), f"accessor {i} byteOffset") \
            + stride * (count - 1) + element
        if need > length:
            raise SceneError(path, f"malformed glTF: accessor {i} declares {count} {kind} "
                                   f"elements ({need} bytes), but its buffer view holds "
                                   f"{length}")


def _data_uri_length(uri: str) -> int | None:
    """Bytes a base64 data URI decodes to (None when it is not base64)."""
    head, _, body = uri.partition(",")
    if not head.endswith(";base64"):
        return None
    body = body.strip()
    return len(body) * 3 // 4 - body[-2:].count("=")


def _check_stl(path: Path) -> str:
    """A binary STL must be exactly as long as its triangle count says; an ASCII one is read
    from text decoded here (trimesh's guessing of other encodings needs a package we do not
    install). Returns what trimesh should read: the path, or a file object."""
    import io

    size = path.stat().st_size
    with open(path, "rb") as fh:
        head = fh.read(84)
    count = struct.unpack("<I", head[80:84])[0] if len(head) == 84 else None
    if count is not None and size == 84 + 50 * count:
        return str(path)
    raw = path.read_bytes()
    if raw.lstrip()[:5].lower() == b"solid" and b"\0" not in raw:
        text = raw.decode("utf-8", errors="replace")
        if "endsolid" not in text[-4096:].lower():
            # trimesh reads a cut ASCII file as whatever facets are complete, or nothing
            raise SceneError(path, "truncated ASCII STL: it does not end with 'endsolid'")
        return io.BytesIO(text.encode("utf-8"))
    if count is None:
        raise SceneError(path, f"truncated STL: {size} bytes, the binary header alone "
                               "needs 84")
    raise SceneError(path, f"truncated or malformed binary STL: the header says {count} "
                           f"triangles ({84 + 50 * count} bytes), the file has {size} bytes")


def _check_ply(path: Path) -> None:
    """The PLY header, and for an ASCII file as many data lines as its elements declare:
    trimesh reads a cut ASCII file as a point cloud and a cut header as an IndexError."""
    with open(path, "rb") as fh:
        head = fh.read(1 << 16)
    if not (head.startswith(b"ply") and head[3:4] in (b"\n", b"\r")):
        raise SceneError(path, f"not a PLY file (starts with {head[:8]!r}, not b'ply')")
    end = head.find(b"end_header")
    if end < 0:
        raise SceneError(path, "truncated PLY: the header has no 'end_header' line"
                         if len(head) < 1 << 16 else "malformed PLY: header beyond 64 KiB")
    fmt, elements = None, []
    for line in head[:end].decode("ascii", errors="replace").splitlines():
        words = line.split()
        if words[:1] == ["format"] and len(words) >= 2:
            fmt = words[1]
        elif words[:1] == ["element"]:
            try:
                elements.append((words[1], int(words[2])))
            except (IndexError, ValueError):
                raise SceneError(path, f"malformed PLY header line {line.strip()[:40]!r}") \
                    from None
    if fmt is None:
        raise SceneError(path, "malformed PLY: the header has no 'format' line")
    if fmt != "ascii":
        return  # trimesh checks a binary body's length against the header
    rows = sum(n for _, n in elements)
    with open(path, "rb") as fh:
        fh.seek(end)
        fh.readline()  # the rest of the end_header line
        lines = sum(1 for line in fh if line.strip())
    if lines < rows:
        declared = ", ".join(f"{n} {name}" for name, n in elements)
        raise SceneError(path, f"truncated ASCII PLY: the header declares {declared} rows, "
                               f"the file has {lines} data lines")


_OFF_HEADER = re.compile(r"(ST)?C?N?OFF")


def _check_off(path: Path):
    """The structure of an OFF file, which trimesh reads without telling what is wrong or
    with faces of fewer than three vertices silently left out: the header keyword, the
    counts, enough vertex and face lines, and every face's size and indices. Returns the
    decoded text for trimesh, as a file object."""
    import io

    raw = path.read_bytes()
    text = raw.decode("utf-8", errors="replace")
    lines = []
    for number, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].split()
        if line:
            lines.append((number, line))
    if not lines:
        raise SceneError(path, "empty OFF file")
    number, first = lines[0]
    keyword = first[0]
    if not _OFF_HEADER.fullmatch(keyword):
        if keyword.endswith("OFF"):
            raise SceneError(path, f"line {number}: OFF variant '{keyword}' is not supported "
                                   "(only OFF, COFF, NOFF, CNOFF and STOFF)")
        raise SceneError(path, f"not an OFF file (line {number} starts with {keyword[:20]!r}, "
                               "not 'OFF')")
    if len(first) > 1 and first[1] == "BINARY":
        raise SceneError(path, "binary OFF files are not supported")
    counts = first[1:] if len(first) > 1 else None
    rest = lines[1:]
    if counts is None:
        if not rest:
            raise SceneError(path, "truncated OFF: no vertex and face counts")
        number, counts = rest[0]
        rest = rest[1:]
    try:
        n_vert, n_face = int(counts[0]), int(counts[1])
        if n_vert < 0 or n_face < 0:
            raise ValueError
    except (ValueError, IndexError):
        raise SceneError(path, f"line {number}: expected the vertex and face counts, got "
                               f"{' '.join(counts)[:40]!r}") from None
    if len(rest) < n_vert + n_face:
        have_v = min(len(rest), n_vert)
        raise SceneError(path, f"truncated OFF: the header says {n_vert} vertices and "
                               f"{n_face} faces, the file has {have_v} vertex and "
                               f"{len(rest) - have_v} face line(s)")
    for number, line in rest[n_vert:n_vert + n_face]:
        try:
            size = int(line[0])
            idx = [int(t) for t in line[1:size + 1]]
        except ValueError:
            raise SceneError(path, f"line {number}: malformed face {' '.join(line)[:40]!r}") \
                from None
        if size < 3:
            raise SceneError(path, f"line {number}: a face needs at least 3 vertices, this one "
                                   f"has {size}")
        if len(idx) < size:
            raise SceneError(path, f"line {number}: the face says {size} vertices but lists "
                                   f"{len(idx)}")
        bad = [i for i in idx if not 0 <= i < n_vert]
        if bad:
            raise SceneError(path, f"line {number}: a face refers to vertex {bad[0]}, but the "
                                   f"{n_vert} vertices are numbered 0 to {n_vert - 1}")
    return io.BytesIO(text.encode("utf-8"))


# ------------------------------------------------------------------------- conversion

def _to_scene(path: Path, loaded, trimesh):
    graph = loaded.graph
    positions, normals, colors, uvs = [], [], [], []
    verts, face_mat, part_sizes, part_names = [], [], [], []
    materials: list[Material] = []
    material_index: dict = {}
    textures: dict = {}
    skipped = 0
    offset = 0
    any_normals = any_colors = any_uv = any_face_colors = False
    face_colors = []
    per_part = []
    for node in graph.nodes_geometry:
        matrix, geom_name = graph[node]
        geo = loaded.geometry.get(geom_name)
        if not isinstance(geo, trimesh.Trimesh) or len(geo.faces) == 0:
            skipped += 1
            continue
        _check_ply_faces(path, geo)
        matrix = np.asarray(matrix, np.float64)
        linear, shift = matrix[:3, :3], matrix[:3, 3]
        v = np.ascontiguousarray(geo.vertices, np.float64)
        # one pass over a large mesh; numpy's two are quicker than a kernel's start for a small
        if len(v) >= SMALL_MESH:
            k = geometry.point_box(v)[2]
        else:
            k = -1 if np.isfinite(v).all() else int(np.argmax(~np.isfinite(v).all(axis=1)))
        if k >= 0:
            # before the transform, which would turn an inf into NaNs in the other axes
            axis = int(np.argmax(~np.isfinite(v[k])))
            raise SceneError(path, f"vertex {k} (counting from 0) of mesh {geom_name!r} has a "
                                   f"non-finite coordinate ({'xyz'[axis]} = {v[k, axis]})")
        if not (np.array_equal(linear, np.eye(3)) and not shift.any()):
            v = v @ linear.T + shift  # a node's placement; most single-mesh files have none
        f = np.asarray(geo.faces, np.int64)
        if np.linalg.det(linear) < 0:
            f = f[:, ::-1]
        vn = None
        if "vertex_normals" in geo._cache.cache:
            vn = np.asarray(geo._cache.cache["vertex_normals"], np.float64)
            if vn.shape == v.shape:
                try:
                    vn = vn @ np.linalg.inv(linear)
                except np.linalg.LinAlgError:
                    vn = None
            else:
                vn = None
        fm, vc, uv, fc = _visual(geo, materials, material_index, textures, path)
        any_normals |= vn is not None
        any_colors |= vc is not None
        any_uv |= uv is not None
        any_face_colors |= fc is not None
        per_part.append((v, f, vn, vc, uv, fm, fc))
        part_names.append(str(node))
    if not per_part:
        raise SceneError(path, "the scene has no triangle meshes"
                               + (f" ({skipped} non-mesh node(s) ignored)" if skipped else ""))
    for v, f, vn, vc, uv, fm, fc in per_part:
        n = len(v)
        positions.append(v)
        verts.append(f.reshape(-1) + offset if offset else f.reshape(-1))
        face_mat.append(fm)
        part_sizes.append(len(f))
        if any_normals:
            normals.append(vn if vn is not None else geometry.vertex_normals(
                v, np.arange(0, 3 * len(f) + 1, 3), f.reshape(-1)))
        if any_colors:
            if vc is None:
                # a VRML Color replaces the diffuse colour, so uncoloured parts keep theirs
                m = materials[int(fm[0])] if len(fm) else Material()
                vc = np.tile(np.array([*m.diffuse, 1.0 - m.transparency], np.float32), (n, 1))
            colors.append(vc)
        if any_uv:
            uvs.append(uv if uv is not None else np.zeros((n, 2)))
        if any_face_colors:
            if fc is None:
                # a colour per face replaces the diffuse colour: the others keep theirs
                table = np.array([[*m.diffuse, 1.0 - m.transparency] for m in materials],
                                 np.float32)
                fc = table[fm]
            face_colors.append(fc)
        offset += n
    part_start = np.concatenate([[0], np.cumsum(part_sizes)]).astype(np.int64)
    vertex_normals = None
    if any_normals:
        vertex_normals = np.concatenate(normals)
        length = np.linalg.norm(vertex_normals, axis=1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            vertex_normals = np.where(length > 0, vertex_normals / length, (0.0, 0.0, 1.0))
    notes = []
    if skipped:
        notes.append(f"ignored {skipped} node(s) without triangles (points or lines)")
    def joined(arrays):
        return arrays[0] if len(arrays) == 1 else np.concatenate(arrays)

    return make_scene(path.stem, joined(positions), None, joined(verts),
                      joined(face_mat), tuple(materials) or (Material(),),
                      source=str(path),
                      vertex_colors=np.concatenate(colors) if any_colors else None,
                      vertex_normals=vertex_normals,
                      uv=np.concatenate(uvs) if any_uv else None,
                      face_colors=np.concatenate(face_colors) if any_face_colors else None,
                      part_start=part_start, part_names=unique_part_names(part_names),
                      notes=tuple(notes))


def _check_ply_faces(path: Path, geo) -> None:
    """trimesh leaves PLY faces of fewer than three vertices out without a word; the raw
    face lists it keeps say whether there were any."""
    raw = (getattr(geo, "metadata", None) or {}).get("_ply_raw")
    if not raw or "face" not in raw:
        return
    data = raw["face"].get("data")
    lists = None
    if isinstance(data, dict):
        lists = next((data[k] for k in ("vertex_indices", "vertex_index") if k in data), None)
    elif isinstance(data, np.ndarray) and data.dtype.names:
        name = next((k for k in ("vertex_indices", "vertex_index") if k in data.dtype.names),
                    data.dtype.names[0])
        column = data[name]
        if column.dtype.names and "f0" in column.dtype.names:
            sizes = np.asarray(column["f0"], np.int64)  # the list counts of a binary file
            lists = None
            short = sizes < 3
            if short.any():
                k = int(np.argmax(short))
                raise SceneError(path, f"face {k} (counting from 0) has {sizes[k]} vertices; "
                                       "a face needs at least 3")
            return
        lists = column
    if lists is None:
        return
    if isinstance(lists, np.ndarray) and lists.dtype != object:
        sizes = np.full(len(lists), lists.shape[1] if lists.ndim == 2 else 1, np.int64)
    else:
        sizes = np.fromiter((len(f) for f in lists), np.int64, len(lists))
    short = sizes < 3
    if short.any():
        k = int(np.argmax(short))
        raise SceneError(path, f"face {k} (counting from 0) has {sizes[k]} vertices; a face "
                               "needs at least 3")


def _visual(geo, materials, material_index, textures, where=""):
    """(F,) int32 material of each face, (V, 4) colours or None, (V, 2) uv or None, (F, 4)
    colours per face or None.

    New materials are appended to ``materials``; ``material_index`` and ``textures`` share
    materials and images between meshes that use the same ones.
    """
    visual = geo.visual
    n_faces, n_verts = len(geo.faces), len(geo.vertices)
    kind = getattr(visual, "kind", None)
    vc = uv = None
    if kind == "texture":
        mat = getattr(visual, "material", None)
        # coordinates without a picture: the default material, the coordinates kept for a
        # texture given on the command line (--texture)
        stand_in = _stand_in(mat)
        index, factor, textured = _material(None if stand_in else mat, materials,
                                            material_index, textures, where)
        fm = np.full(n_faces, index, np.int32)
        raw_uv = getattr(visual, "uv", None)
        if (textured or stand_in) and raw_uv is not None and len(raw_uv) == n_verts:
            uv = np.asarray(raw_uv, np.float64)[:, :2]
        attrs = getattr(visual, "vertex_attributes", None) or {}
        if "color" in attrs and len(attrs["color"]) == n_verts:
            vc = _unit_colors(attrs["color"]) * factor
        return fm, vc, uv, None
    if kind == "vertex":
        vc = _unit_colors(visual.vertex_colors)
        index = _plain_material(materials, material_index, (0.8, 0.8, 0.8), 0.0, "default")
        return np.full(n_faces, index, np.int32), vc, None, None
    if kind == "face":
        # one array, not a material per distinct colour (a scan may have a million)
        index = _plain_material(materials, material_index, (0.8, 0.8, 0.8), 0.0, "default")
        return np.full(n_faces, index, np.int32), None, None, _unit_colors(visual.face_colors)
    index = _plain_material(materials, material_index, (0.8, 0.8, 0.8), 0.0, "default")
    return np.full(n_faces, index, np.int32), None, None, None


#: the one colour of the picture trimesh makes up for texture coordinates that come without
#: one (``trimesh.visual.material.empty_material``: 2 x 2 pixels)
STAND_IN_COLOUR = (100, 100, 100, 255)


def _stand_in(mat) -> bool:
    """Whether ``mat`` is trimesh's stand-in for texture coordinates without a picture (a
    PLY or OFF file with coordinates and no texture file): no texture of the file's."""
    image = getattr(mat, "image", None)
    if image is None or hasattr(mat, "baseColorTexture") or getattr(image, "filename", None):
        return False
    if tuple(image.size) != (2, 2):
        return False
    pixels = np.asarray(image.convert("RGBA")).reshape(-1, 4)
    return bool((pixels == STAND_IN_COLOUR).all())


def _plain_material(materials, material_index, diffuse, transparency, name):
    key = ("plain", diffuse, transparency)
    if key not in material_index:
        material_index[key] = len(materials)
        materials.append(Material(name=name, diffuse=tuple(round(c, 6) for c in diffuse),
                                  transparency=round(transparency, 6)))
    return material_index[key]


def _material(mat, materials, material_index, textures, where=""):
    """Index of the VRML material for a trimesh material, its RGBA factor and whether it is
    textured (glTF's model mapped as ``gltf_material`` says)."""
    from . import gltf_material

    if mat is None:
        return _plain_material(materials, material_index, (0.8, 0.8, 0.8), 0.0, "default"), \
            np.ones(4, np.float32), False
    key = ("trimesh", id(mat))
    factor = getattr(mat, "baseColorFactor", None)
    if factor is None and hasattr(mat, "diffuse") and not hasattr(mat, "baseColorTexture"):
        factor = mat.diffuse
    rgba = np.ones(4, np.float32) if factor is None else _unit_colors(np.asarray(factor)[None])[0]
    image = getattr(mat, "baseColorTexture", None)
    if image is None and not hasattr(mat, "baseColorTexture"):
        image = getattr(mat, "image", None)
    pbr = hasattr(mat, "baseColorTexture")
    info = None  # a trimesh material keeps no sampler or texture transform
    texture = _texture(image, textures, rgba if pbr else None, info, where)
    if key not in material_index:
        alpha_mode = getattr(mat, "alphaMode", None)
        transparency = float(1.0 - rgba[3]) if alpha_mode == "BLEND" else 0.0
        emissive = getattr(mat, "emissiveFactor", None)
        emissive = (0.0, 0.0, 0.0) if emissive is None else \
            tuple(float(np.clip(c, 0, 1)) for c in np.asarray(emissive, np.float64)[:3])
        name = getattr(mat, "name", None) or f"material{len(materials)}"
        fields = {"diffuse": tuple(round(float(c), 6) for c in rgba[:3])}
        if pbr:
            fields = gltf_material.vrml_fields(mat, rgba)
        material_index[key] = len(materials)
        materials.append(Material(name=str(name), emissive=emissive,
                                  transparency=round(transparency, 6), texture=texture,
                                  **fields))
    return material_index[key], rgba, texture is not None


def _texture(image, textures, factor=None, info=None, where=""):
    """The Texture of an image (shared by the materials that use it with the same factor
    and sampler): glTF's base colour factor multiplies the image (VRML's texture replaces
    the diffuse colour, so the product is baked in)."""
    from . import gltf_material

    if image is None:
        return None
    f = None if factor is None or np.allclose(factor, 1.0) else tuple(np.round(factor, 6))
    repeat = gltf_material.wrap_modes(info, where)
    transform = gltf_material.texture_transform(info)
    key = (id(image), f, repeat, repr(transform))
    if key not in textures:
        try:
            arr = np.asarray(image.convert("RGBA"), dtype=np.uint8)
            if f is not None:
                arr = np.round(arr * np.asarray(f, np.float64)).astype(np.uint8)
            textures[key] = Texture(image=np.ascontiguousarray(arr), repeat_s=repeat[0],
                                    repeat_t=repeat[1], transform=transform)
        except Exception as exc:
            warnings.warn(f"texture unreadable ({_describe(exc)}); rendering without it",
                          SceneWarning, stacklevel=5)
            textures[key] = None
    return textures[key]


def _unit_colors(colors) -> np.ndarray:
    """(n, 4) float32 RGBA in 0..1 from uint8 / uint16 / float colours with 3 or 4 channels."""
    c = np.asarray(colors)
    if c.ndim == 1:
        c = c[None]
    if c.dtype == np.uint8:
        out = c.astype(np.float32) / 255.0
    elif c.dtype == np.uint16:
        out = c.astype(np.float32) / 65535.0
    else:
        out = c.astype(np.float32)
    if out.shape[1] == 3:
        out = np.concatenate([out, np.ones((len(out), 1), np.float32)], axis=1)
    return np.clip(out[:, :4], 0.0, 1.0)


def _describe(exc: BaseException) -> str:
    """One line about an exception, whatever the library put in it."""
    text = " ".join(str(exc).split())
    if not text:
        text = type(exc).__name__
    elif not isinstance(exc, (ValueError, SceneError)):
        text = f"{type(exc).__name__}: {text}"
    return text if len(text) <= 200 else text[:197] + "..."

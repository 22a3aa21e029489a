"""glTF 2.0 (.gltf, .glb), PLY, STL and OFF through trimesh, placed node by node.

trimesh is imported only here and only when such a file is loaded, so the built-in scenes and
OBJ files do not pay for it. trimesh gives a scene graph; each node that carries geometry
becomes one part, its vertices moved by the node's world matrix. A matrix with a negative
determinant mirrors the mesh, which turns counter-clockwise faces clockwise (glTF 2.0,
"Instantiation"): such faces are reversed here so that every face stays counter-clockwise
seen from outside, and normals go through the inverse transpose, which mirrors them too.

Before trimesh sees a glTF file its JSON is read here and every buffer and image URI checked:
only ``data:`` URIs and relative paths inside the file's folder are allowed, so loading a
scene never reaches the network or other folders.
"""
from __future__ import annotations

import json
import os
import struct
import urllib.parse
import warnings
from pathlib import Path, PureWindowsPath

import numpy as np

from ..errors import SceneError
from ..scene import Material, SceneWarning, make_scene

FORMATS = {".gltf": "glTF", ".glb": "glb", ".ply": "PLY", ".stl": "STL", ".off": "OFF"}

# decoders trimesh does not have: the geometry would come out as zeros
_UNSUPPORTED_EXTENSIONS = ("KHR_draco_mesh_compression", "EXT_meshopt_compression")


def load_mesh(path) -> "Scene":
    """Read a glTF/glb/PLY/STL/OFF file into a Scene, one part per placed node.

    glTF materials map to VRML ones: base colour factor -> diffuse (its alpha -> transparency
    for alphaMode BLEND), emissive factor -> emissive, base colour texture -> texture with the
    primitive's uv (origin at the image's lower left, as trimesh flips glTF's v). COLOR_0
    becomes per-vertex RGBA (times the base colour factor, since a VRML Color replaces the
    diffuse colour). Normals are kept only where the file gives them.

    Raises SceneError for unsafe URIs, truncated or malformed files and empty scenes.
    """
    path = Path(path)
    ext = path.suffix.lower()
    fmt = FORMATS[ext]
    if ext == ".glb":
        doc = _glb_json(path)
    elif ext == ".gltf":
        doc = _gltf_json(path)
    else:
        doc = None
    if doc is not None:
        _check_gltf(path, doc)

    import trimesh  # here, not at module level: built-in scenes must not pay for it

    try:
        loaded = trimesh.load_scene(str(path), file_type=ext[1:], process=False)
    except SceneError:
        raise
    except Exception as exc:  # trimesh raises anything from KeyError to struct.error
        raise SceneError(path, f"truncated or malformed {fmt}: {_describe(exc)}") from None
    try:
        return _to_scene(path, loaded, trimesh)
    except SceneError:
        raise
    except Exception as exc:
        raise SceneError(path, f"malformed {fmt}: {_describe(exc)}") from None


# ------------------------------------------------------------------------- glTF checks

def _glb_json(path: Path) -> dict:
    """The JSON chunk of a .glb, after checking the 12-byte header and the chunk header."""
    size = path.stat().st_size
    with open(path, "rb") as fh:
        head = fh.read(20)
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
        if 20 + chunk_len > size:
            raise SceneError(path, f"truncated glb: JSON chunk says {chunk_len} bytes, "
                                   f"{size - 20} remain")
        text = fh.read(chunk_len)
    return _parse_json(path, text)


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


def _check_gltf(path: Path, doc: dict) -> None:
    """Refuse URIs that leave the file's folder and extensions whose data trimesh cannot read."""
    required = doc.get("extensionsRequired") or []
    for ext in _UNSUPPORTED_EXTENSIONS:
        if ext in required:
            raise SceneError(path, f"needs the glTF extension {ext}, which is not supported")
    folder = path.parent.resolve()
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
    any_normals = any_colors = any_uv = False
    per_part = []
    for node in graph.nodes_geometry:
        matrix, geom_name = graph[node]
        geo = loaded.geometry.get(geom_name)
        if not isinstance(geo, trimesh.Trimesh) or len(geo.faces) == 0:
            skipped += 1
            continue
        matrix = np.asarray(matrix, np.float64)
        linear, shift = matrix[:3, :3], matrix[:3, 3]
        v = np.asarray(geo.vertices, np.float64) @ linear.T + shift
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
        fm, vc, uv = _visual(geo, materials, material_index, textures)
        any_normals |= vn is not None
        any_colors |= vc is not None
        any_uv |= uv is not None
        per_part.append((v, f, vn, vc, uv, fm))
        part_names.append(str(node))
    if not per_part:
        raise SceneError(path, "the scene has no triangle meshes"
                               + (f" ({skipped} non-mesh node(s) ignored)" if skipped else ""))
    for v, f, vn, vc, uv, fm in per_part:
        n = len(v)
        positions.append(v)
        verts.append(f.reshape(-1) + offset)
        face_mat.append(fm)
        part_sizes.append(len(f))
        if any_normals:
            normals.append(vn if vn is not None else _smooth_normals(v, f))
        if any_colors:
            if vc is None:
                # a VRML Color replaces the diffuse colour, so uncoloured parts keep theirs
                m = materials[int(fm[0])] if len(fm) else Material()
                vc = np.tile(np.array([*m.diffuse, 1.0 - m.transparency], np.float32), (n, 1))
            colors.append(vc)
        if any_uv:
            uvs.append(uv if uv is not None else np.zeros((n, 2)))
        offset += n
    n_faces = int(sum(part_sizes))
    poly_start = np.arange(0, 3 * n_faces + 1, 3, dtype=np.int64)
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
    return make_scene(path.stem, np.concatenate(positions), poly_start, np.concatenate(verts),
                      np.concatenate(face_mat), tuple(materials) or (Material(),),
                      source=str(path),
                      vertex_colors=np.concatenate(colors) if any_colors else None,
                      vertex_normals=vertex_normals,
                      uv=np.concatenate(uvs) if any_uv else None,
                      part_start=part_start, part_names=_unique_names(part_names),
                      notes=tuple(notes))


def _visual(geo, materials, material_index, textures):
    """(F,) int32 material of each face, (V, 4) colours or None, (V, 2) uv or None.

    New materials are appended to ``materials``; ``material_index`` and ``textures`` share
    materials and images between meshes that use the same ones.
    """
    visual = geo.visual
    n_faces, n_verts = len(geo.faces), len(geo.vertices)
    kind = getattr(visual, "kind", None)
    vc = uv = None
    if kind == "texture":
        mat = getattr(visual, "material", None)
        index, factor, textured = _material(mat, materials, material_index, textures)
        fm = np.full(n_faces, index, np.int32)
        raw_uv = getattr(visual, "uv", None)
        if textured and raw_uv is not None and len(raw_uv) == n_verts:
            uv = np.asarray(raw_uv, np.float64)[:, :2]
        attrs = getattr(visual, "vertex_attributes", None) or {}
        if "color" in attrs and len(attrs["color"]) == n_verts:
            vc = _unit_colors(attrs["color"]) * factor
        return fm, vc, uv
    if kind == "vertex":
        vc = _unit_colors(visual.vertex_colors)
        index = _plain_material(materials, material_index, (0.8, 0.8, 0.8), 0.0, "default")
        return np.full(n_faces, index, np.int32), vc, None
    if kind == "face":
        fc = _unit_colors(visual.face_colors)
        table, inverse = np.unique(np.round(fc, 6), axis=0, return_inverse=True)
        lookup = np.array([_plain_material(materials, material_index, tuple(map(float, c[:3])),
                                           float(1.0 - c[3]), f"color{k}")
                           for k, c in enumerate(table)], np.int32)
        return lookup[inverse.reshape(-1)], None, None
    index = _plain_material(materials, material_index, (0.8, 0.8, 0.8), 0.0, "default")
    return np.full(n_faces, index, np.int32), None, None


def _plain_material(materials, material_index, diffuse, transparency, name):
    key = ("plain", diffuse, transparency)
    if key not in material_index:
        material_index[key] = len(materials)
        materials.append(Material(name=name, diffuse=tuple(round(c, 6) for c in diffuse),
                                  transparency=round(transparency, 6)))
    return material_index[key]


def _material(mat, materials, material_index, textures):
    """Index of the VRML material for a trimesh material, its RGBA factor and whether it is
    textured."""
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
    texture = _texture(image, textures)
    if key not in material_index:
        alpha_mode = getattr(mat, "alphaMode", None)
        transparency = float(1.0 - rgba[3]) if alpha_mode == "BLEND" else 0.0
        emissive = getattr(mat, "emissiveFactor", None)
        emissive = (0.0, 0.0, 0.0) if emissive is None else \
            tuple(float(np.clip(c, 0, 1)) for c in np.asarray(emissive, np.float64)[:3])
        name = getattr(mat, "name", None) or f"material{len(materials)}"
        material_index[key] = len(materials)
        materials.append(Material(name=str(name),
                                  diffuse=tuple(round(float(c), 6) for c in rgba[:3]),
                                  emissive=emissive, transparency=round(transparency, 6),
                                  texture=texture))
    return material_index[key], rgba, texture is not None


def _texture(image, textures):
    if image is None:
        return None
    key = id(image)
    if key not in textures:
        try:
            arr = np.asarray(image.convert("RGBA"), dtype=np.uint8)
            textures[key] = np.ascontiguousarray(arr)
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


def _smooth_normals(v, f):
    n = np.zeros_like(v)
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    for k in range(3):
        np.add.at(n, f[:, k], fn)
    return n


def _unique_names(names):
    seen: dict[str, int] = {}
    out = []
    for n in names:
        if n in seen:
            seen[n] += 1
            out.append(f"{n}#{seen[n]}")
        else:
            seen[n] = 0
            out.append(n)
    return tuple(out)


def _describe(exc: BaseException) -> str:
    """One line about an exception, whatever the library put in it."""
    text = " ".join(str(exc).split())
    if not text:
        text = type(exc).__name__
    elif not isinstance(exc, (ValueError, SceneError)):
        text = f"{type(exc).__name__}: {text}"
    return text if len(text) <= 200 else text[:197] + "..."

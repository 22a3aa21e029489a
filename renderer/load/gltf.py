"""glTF 2.0 files (.gltf with external or embedded buffers, .glb) read into a Scene.

The document's default scene (or, without one, every node that is no other's child) is
walked from its roots; each node with a mesh becomes one part, its primitives' vertices
moved by the node's world matrix (``matrix``, or translation x rotation x scale). A matrix
with a negative determinant mirrors the mesh, which turns counter-clockwise faces clockwise
(glTF 2.0, "Instantiation"): such faces are reversed so that every face stays
counter-clockwise seen from outside, and normals go through the inverse transpose, which
mirrors them too. A mesh placed by several nodes is read once.

Primitives: triangles as they are; strips and fans triangulated (glTF 2.0, "Meshes": strip
triangle i is (v_i, v_i+1+i%2, v_i+2-i%2), fan triangle i is (v_i+1, v_i+2, v_0)), the
triangles a strip repeats a vertex in (its restarts) left out; points and lines refused
(the pipeline draws polygons). Attributes: POSITION, NORMAL, COLOR_0 (RGB or RGBA, float or
normalised integers) and every TEXCOORD_n, read by ``gltf_accessors`` (sparse, normalised,
quantised, strided), with the mesh's morph targets at their default weights. Skins are drawn
in their bind pose.

The scene's arrays are written by two kernels per primitive, points first (``_place``),
then triangles (``_corners``), which measure on the way what ``make_scene`` checks of them
(the box of the points, the degenerate triangles) and hand it over (``scene.Measured``):
make_scene then reads none of them again.

Materials follow ``gltf_material``; the scene's colours are linear light (``Scene.linear``).
An extension the file requires and this reader does not implement is refused in one line
naming it.
"""
from __future__ import annotations

import base64
import math
import urllib.parse
import warnings
from pathlib import Path

import numpy as np

from ..kernels import geometry
from ..errors import SceneError
from ..kernels.scalars import larger, smaller
from ..runtime.blocks import over_items
from ..runtime.jit import items_kernel, kernel, thread_count
from ..model.batch import read_only
from ..model.scene import Measured, SceneWarning, make_scene, unique_part_names
from ..tolerance import TOL
from . import gltf_material
from .gltf_accessors import AccessorError, Accessors

#: extensions a file may require that this reader implements
SUPPORTED_EXTENSIONS = frozenset({
    "KHR_texture_transform", "KHR_materials_unlit", "KHR_mesh_quantization",
    "KHR_materials_emissive_strength", "KHR_materials_pbrSpecularGlossiness",
    "EXT_texture_webp"})
#: why a required extension cannot be read, for the ones users meet most
UNSUPPORTED_REASONS = {
    "KHR_draco_mesh_compression": "Draco-compressed geometry, for which there is no decoder "
                                  "here",
    "EXT_meshopt_compression": "meshoptimizer-compressed buffers, for which there is no "
                               "decoder here",
    "KHR_meshopt_compression": "meshoptimizer-compressed buffers, for which there is no "
                               "decoder here",
    "KHR_texture_basisu": "KTX2 / Basis Universal textures, for which there is no decoder "
                          "here",
    "EXT_mesh_gpu_instancing": "GPU instancing of meshes, which is not read",
    "KHR_materials_variants": "material variants, which are not read",
}
MODES = {0: "POINTS", 1: "LINES", 2: "LINE_LOOP", 3: "LINE_STRIP", 4: "TRIANGLES",
         5: "TRIANGLE_STRIP", 6: "TRIANGLE_FAN"}
#: nodes a scene graph may hold before it is taken for a cycle
MAX_NODE_VISITS = 1 << 20
_IDENTITY = np.eye(3)
_NO_NORMALS = read_only(np.zeros((0, 3), np.float32))
_NO_NORMALS_OUT = np.zeros((0, 3))
#: a scene whose primitives all have fewer points and triangles than this is placed by this
#: thread alone: a parallel loop's start costs more than so small a share, and waits for a
#: second core that other work may hold, once per primitive of a scene of many small meshes
SHARED_ROWS = 1 << 16


def check_required(path, doc: dict) -> None:
    """Refuse a file that requires an extension this reader does not implement."""
    required = doc.get("extensionsRequired") or []
    if not isinstance(required, list):
        raise SceneError(path, "malformed glTF: 'extensionsRequired' is not a list")
    for name in required:
        if name not in SUPPORTED_EXTENSIONS:
            reason = UNSUPPORTED_REASONS.get(name, "an extension this renderer does not "
                                                   "implement")
            raise SceneError(path, f"requires the glTF extension {name} ({reason}); it "
                                   "cannot be drawn")


def buffers_of(path: Path, doc: dict, bin_chunk, folder: Path | None = None) -> list:
    """The bytes of every buffer: the GLB's binary chunk, a data URI's, a file's (in
    ``folder``, by default the glTF's own)."""
    folder = path.parent if folder is None else folder
    out = []
    for i, buf in enumerate(doc.get("buffers") or []):
        uri = buf.get("uri")
        if uri is None:
            out.append(bin_chunk if i == 0 and bin_chunk is not None else b"")
        elif uri.startswith("data:"):
            head, _, body = uri.partition(",")
            try:
                data = base64.b64decode(body, validate=False) if head.endswith(";base64") \
                    else urllib.parse.unquote_to_bytes(body)
            except ValueError as exc:
                raise SceneError(path, f"malformed glTF: buffer {i}'s data URI: {exc}") \
                    from None
            out.append(data)
        else:
            rel = urllib.parse.unquote(urllib.parse.urlsplit(uri).path)
            out.append((folder / rel).read_bytes())
    return out


# ---- nodes ---------------------------------------------------------------------------------

def _quaternion_matrix(q) -> np.ndarray:
    x, y, z, w = q
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if n == 0.0:
        return np.eye(3)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _numbers(value, n: int, what: str) -> list:
    if not isinstance(value, list) or len(value) != n or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for v in value):
        raise ValueError(f"{what} is {str(value)[:60]}, not {n} finite numbers")
    return [float(v) for v in value]


def local_matrix(node: dict, where: str) -> np.ndarray:
    """(4, 4) a node's matrix: ``matrix`` (column-major) or T x R x S."""
    if "matrix" in node:
        return np.array(_numbers(node["matrix"], 16, f"{where} matrix")).reshape(4, 4).T
    m = np.eye(4)
    if "scale" in node:
        m[:3, :3] = np.diag(_numbers(node["scale"], 3, f"{where} scale"))
    if "rotation" in node:
        m[:3, :3] = _quaternion_matrix(_numbers(node["rotation"], 4, f"{where} rotation")) \
            @ m[:3, :3]
    if "translation" in node:
        m[:3, 3] = _numbers(node["translation"], 3, f"{where} translation")
    return m


def placed_meshes(doc: dict) -> list:
    """[(node index, node, mesh index, (4, 4) world matrix)] of the nodes with a mesh in the
    document's scene, depth first from its roots in order."""
    nodes = doc.get("nodes") or []
    if not isinstance(nodes, list):
        raise ValueError("'nodes' is not a list")
    scenes = doc.get("scenes") or []
    if scenes:
        k = doc.get("scene", 0)
        if not isinstance(k, int) or isinstance(k, bool) or not 0 <= k < len(scenes) \
                or not isinstance(scenes[k], dict):
            raise ValueError(f"scene {k!r} does not exist (there are {len(scenes)})")
        roots = scenes[k].get("nodes") or []
    else:
        children = {c for n in nodes if isinstance(n, dict) for c in (n.get("children") or [])
                    if isinstance(c, int)}
        roots = [i for i in range(len(nodes)) if i not in children]
    out = []
    stack = [(r, np.eye(4)) for r in reversed(list(roots))]
    visits = 0
    while stack:
        i, parent = stack.pop()
        visits += 1
        if visits > MAX_NODE_VISITS:
            raise ValueError("the node hierarchy has a cycle (or more than a million nodes)")
        if not isinstance(i, int) or isinstance(i, bool) or not 0 <= i < len(nodes) \
                or not isinstance(nodes[i], dict):
            raise ValueError(f"node {i!r} does not exist (there are {len(nodes)})")
        node = nodes[i]
        world = parent @ local_matrix(node, f"node {i}")
        if node.get("mesh") is not None:
            out.append((i, node, node["mesh"], world))
        children = node.get("children") or []
        if not isinstance(children, list):
            raise ValueError(f"node {i} children is not a list")
        stack.extend((c, world) for c in reversed(children))
    return out


# ---- primitives ----------------------------------------------------------------------------

def triangles(mode: int, index: np.ndarray) -> np.ndarray:
    """(T, 3) triangles of a primitive of ``mode`` over its vertex ``index`` list (for
    TRIANGLES a view of the list, in its own integer type)."""
    n = len(index)
    if mode == 4:
        return index[:n - n % 3].reshape(-1, 3)
    index = np.asarray(index, np.int64)
    if n < 3:
        return np.zeros((0, 3), np.int64)
    i = np.arange(n - 2)
    if mode == 5:
        odd = i % 2
        tri = np.column_stack([index[i], index[i + 1 + odd], index[i + 2 - odd]])
        # a strip restarts by repeating a vertex: those triangles are not drawn
        keep = (tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])
        return tri if keep.all() else tri[keep]
    return np.column_stack([index[i + 1], index[i + 2], np.full(n - 2, index[0])])


class Primitive:
    """One primitive's vertices and triangles in the mesh's own coordinates; ``corners``:
    the smallest and largest vertex its triangles name."""

    __slots__ = ("positions", "normals", "colors", "uv", "tri", "material", "corners")

    def __init__(self, positions, normals, colors, uv, tri, material, corners):
        self.positions = positions
        self.normals = normals
        self.colors = colors
        self.uv = uv
        self.tri = tri
        self.material = material
        self.corners = corners


def read_primitive(acc: Accessors, mesh: dict, p: int, prim: dict, weights, what: str):
    """A Primitive of a mesh's primitive ``prim``, morphed by ``weights`` (None: none)."""
    if not isinstance(prim, dict):
        raise ValueError(f"{what} is not an object")
    mode = prim.get("mode", 4)
    if mode not in MODES:
        raise ValueError(f"{what} has mode {mode!r}")
    if mode < 4:
        raise SceneError(None, f"{what} is made of {MODES[mode]} (mode {mode}); points and "
                               "lines are not drawn, only triangles, strips and fans")
    attrs = prim.get("attributes")
    if not isinstance(attrs, dict) or "POSITION" not in attrs:
        raise ValueError(f"{what} has no POSITION attribute")
    positions = acc.floats(attrs["POSITION"])
    if positions.shape[1] != 3:
        raise ValueError(f"{what}: POSITION is not VEC3")
    n = len(positions)

    def attribute(name, widths):
        a = acc.floats(attrs[name])
        if a.shape[1] not in widths or len(a) != n:
            raise ValueError(f"{what}: {name} has {len(a)} elements of {a.shape[1]} "
                             f"components, for {n} positions of {widths[0]}")
        return a

    normals = attribute("NORMAL", (3,)) if "NORMAL" in attrs else None
    targets = prim.get("targets") or []
    if weights is not None and targets:
        if not isinstance(targets, list) or len(weights) != len(targets):
            raise ValueError(f"{what}: {len(targets)} morph targets for {len(weights)} "
                             "weights")
        for w, target in zip(weights, targets):
            if w == 0.0 or not isinstance(target, dict):
                continue
            if "POSITION" in target:
                d = acc.floats(target["POSITION"])
                if d.shape != (n, 3):
                    raise ValueError(f"{what}: a morph target's POSITION has shape {d.shape}")
                positions = positions + np.float32(w) * d
            if normals is not None and "NORMAL" in target:
                d = acc.floats(target["NORMAL"])
                if d.shape == (n, 3):
                    normals = normals + np.float32(w) * d
    positions = np.ascontiguousarray(positions, np.float32)
    normals = None if normals is None else np.ascontiguousarray(normals, np.float32)
    colors = None
    if "COLOR_0" in attrs:
        c = attribute("COLOR_0", (3, 4))
        colors = np.ones((n, 4), np.float32)
        colors[:, :c.shape[1]] = np.clip(c, 0.0, 1.0)
    uv = {}
    for key, value in attrs.items():
        if key.startswith("TEXCOORD_") and key[9:].isdigit():
            t = attribute(key, (2,))
            # glTF's v runs down the image, ours up (VRML, OBJ)
            flipped = np.empty((n, 2))
            flipped[:, 0] = t[:, 0]
            np.subtract(1.0, t[:, 1], out=flipped[:, 1])
            uv[int(key[9:])] = flipped
    if not (np.isfinite(positions.min()) and np.isfinite(positions.max())):
        k = int(np.argmax(~np.isfinite(positions).all(axis=1)))
        axis = int(np.argmax(~np.isfinite(positions[k])))
        raise SceneError(None, f"vertex {k} (counting from 0) of {what} has a non-finite "
                               f"coordinate ({'xyz'[axis]} = {positions[k, axis]})")
    if prim.get("indices") is not None:
        index = acc.indices(prim["indices"])
    else:
        index = np.arange(n, dtype=np.uint32 if n < 1 << 32 else np.int64)
    tri = _index_rows(triangles(mode, index))
    # the smallest too, for make_scene's check of the scene's corners (``Measured``)
    lowest, highest = _index_range(tri.reshape(-1)) if len(tri) else (0, -1)
    if highest >= n:
        f = int(np.argmax((tri >= n).any(axis=1)))
        v = int(tri[f][tri[f] >= n][0])
        raise SceneError(None, f"{what}: face {f} (counting from 0) refers to vertex {v}, "
                               f"but the {n} vertices are numbered 0 to {n - 1}")
    return Primitive(positions, normals, colors, uv, tri, prim.get("material"),
                     (int(lowest), int(highest)))


def mesh_weights(mesh: dict, node: dict):
    """The morph target weights of a placement: the node's, else the mesh's, else None."""
    w = node.get("weights", mesh.get("weights"))
    if w is None:
        return None
    if not isinstance(w, list) or not all(isinstance(x, (int, float)) and
                                          not isinstance(x, bool) for x in w):
        raise ValueError(f"morph weights {str(w)[:40]} are not numbers")
    return tuple(float(x) for x in w) if any(w) else None


@kernel
def _index_range(index):
    """(smallest, largest) of a primitive's vertex indices: one pass, which LLVM vectorises
    (a flat loop from 0), where numpy's min and max make two."""
    lowest = highest = index[0]
    for i in range(index.shape[0]):
        lowest = smaller(lowest, index[i])
        highest = larger(highest, index[i])
    return lowest, highest


@items_kernel
def _place(points, normals, linear, shift, normal_map, moved, first, out_points, out_normals,
           box_lo, box_hi, box_bad, lo, hi):
    """A primitive's points (and normals, when ``normals`` has rows) into the scene's rows
    from ``first`` on: p' = L p + t, n' = n L^-1 (the inverse transpose, on row vectors)
    scaled to unit length, (0, 0, 1) for a zero normal; as they are, converted, when not
    ``moved``. Each placed point is folded into the box of the scene's points as it is
    written: chunk c of ``box_lo``, ``box_hi`` (bounds) and ``box_bad`` (the first point
    with a coordinate that is not finite) is that of the scene's rows ``point_box`` puts in
    its chunk c, folded in the same order, so that the box is the same to the bit. Chunks
    lo..hi-1 of those the primitive's rows fall in (a block of ``over_items``)."""
    n = points.shape[0]
    n_chunks = box_lo.shape[0]
    step = (out_points.shape[0] + n_chunks - 1) // n_chunks
    if n == 0 or step == 0:
        return
    have_normals = normals.shape[0] > 0
    for k in range(lo, hi):
        c = first // step + np.int64(k)
        x0, y0, z0 = box_lo[c, 0], box_lo[c, 1], box_lo[c, 2]
        x1, y1, z1 = box_hi[c, 0], box_hi[c, 1], box_hi[c, 2]
        bad = box_bad[c]
        for v in range(larger(c * step, first), smaller((c + 1) * step, first + n)):
            i = v - first
            x, y, z = (np.float64(points[i, 0]), np.float64(points[i, 1]),
                       np.float64(points[i, 2]))
            if moved:
                x, y, z = (linear[0, 0] * x + linear[0, 1] * y + linear[0, 2] * z + shift[0],
                           linear[1, 0] * x + linear[1, 1] * y + linear[1, 2] * z + shift[1],
                           linear[2, 0] * x + linear[2, 1] * y + linear[2, 2] * z + shift[2])
            out_points[v, 0], out_points[v, 1], out_points[v, 2] = x, y, z
            # point_box's fold: a coordinate that is not finite marks the point, and is
            # left out of the bounds
            if np.isfinite(x):
                x0, x1 = smaller(x0, x), larger(x1, x)
            elif bad < 0:
                bad = v
            if np.isfinite(y):
                y0, y1 = smaller(y0, y), larger(y1, y)
            elif bad < 0:
                bad = v
            if np.isfinite(z):
                z0, z1 = smaller(z0, z), larger(z1, z)
            elif bad < 0:
                bad = v
            if have_normals:
                a, b, d = (np.float64(normals[i, 0]), np.float64(normals[i, 1]),
                           np.float64(normals[i, 2]))
                if moved:
                    a, b, d = (
                        a * normal_map[0, 0] + b * normal_map[1, 0] + d * normal_map[2, 0],
                        a * normal_map[0, 1] + b * normal_map[1, 1] + d * normal_map[2, 1],
                        a * normal_map[0, 2] + b * normal_map[1, 2] + d * normal_map[2, 2])
                length = math.sqrt(a * a + b * b + d * d)
                if length > 0.0 and np.isfinite(length):
                    out_normals[v, 0], out_normals[v, 1], out_normals[v, 2] = (a / length,
                                                                                b / length,
                                                                                d / length)
                else:
                    out_normals[v, 0], out_normals[v, 1], out_normals[v, 2] = 0.0, 0.0, 1.0
        box_lo[c, 0], box_lo[c, 1], box_lo[c, 2] = x0, y0, z0
        box_hi[c, 0], box_hi[c, 1], box_hi[c, 2] = x1, y1, z1
        box_bad[c] = bad


@items_kernel
def _corners(tri, mirrored, first_vertex, first_face, material, points, per_area_unit,
             min_area2, corners, poly_start, face_material, degenerate, lo, hi):
    """A primitive's triangles lo..hi-1 (a block of ``over_items``) into the scene's faces
    from ``first_face`` on, numbered from its first point ``first_vertex`` (reversed when
    ``mirrored``): their corners, offsets and ``material``, and which are degenerate
    (``check_faces``'s test on the scene's placed ``points``), found as they are written."""
    for t in range(lo, hi):
        a = first_vertex + np.int64(tri[t, 2 if mirrored else 0])
        b = first_vertex + np.int64(tri[t, 1])
        d = first_vertex + np.int64(tri[t, 0 if mirrored else 2])
        f = first_face + np.int64(t)
        corners[3 * f], corners[3 * f + 1], corners[3 * f + 2] = a, b, d
        poly_start[f] = 3 * f
        face_material[f] = material
        degenerate[f] = geometry.degenerate_triangle(points, a, b, d, per_area_unit,
                                                      min_area2)


# ---- the scene -----------------------------------------------------------------------------

def load(path: Path, doc: dict, bin_chunk=None, folder=None):
    """The Scene of a glTF document read from ``path`` (its JSON already parsed and its
    URIs and sizes checked), ``bin_chunk`` the GLB's binary chunk; its relative files are in
    ``folder`` (its own folder when None: a scene read from standard input has none)."""
    check_required(path, doc)
    try:
        return _load(path, doc, bin_chunk, Path(folder) if folder is not None else path.parent)
    except SceneError as err:
        if err.path is None:  # raised below without the file's name
            raise SceneError(path, err.problem) from None
        raise
    except AccessorError as exc:
        raise SceneError(path, f"malformed glTF: {exc}") from None
    except (ValueError, TypeError, KeyError, IndexError, AttributeError,
            OverflowError) as exc:
        text = " ".join(str(exc).split()) or type(exc).__name__
        raise SceneError(path, f"malformed glTF: {text[:200]}") from None


def _load(path: Path, doc: dict, bin_chunk, folder: Path):
    acc = Accessors(doc, buffers_of(path, doc, bin_chunk, folder))
    images = gltf_material.Images(doc, acc.view_bytes, folder, path)
    mats = gltf_material.Materials(doc, images, path)
    meshes = doc.get("meshes") or []
    read: dict = {}
    parts = []
    for node_index, node, m, world in placed_meshes(doc):
        if not isinstance(m, int) or isinstance(m, bool) or not 0 <= m < len(meshes) \
                or not isinstance(meshes[m], dict):
            raise ValueError(f"node {node_index} refers to mesh {m!r}, but there are "
                             f"{len(meshes)}")
        mesh = meshes[m]
        weights = mesh_weights(mesh, node)
        prims = mesh.get("primitives")
        if not isinstance(prims, list) or not prims:
            raise ValueError(f"mesh {m} has no primitives")
        placed = []
        for p, prim in enumerate(prims):
            key = (m, p, weights)
            if key not in read:
                name = mesh.get("name")
                label = f"mesh {m}" + (f" ({name!r})" if isinstance(name, str) else "")
                read[key] = read_primitive(acc, mesh, p, prim, weights,
                                           f"{label} primitive {p}")
            if len(read[key].tri):
                placed.append(read[key])
        if placed:
            name = node.get("name")
            parts.append((str(name) if isinstance(name, str) and name else f"node{node_index}",
                          world, placed))
    if not parts:
        raise SceneError(path, "the scene has no triangle meshes (no node of its scene "
                               "places a mesh with triangles)")
    return _assemble(path, parts, mats)


def _assemble(path: Path, parts: list, mats) -> "Scene":
    """One scene of the placed primitives: positions, faces, attributes, parts, with what
    ``make_scene`` checks of them measured as they are written."""
    prims = [prim for _, _, placed in parts for prim in placed]
    materials, material_index, n_sets = _materials(prims, mats)
    placements = [_placement(world) for _, world, _ in parts]
    largest = max(max(len(p.positions), len(p.tri)) for p in prims)
    with thread_count(None if largest >= SHARED_ROWS else 1):
        # the points first: the faces' areas are measured in units of the whole scene's box
        positions, normals, colors, uv, box = _place_points(parts, placements, n_sets)
        lo, hi, first_bad = geometry.combined_box(*box)
        corners, poly_start, face_material, degenerate, part_start = _write_faces(
            parts, placements, material_index, positions, normals,
            geometry.area_unit_factor(len(positions), lo, hi))
    # the corners' range from the primitives' own, each moved by its first point
    firsts = np.cumsum([0] + [len(p.positions) for p in prims[:-1]])
    used = [material_index[p.material] for p in prims]
    measured = Measured(
        point_box=(lo, hi, first_bad),
        faces=(min(int(v0) + p.corners[0] for v0, p in zip(firsts, prims)),
               max(int(v0) + p.corners[1] for v0, p in zip(firsts, prims)), 3, degenerate),
        materials=(min(used), max(used)))
    message = gltf_material.approximation_warning(path, materials)
    notes = ()
    if message:
        warnings.warn(message, SceneWarning, stacklevel=4)
        notes = (message,)

    return make_scene(path.stem, positions, poly_start, corners, face_material,
                      tuple(materials), source=str(path), vertex_colors=colors,
                      vertex_normals=normals, uv=uv, part_start=part_start,
                      part_names=unique_part_names([name for name, _, _ in parts]),
                      notes=notes, linear=True, measured=measured)


def _materials(prims: list, mats):
    """(the scene's materials in order of first use, their index by the file's material,
    the texture coordinate sets their textures read)."""
    materials, material_index = [], {}
    used_sets = set()
    for p in prims:
        mat = mats.get(p.material)
        if p.material not in material_index:
            material_index[p.material] = len(materials)
            materials.append(mat)
        for t in mat.textures():
            if t is not None:
                used_sets.add(t.uv_set)
    return materials, material_index, max(used_sets) + 1 if used_sets else 0


def _place_points(parts: list, placements: list, n_sets: int):
    """(positions, normals, colours, uv, the chunks of the points' box) of the scene: every
    primitive's rows placed by its node, one after the other."""
    prims = [prim for _, _, placed in parts for prim in placed]
    any_normals = any(p.normals is not None for p in prims)
    any_colors = any(p.colors is not None for p in prims)
    V = sum(len(p.positions) for p in prims)
    positions = np.empty((V, 3))
    normals = np.empty((V, 3)) if any_normals else None
    colors = np.empty((V, 4), np.float32) if any_colors else None
    uv = np.zeros((V, 2 * n_sets)) if n_sets else None
    box = geometry.box_chunks()
    v0 = 0
    for (_, _, placed), (linear, shift, moved, _, normal_map) in zip(parts, placements):
        for prim in placed:
            n = len(prim.positions)
            given = any_normals and prim.normals is not None and normal_map is not False
            # read-only views whether the file's or computed (morphs, strided accessors):
            # one signature of the kernel
            over_items(_place, _chunks_of_rows(v0, n, len(positions), len(box[0])),
                       read_only(prim.positions),
                       read_only(prim.normals) if given else _NO_NORMALS, linear, shift,
                       normal_map if given and moved else _IDENTITY, moved, v0, positions,
                       normals if given else _NO_NORMALS_OUT, *box, min_block=1)
            if any_colors:
                colors[v0:v0 + n] = 1.0 if prim.colors is None else prim.colors
            for s, values in prim.uv.items():
                if s < n_sets:
                    uv[v0:v0 + n, 2 * s:2 * s + 2] = values
            v0 += n
    return positions, normals, colors, uv, box


def _chunks_of_rows(first: int, n: int, rows: int, n_chunks: int) -> int:
    """How many of the box's ``n_chunks`` chunks of ``rows`` rows (``point_box``'s) the
    rows first..first+n-1 fall in: the blocks of ``_place``."""
    step = (rows + n_chunks - 1) // n_chunks
    return 0 if n == 0 or step == 0 else (first + n - 1) // step - first // step + 1


def _write_faces(parts: list, placements: list, material_index: dict, positions, normals,
                 per_area_unit: float):
    """(corners, offsets, face materials, degenerate faces, part offsets) of the scene's
    triangles, each primitive's after the one before; the normals of a primitive that has
    none, or whose node flattens it, made from its faces."""
    F = sum(len(prim.tri) for _, _, placed in parts for prim in placed)
    corners = np.empty(3 * F, np.int64)
    poly_start = np.empty(F + 1, np.int64)
    poly_start[F] = 3 * F
    face_material = np.empty(F, np.int32)
    degenerate = np.empty(F, np.bool_)
    part_start = np.zeros(len(parts) + 1, np.int64)
    v0 = f0 = 0
    for k, ((_, _, placed), (_, _, _, mirrored, normal_map)) in enumerate(zip(parts,
                                                                                placements)):
        for prim in placed:
            n, t = len(prim.positions), len(prim.tri)
            over_items(_corners, t, prim.tri, mirrored, v0, f0, material_index[prim.material],
                       positions, per_area_unit, TOL.degenerate_area, corners, poly_start,
                       face_material, degenerate)
            if normals is not None and (prim.normals is None or normal_map is False):
                normals[v0:v0 + n] = geometry.vertex_normals(
                    positions[v0:v0 + n], np.arange(0, 3 * t + 1, 3),
                    corners[3 * f0:3 * (f0 + t)] - v0)
            v0 += n
            f0 += t
        part_start[k + 1] = f0
    return corners, poly_start, face_material, degenerate, part_start


def _placement(world: np.ndarray):
    """(linear part, shift, moved, mirrored, normal map) of a node's world matrix: the map
    of its normals is the inverse of the linear part (``_place`` applies it to row vectors,
    which is the inverse transpose), False for a flattening node, whose normals are made
    from the faces."""
    linear = np.ascontiguousarray(world[:3, :3])
    shift = np.ascontiguousarray(world[:3, 3])
    moved = not (np.array_equal(linear, np.eye(3)) and not shift.any())
    mirrored = bool(np.linalg.det(linear) < 0)
    try:
        normal_map = np.linalg.inv(linear) if moved else _IDENTITY
    except np.linalg.LinAlgError:
        normal_map = False  # a flattening node
    return linear, shift, moved, mirrored, normal_map


def _index_rows(tri: np.ndarray) -> np.ndarray:
    """A primitive's (T, 3) triangles as the kernels read them: read-only C-ordered rows of
    32-bit unsigned integers, the one type they are compiled for (a file's views are
    read-only; 8- and 16-bit indices, which a primitive of fewer than 65,536 vertices has,
    are widened, as are a strip's or a fan's 64-bit triangles of 32-bit indices). Only an
    index list of 2**32 vertices or more stays 64-bit."""
    if tri.dtype != np.uint32 and (tri.dtype.itemsize < 4 or not len(tri)
                                   or int(tri.max()) < 1 << 32):
        tri = tri.astype(np.uint32)
    return read_only(np.ascontiguousarray(tri))


"""Kernels ahead of time: the list of every jitted function with what numba's on-disk cache
holds of it, and ``warm``, the small renders that compile (or load) every kernel once, so
that a CI image or a fresh installation pays the JIT before its first real picture.

A kernel without an explicit signature is compiled for the argument types of its first
call, so the only faithful way to compile what a render will ask for is to render: each
``Exercise`` is one small render of a built-in scene (or of a small file of each format
the loaders read) through one backend, shading or output format, and together they reach
every stage of the pipeline. What they do not reach is listed by ``render warmup``, never
hidden: the kernels that no exercise calls, nor any kernel an exercise calls (``reached``),
which is the same list whether this run compiled the kernels or found them in the cache
(a cached kernel is loaded whole, without its callees; a compiled one compiles them), and
whatever else the cache happens to hold.
"""
from __future__ import annotations

import importlib
import importlib.util
import os
import pkgutil
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from multiprocessing import get_context
from typing import Callable


@dataclass(frozen=True)
class Exercise:
    """One render that compiles a share of the kernels: ``scene`` (a built-in name or one of
    ``FILES``), RenderOptions keywords, and a label for the progress line."""

    label: str
    scene: str
    options: dict = field(default_factory=dict)
    kind: str = "export"        # export | info | cells | strips (both PLY encodings)


#: the first exercise compiles the kernels every render shares (loading, view, clip,
#: project, cull, raster, shade); the others run after it, in parallel, each adding its own
COMMON = Exercise("house, z-buffer, PNG", "house", {"format": "png"})
EXERCISES = (
    Exercise("house, depth-sort, PNG", "house", {"format": "png", "hsr": "depthsort"}),
    Exercise("house, BSP tree, PNG", "house", {"format": "png", "hsr": "bsp"}),
    Exercise("house, Gouraud, 2x2 supersampling", "house",
             {"format": "png", "shading": "gouraud", "ssaa": 2}),
    Exercise("house, Phong, transparent, float depth", "house",
             {"format": "png", "shading": "phong", "transparent": True, "depth_bits": 32}),
    Exercise("house, flat, 2x2 supersampling, wide lines", "house",
             {"format": "png", "ssaa": 2, "line_width": 3}),
    Exercise("house, clipped by the window", "house", {"format": "png", "frame": "window"}),
    Exercise("translucent OBJ, depth peeling", "translucent.obj", {"format": "png"}),
    Exercise("closed box, BSP tree", "box.ply", {"format": "png", "hsr": "bsp"}),
    Exercise("spheres, smooth", "spheres", {"format": "png"}),
    Exercise("torus, Phong", "torus", {"format": "png", "shading": "phong"}),
    Exercise("rgbcube, colour per vertex", "rgbcube", {"format": "png"}),
    Exercise("lights-spot, spot light", "lights-spot", {"format": "png"}),
    Exercise("spots, three spots", "spots", {"format": "png", "shading": "phong"}),
    Exercise("textured", "textured", {"format": "png"}),
    Exercise("texturedhouse, BSP tree", "texturedhouse", {"format": "png", "hsr": "bsp"}),
    Exercise("house, SVG fragments", "house", {"format": "svg"}),
    Exercise("house, SVG painter, BSP", "house",
             {"format": "svg", "vector": "painter", "hsr": "bsp"}),
    Exercise("house, PDF", "house", {"format": "pdf"}),
    Exercise("texturedhouse, SVG with its texture images", "texturedhouse",
             {"format": "svg"}),
    Exercise("texturedhouse, PDF in perspective (texture triangles)", "texturedhouse",
             {"format": "pdf", "view": "twopoints"}),
    Exercise("texturedhouse, SWF with bitmap fills", "texturedhouse", {"format": "swf"}),
    Exercise("textured OBJ, a face whose texture coordinates meet in a line, SVG",
             "strip.obj", {"format": "svg"}),
    Exercise("house, SWF movie", "house", {"format": "swf", "view": "isometric,cabinet"}),
    Exercise("house, VRML97", "house", {"format": "vrml"}),
    Exercise("house, X3D", "house", {"format": "x3d"}),
    Exercise("house, GIF movie", "house", {"format": "gif", "view": "isometric,cabinet"}),
    Exercise("house, APNG movie", "house", {"format": "apng", "view": "isometric,cabinet"}),
    Exercise("jewel, exploded cells, section", "jewel",
             {"format": "png", "explode": "1.4", "explode_parts": "cells",
              "section": "1,1,0,-1"}),
    Exercise("house, projected onto a plane", "house", {"format": "png", "onto": "1,1,1,0"}),
    Exercise("house, cells", "house", kind="cells"),
    Exercise("OBJ with a concave face", "concave.obj", {"format": "png"}),
    Exercise("OBJ with normals for some faces only", "some_normals.obj", {"format": "png"}),
    Exercise("OBJ with a concave face coloured per vertex, point light", "coloured.obj",
             {"format": "png", "shading": "flat", "lights": "point location=1,1,3"}),
    Exercise("crossed squares, perspective depth-sort (splits, seams)", "crossed.obj",
             {"format": "png", "hsr": "depthsort", "view": "threepoints", "cull": False}),
    Exercise("crossed squares, perspective BSP tree (splits, seams)", "crossed.obj",
             {"format": "png", "hsr": "bsp", "view": "threepoints", "cull": False}),
    Exercise("crossed squares, Gouraud BSP tree (lit vertices carried)", "crossed.obj",
             {"format": "png", "hsr": "bsp", "shading": "gouraud", "cull": False}),
    Exercise("PLY", "box.ply", {"format": "png"}),
    Exercise("PLY of triangle strips, binary and ASCII", "strips.ply",
             {"format": "png"}, kind="strips"),
    Exercise("STL", "box.stl", {"format": "png"}),
    Exercise("OFF", "box.off", {"format": "png"}),
    Exercise("GLB", "box.glb", {"format": "png"}),
    Exercise("GLB, info", "box.glb", kind="info"),
    Exercise("glTF materials: mask, blend, unlit, emissive, sets", "features.gltf",
             {"format": "png"}),
    Exercise("glTF materials, Gouraud, painter's mask", "features.gltf",
             {"format": "png", "shading": "gouraud", "hsr": "bsp"}),
    Exercise("glTF materials, SVG", "features.gltf", {"format": "svg"}),
    Exercise("glTF materials, VRML97", "features.gltf", {"format": "vrml"}),
)

#: exercises that compile kernels in common, run one after the other in one process: run
#: at once in two processes, each would compile those kernels (each tuple in its order)
TOGETHER = (
    # run beside ``COMMON`` rather than after it (the core is idle else): the SVG export's
    # fragments and convex pieces, kernels a picture of pixels never calls, then the
    # depth-sort and the BSP tree, which share its splits
    ("house, SVG fragments", "house, depth-sort, PNG", "house, BSP tree, PNG",
     "closed box, BSP tree", "crossed squares, perspective depth-sort (splits, seams)",
     "crossed squares, perspective BSP tree (splits, seams)",
     "crossed squares, Gouraud BSP tree (lit vertices carried)"),
    ("house, Gouraud, 2x2 supersampling", "house, Phong, transparent, float depth",
     "translucent OBJ, depth peeling"),
    ("textured", "texturedhouse, BSP tree"),
    ("texturedhouse, SVG with its texture images",
     "texturedhouse, PDF in perspective (texture triangles)",
     "textured OBJ, a face whose texture coordinates meet in a line, SVG",
     "texturedhouse, SWF with bitmap fills", "house, SWF movie"),
    ("jewel, exploded cells, section", "house, cells", "OBJ with a concave face",
     "OBJ with normals for some faces only",
     "OBJ with a concave face coloured per vertex, point light"),
    ("GLB", "GLB, info", "glTF materials: mask, blend, unlit, emissive, sets",
     "glTF materials, Gouraud, painter's mask", "glTF materials, SVG",
     "glTF materials, VRML97"),
)


def tasks() -> list[list[Exercise]]:
    """``EXERCISES`` as the pool's tasks: one exercise each, but each group of
    ``TOGETHER`` one task; the first group first (it runs beside ``COMMON``), the others
    where their first member is in the list."""
    by_label = {ex.label: ex for ex in EXERCISES}
    group_of = {label: group for group in TOGETHER for label in group}
    out = [[by_label[label] for label in TOGETHER[0]]]
    placed = set(TOGETHER[0])
    for ex in EXERCISES:
        if ex.label in placed:
            continue
        group = group_of.get(ex.label, (ex.label,))
        out.append([by_label[label] for label in group])
        placed.update(group)
    return out


#: small files of every format the loaders read, written into a temporary folder
_CONCAVE_OBJ = """\
v 0 0 0
v 2 0 0
v 2 2 0
v 1 1 0
v 0 2 0
v 0 0 1
v 2 0 1
f 1 2 3 4 5
f 1 2 7 6
"""


# a face with normals beside one without: the file's normals are completed from the faces
_SOME_NORMALS_OBJ = """\
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
vn 0 0 1
f 1//1 2//1 3//1
f 1 4 5
"""


# the concave face coloured per vertex: flat shading takes the mean of its six corners
_COLOURED_OBJ = _CONCAVE_OBJ.replace(" 0\n", " 0 1 0.5 0\n").replace(" 1\n", " 1 0 0.5 1\n")


_TRANSLUCENT_OBJ = """\
mtllib translucent.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
v 1 0 1
v 1 1 1
v 0 1 1
usemtl solid
f 1 4 3 2
usemtl glass
f 5 6 7 8
f 1 2 6 5
f 3 4 8 7
f 2 3 7 6
f 1 5 8 4
"""


# two squares that cut each other beside a third that shares an edge with one of them: the
# backends split them, and the cut vertex on the shared edge is a T-junction to close
#: a textured square: one triangle mapped onto the texture, one whose two corners share
#: texture coordinates (a strip of the texels along a line in a vector drawing)
_STRIP_OBJ = """\
mtllib strip.mtl
usemtl checker
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0.5 0.2
vt 0.5 0.9
f 1/1 2/2 3/3
f 1/4 3/4 4/5
"""

_CROSSED_OBJ = """\
v -1 -1 0
v 1 -1 0
v 1 1 0
v -1 1 0
v 0 -1 -1
v 0 1 -1
v 0 1 1
v 0 -1 1
v 2 -1 0
v 2 1 0
f 1 2 3 4
f 5 6 7 8
f 2 9 10 3
"""


#: a tetrahedron as one triangle strip, with a restart (-1) before a last, lone triangle
_STRIP_VERTICES = "0 0 0\n1 0 0\n0 1 0\n0 0 1\n"
_STRIP = (0, 1, 2, 3, 0, 1, -1, 0, 2, 3)


def _write_strips(folder: str) -> None:
    import struct

    head = ("ply\nformat {} 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
            "property float z\nelement tristrips 1\nproperty list int int vertex_indices\n"
            "end_header\n")
    with open(os.path.join(folder, "strips-ascii.ply"), "w") as fh:
        fh.write(head.format("ascii") + _STRIP_VERTICES
                 + f"{len(_STRIP)} " + " ".join(map(str, _STRIP)) + "\n")
    points = [float(x) for x in _STRIP_VERTICES.split()]
    with open(os.path.join(folder, "strips.ply"), "wb") as fh:
        fh.write(head.format("binary_little_endian").encode()
                 + struct.pack("<12f", *points)
                 + struct.pack(f"<i{len(_STRIP)}i", len(_STRIP), *_STRIP))
def _features_gltf() -> str:
    """A small glTF of the material features the plain box lacks: an alpha-masked and a
    blended quad with textures on two coordinate sets (one mirrored), vertex colours as
    normalised bytes, an emissive texture, an unlit single-sided quad, a strip."""
    import base64
    import io
    import json

    import numpy as np
    from PIL import Image

    quad = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
    points = np.concatenate([quad, quad + (1.5, 0, 0), quad + (3, 0, 0)]).astype(np.float32)
    uv = np.tile(np.array([[0, 1], [2, 1], [2, -1], [0, -1]], np.float32), (3, 1))
    colours = np.tile(np.array([[255, 128, 0, 255], [0, 255, 128, 200]], np.uint8), (6, 1))
    index = np.array([0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7], np.uint16)
    strip = np.array([8, 9, 11, 10], np.uint16)
    blobs = [points.tobytes(), uv.tobytes(), colours.tobytes(), index.tobytes(),
             strip.tobytes()]
    views, offset = [], 0
    for b in blobs:
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(b)})
        offset += len(b) + (-len(b) % 4)
    data = b"".join(b + b"\0" * (-len(b) % 4) for b in blobs)
    ramp = np.zeros((8, 8, 4), np.uint8)
    ramp[..., 0] = 200
    ramp[..., 3] = np.linspace(0, 255, 8, dtype=np.uint8)[:, None]
    png = io.BytesIO()
    Image.fromarray(ramp).save(png, format="PNG")
    image = "data:image/png;base64," + base64.b64encode(png.getvalue()).decode()

    def acc(view, ctype, count, kind, **kw):
        return {"bufferView": view, "componentType": ctype, "count": count, "type": kind,
                **kw}

    tex = {"index": 0}
    doc = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "buffers": [{"byteLength": len(data), "uri": "data:application/octet-stream;base64,"
                     + base64.b64encode(data).decode()}],
        "bufferViews": views,
        "accessors": [acc(0, 5126, 12, "VEC3", min=[0, 0, 0], max=[4, 1, 0]),
                      acc(1, 5126, 12, "VEC2"), acc(2, 5121, 12, "VEC4", normalized=True),
                      acc(3, 5123, 12, "SCALAR"), acc(4, 5123, 4, "SCALAR")],
        "images": [{"uri": image}], "samplers": [{"wrapS": 33648, "minFilter": 9984}],
        "textures": [{"source": 0, "sampler": 0}],
        "materials": [
            {"alphaMode": "MASK", "doubleSided": True,
             "pbrMetallicRoughness": {"baseColorTexture": tex}},
            {"alphaMode": "BLEND", "emissiveFactor": [1, 1, 1],
             "emissiveTexture": {"index": 0, "texCoord": 1},
             "pbrMetallicRoughness": {"baseColorTexture": tex, "metallicFactor": 0}},
            {"extensions": {"KHR_materials_unlit": {}},
             "pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.5, 1, 1]}}],
        "extensionsUsed": ["KHR_materials_unlit"],
        "meshes": [{"primitives": [
            {"attributes": {"POSITION": 0, "TEXCOORD_0": 1, "TEXCOORD_1": 1, "COLOR_0": 2},
             "indices": 3, "material": 0},
            {"attributes": {"POSITION": 0, "TEXCOORD_0": 1, "TEXCOORD_1": 1, "COLOR_0": 2},
             "indices": 3, "material": 1, "mode": 4},
            {"attributes": {"POSITION": 0, "COLOR_0": 2}, "indices": 4, "material": 2,
             "mode": 5}]}]}
    # the first primitive keeps the first quad, the second the second
    doc["accessors"].append(acc(3, 5123, 6, "SCALAR"))
    doc["accessors"].append(acc(3, 5123, 6, "SCALAR", byteOffset=12))
    doc["meshes"][0]["primitives"][0]["indices"] = 5
    doc["meshes"][0]["primitives"][1]["indices"] = 6
    return json.dumps(doc)


def _write_files(folder: str) -> None:
    import trimesh

    _write_strips(folder)

    for name, text in (("concave.obj", _CONCAVE_OBJ), ("coloured.obj", _COLOURED_OBJ),
                       ("some_normals.obj", _SOME_NORMALS_OBJ),
                       ("translucent.obj", _TRANSLUCENT_OBJ),
                       ("crossed.obj", _CROSSED_OBJ),
                       ("translucent.mtl", "newmtl glass\nKd 0.2 0.6 0.9\nd 0.5\n"
                                          "newmtl solid\nKd 0.8 0.3 0.2\n"),
                       ("features.gltf", _features_gltf()), ("strip.obj", _STRIP_OBJ),
                       ("strip.mtl", "newmtl checker\nKd 1 1 1\nmap_Kd strip.png\n")):
        with open(os.path.join(folder, name), "w") as fh:
            fh.write(text)
    import numpy as np
    from PIL import Image

    checker = (np.indices((8, 8)).sum(axis=0) % 2 * 200 + 30).astype(np.uint8)
    Image.fromarray(np.stack([checker] * 3, axis=2), "RGB").save(
        os.path.join(folder, "strip.png"))
    box = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    for ext in ("ply", "stl", "off", "glb"):
        box.export(os.path.join(folder, f"box.{ext}"))


def kernel_modules() -> list[str]:
    """Import every module of the renderer and the built-in scenes, so that ``jit.KERNELS``
    lists every kernel; returns the module names."""
    import vrender.renderer
    import vrender.scenes

    names = []
    for package in (vrender.renderer, vrender.scenes):
        for info in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
            importlib.import_module(info.name)
            names.append(info.name)
    return names


def byte_compile() -> list[str]:
    """Write the bytecode of every module of the product beside its source, as installing
    from a wheel does, so that a command reads it instead of compiling each module from
    source on every run (bench/README.md, 2026-12-22): imports do not write it where
    PYTHONDONTWRITEBYTECODE is set or the folder was not writable then. Returns the
    folders that could not be written."""
    import compileall

    folders = set()
    # each top package on its own: an editable installation maps them to separate folders
    for top in ("vrender", "vrender.cli", "vrender.renderer", "vrender.scenes"):
        package = importlib.import_module(top)
        folders.add(os.path.dirname(package.__file__))
        for info in pkgutil.walk_packages(package.__path__, top + "."):
            if info.ispkg:
                folders.add(os.path.dirname(importlib.util.find_spec(info.name).origin))
    return [d for d in sorted(folders)
            if not compileall.compile_dir(d, maxlevels=0, quiet=2)]


def cached_signatures(dispatcher) -> int | None:
    """How many signatures the kernels' cache (``runtime/cache.py``) holds for ``dispatcher``
    and its current source (None when the dispatcher has no cache): files of another numba
    or of another content of the sources are in other folders, and do not count."""
    files = getattr(getattr(dispatcher, "_cache", None), "files", None)
    return None if files is None else len(files())


@dataclass(frozen=True)
class KernelInfo:
    """One jitted function: ``module.name``, its kind (serial; items, serial without
    reference counts; or inline, inlined into its callers), the signatures compiled in this
    process and those in the on-disk cache."""

    module: str
    name: str
    kind: str
    signatures: int
    cached: int | None


def kernels() -> list[KernelInfo]:
    """Every kernel of the renderer (all its modules imported), in module order."""
    from ..runtime.jit import KERNELS

    kernel_modules()
    out = []
    for d in KERNELS:
        opts = d.targetoptions
        kind = ("inline" if opts.get("inline") == "always"
                else "items" if opts.get("_nrt") is False else "serial")
        out.append(KernelInfo(d.py_func.__module__.removeprefix("vrender."),
                              d.py_func.__qualname__, kind, len(d.signatures),
                              cached_signatures(d)))
    return out


def kernel_name(dispatcher) -> str:
    """A kernel as ``render warmup`` names it: module (without ``vrender.``) and name."""
    return (f"{dispatcher.py_func.__module__.removeprefix('vrender.')}."
            f"{dispatcher.py_func.__qualname__}")


def _code_names(code) -> set:
    names = set(code.co_names) | set(code.co_freevars)
    for const in code.co_consts:
        if hasattr(const, "co_names"):
            names |= _code_names(const)
    return names


def callees(dispatcher) -> set:
    """The kernels ``dispatcher``'s source calls, by name or as a module's attribute (what
    numba compiles into it)."""
    from ..runtime.jit import KERNELS

    ours = {id(d) for d in KERNELS}
    f = dispatcher.py_func
    names = _code_names(f.__code__)
    scope = dict(f.__globals__)
    for cell_name, cell in zip(f.__code__.co_freevars, f.__closure__ or ()):
        scope[cell_name] = cell.cell_contents
    out = set()
    for name in names:
        obj = scope.get(name)
        if id(obj) in ours:
            out.add(kernel_name(obj))
        elif hasattr(obj, "__dict__") and type(obj).__name__ == "module":
            for attr in names:
                member = getattr(obj, attr, None)
                if id(member) in ours:
                    out.add(kernel_name(member))
    return out


def reached(called) -> set:
    """The kernels ``called`` (names) and every kernel they call, to the end."""
    from ..runtime.jit import KERNELS

    graph = {kernel_name(d): d for d in KERNELS}
    out, todo = set(), [n for n in called if n in graph]
    while todo:
        name = todo.pop()
        if name in out:
            continue
        out.add(name)
        todo += [c for c in callees(graph[name]) if c not in out]
    return out


def called_here() -> set:
    """The kernels with code in this process (compiled here, or loaded from the cache)."""
    from ..runtime.jit import KERNELS

    return {kernel_name(d) for d in KERNELS if d.signatures}


def unreached(called) -> list[KernelInfo]:
    """The compiled kernels (not the inlined ones) that no exercise reaches, ``called``
    being the kernels the exercises' processes had code for: the same for a run that
    compiled everything and one that loaded everything from the cache."""
    names = reached(called)
    return [k for k in kernels() if k.kind != "inline" and f"{k.module}.{k.name}" not in names]


def run_exercise(ex: Exercise, folder: str) -> float:
    """Run one exercise in this process; its wall seconds."""
    from ..load import load_scene
    from ..options import render_options

    t = time.perf_counter()
    path = os.path.join(folder, ex.scene)
    scene = load_scene(path if os.path.exists(path) else ex.scene)
    if ex.kind == "strips":
        from ..pipeline import export

        for name in ("strips.ply", "strips-ascii.ply"):
            export(load_scene(os.path.join(folder, name)), render_options(**ex.options))
    elif ex.kind == "info":
        from ..info import scene_info

        scene_info(scene)
    elif ex.kind == "cells":
        from ..info import cells_info

        cells_info(scene, None, None)
    else:
        from ..pipeline import export

        export(scene, render_options(**ex.options))
    return time.perf_counter() - t


def _run_share(exercises: list[Exercise], folder: str) -> tuple[list, set]:
    import warnings

    warnings.simplefilter("ignore")
    return [(ex.label, run_exercise(ex, folder)) for ex in exercises], called_here()


def warm(workers: int = 2, progress: Callable[[str], None] | None = None
         ) -> tuple[list[tuple[str, float]], set]:
    """Run ``COMMON`` here, then ``EXERCISES`` over ``workers`` processes (each loads the
    shared kernels from the cache ``COMMON`` filled and compiles its own: two cores compile
    two kernels at once), reporting each exercise to ``progress``. Returns (label, seconds)
    per exercise, in the order they ended, and the kernels the exercises' processes had
    code for (``unreached`` tells the others)."""
    import warnings

    say = progress or (lambda _line: None)
    total = len(EXERCISES) + 1
    done = []
    unwritten = byte_compile()
    say("bytecode of every module written" if not unwritten else
        "bytecode not written in " + ", ".join(unwritten) + " (not writable)")
    with tempfile.TemporaryDirectory(prefix="vrender-warmup-") as folder:
        _write_files(folder)
        if workers <= 1:
            for ex in (COMMON,) + EXERCISES:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    done.append((ex.label, run_exercise(ex, folder)))
                say(f"[{len(done)}/{total}] {ex.label}: {done[-1][1]:.1f} s")
            return done, called_here()
        # one exercise per task (or a group that shares kernels), so that the progress
        # comes as each one ends; the first starts beside ``COMMON``
        with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
            shares = tasks()
            futures = [pool.submit(_run_share, shares[0], folder)]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                seconds = run_exercise(COMMON, folder)
            done.append((COMMON.label, seconds))
            say(f"[1/{total}] {COMMON.label}: {seconds:.1f} s")
            called = called_here()
            futures += [pool.submit(_run_share, share, folder) for share in shares[1:]]
            for f in as_completed(futures):
                ran, theirs = f.result()
                called |= theirs
                for label, seconds in ran:
                    done.append((label, seconds))
                    say(f"[{len(done)}/{total}] {label}: {seconds:.1f} s")
    return done, called

"""Property-based fuzzing of the loaders and of every kernel on random and adversarial input.

Loaders: random OBJ text, and valid files of every format with bytes cut, flipped or
inserted, and glTF documents with a value anywhere replaced by a random one: each load gives
a valid Scene or a one-line SceneError naming the file, and no other warning than a
SceneWarning. Scenes: ``make_scene`` on arbitrary arrays, likewise.

Kernels: clipping, culling and rasterising on huge and tiny coordinates, coincident and
collinear points, polygons exactly on a clip plane or through the eye; no crash, no NaN out,
pixels written only inside the viewport. The whole pipeline on adversarial scenes and views,
and the three hidden-surface backends agreeing on scenes without ties.

The default profile runs a moderate number of examples; ``HYPOTHESIS_PROFILE=long`` (see
conftest.py) runs 50 times as many.
"""
from __future__ import annotations

import json
import math
import re
import os
import struct
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import event as hypothesis_event
from hypothesis import strategies as st

from vrender.renderer.stages import clip as clip_mod
from vrender.renderer.stages import cull as cull_mod
from vrender.renderer.stages import raster
from vrender.renderer.model.batch import Polys
from vrender.renderer.errors import RenderError, SceneError
from vrender.renderer.kernels.geometry import degenerate_faces
from vrender.renderer.load import load_file
from vrender.renderer.pipeline import RenderOptions, render
from vrender.renderer.model.scene import MAX_COORDINATE, SceneWarning, make_scene
from vrender.renderer.stages.view import STANDARD_VIEWS, look_at

LONG = os.environ.get("HYPOTHESIS_PROFILE") == "long"


def fuzz(examples: int):
    """Settings of one property: ``examples`` by default, 50 times as many in the long
    campaign."""
    return settings(max_examples=examples * 50 if LONG else examples, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.filter_too_much])


def event(what: str) -> None:
    """Count an outcome for --hypothesis-show-statistics (also outside a property)."""
    try:
        hypothesis_event(what)
    except Exception:  # noqa: BLE001 - called from a plain test
        pass


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


# ================================================================== scene invariants

def assert_valid_scene(scene):
    """What every later stage relies on, whatever file the scene came from."""
    V = scene.n_vertices
    assert scene.positions.shape == (V, 3)
    assert np.isfinite(scene.positions).all()
    assert np.abs(scene.positions).max(initial=0) <= MAX_COORDINATE
    start, vert = scene.poly_start, scene.poly_vert
    assert scene.n_faces >= 1 and start[0] == 0 and start[-1] == len(vert)
    assert np.all(np.diff(start) >= 3)
    assert vert.min() >= 0 and vert.max() < V
    assert len(scene.face_material) == scene.n_faces
    assert 0 <= scene.face_material.min() and scene.face_material.max() < len(scene.materials)
    ps = scene.part_start
    assert ps[0] == 0 and ps[-1] == scene.n_faces and np.all(np.diff(ps) >= 0)
    assert len(scene.part_names) == len(ps) - 1
    for arr, width in ((scene.vertex_colors, 4), (scene.vertex_normals, 3), (scene.uv, 2)):
        if arr is not None:
            assert arr.shape == (V, width) and np.isfinite(arr).all()
    if scene.vertex_colors is not None:
        assert 0 <= scene.vertex_colors.min() and scene.vertex_colors.max() <= 1
    assert not degenerate_faces(scene.positions, start, vert).any()


def load_or_refuse(path: Path):
    """Load a file: a valid Scene, or a one-line SceneError naming the file; only scene
    warnings on the way."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            scene = load_file(path)
        except SceneError as err:
            text = str(err)
            assert "\n" not in text and text.strip()
            assert str(path) in text or ".mtl" in text, text
            event("refused")
            return None
    stray = [w for w in caught if not issubclass(w.category, SceneWarning)]
    assert not stray, [str(w.message) for w in stray]
    assert_valid_scene(scene)
    event("loaded")
    return scene


# ================================================================== OBJ text

NUMBER_WORDS = st.sampled_from(["0", "-0", "1", "-1", "0.5", "1e-320", "1e-200", "1e150",
                                "1e308", "1e400", "-1e400", "nan", "inf", "-inf", "1,5", "x",
                                "0x10", "1e", "--1", "255"])
numbers = st.one_of(st.floats(-10, 10, allow_nan=False).map(repr), NUMBER_WORDS,
                    st.integers(-3, 3).map(str))
index = st.one_of(st.integers(-12, 12).map(str), st.sampled_from(["", "x", "1.5", "99999999999999999999"]))


@st.composite
def obj_corner(draw):
    v = draw(index)
    form = draw(st.integers(0, 4))
    if form == 0:
        return v
    if form == 1:
        return f"{v}/{draw(index)}"
    if form == 2:
        return f"{v}//{draw(index)}"
    if form == 3:
        return f"{v}/{draw(index)}/{draw(index)}"
    return draw(st.sampled_from(["/", "//", "1/", "/1", "1///2", "1/2/3/4"]))


@st.composite
def obj_line(draw):
    kind = draw(st.sampled_from(["v", "v", "v", "vt", "vn", "f", "f", "f", "usemtl", "mtllib",
                                 "o", "g", "s", "#", "", "l", "cont", "junk"]))
    if kind in ("v", "vt", "vn"):
        n = draw(st.integers(0, 8))
        return kind + " " + " ".join(draw(numbers) for _ in range(n))
    if kind == "f":
        n = draw(st.integers(0, 7))
        return "f " + " ".join(draw(obj_corner()) for _ in range(n))
    if kind in ("usemtl", "o", "g"):
        return f"{kind} {draw(st.sampled_from(['', 'a', 'b c', 'Ümlaut']))}"
    if kind == "mtllib":
        return "mtllib no-such-library.mtl"
    if kind == "cont":
        return "f 1 2 \\"
    if kind == "junk":
        return draw(st.text(st.characters(codec="utf-8", exclude_categories=["Cs"]),
                            max_size=12))
    return kind + " 1 2"


# a valid block first, so that many files load and the damage is checked in context
SQUARE = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"


@fuzz(150)
@given(st.booleans(), st.lists(obj_line(), max_size=25))
def test_random_obj_text_loads_or_is_refused_in_one_line(folder, square_first, lines):
    path = folder / "random.obj"
    path.write_text((SQUARE + "f 1 2 3 4\n" if square_first else "") + "\n".join(lines),
                    encoding="utf-8")
    load_or_refuse(path)


# ================================================================== damaged files

def seed_files():
    """A small valid file of each format, as bytes, written here without trimesh."""
    import base64

    tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.5]], "<f4")
    idx = np.array([0, 1, 2, 1, 3, 2], "<u4")
    data = tri.tobytes() + idx.tobytes()
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
           "nodes": [{"mesh": 0, "translation": [1, 2, 3]}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
           "buffers": [{"byteLength": len(data)}],
           "bufferViews": [{"buffer": 0, "byteLength": 48},
                           {"buffer": 0, "byteOffset": 48, "byteLength": 24}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4,
                          "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0.5]},
                         {"bufferView": 1, "componentType": 5125, "count": 6,
                          "type": "SCALAR"}]}
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    body = struct.pack("<II", len(text), 0x4E4F534A) + text + \
        struct.pack("<II", len(data), 0x004E4942) + data
    glb = struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body
    embedded = json.loads(json.dumps(doc))
    embedded["buffers"][0]["uri"] = ("data:application/octet-stream;base64,"
                                     + base64.b64encode(data).decode())
    ply_head = ("ply\nformat {} 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                "property float z\nelement face 2\nproperty list uchar int vertex_indices\n"
                "end_header\n")
    ply_ascii = ply_head.format("ascii") + "0 0 0\n1 0 0\n0 1 0\n1 1 0.5\n3 0 1 2\n3 1 3 2\n"
    ply_bin = ply_head.format("binary_little_endian").encode() + tri.tobytes() + b"".join(
        bytes([3]) + np.array(f, "<i4").tobytes() for f in ([0, 1, 2], [1, 3, 2]))
    facets = [tri[[0, 1, 2]], tri[[1, 3, 2]]]
    stl = b"fuzz".ljust(80, b" ") + struct.pack("<I", 2) + b"".join(
        struct.pack("<12fH", 0, 0, 1, *f.ravel(), 0) for f in facets)
    stl_ascii = "solid s\n" + "".join(
        "facet normal 0 0 1\nouter loop\n" + "".join(f"vertex {x} {y} {z}\n" for x, y, z in f)
        + "endloop\nendfacet\n" for f in facets) + "endsolid s\n"
    off = "OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0.5\n3 0 1 2\n3 1 3 2\n"
    obj = ("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0.5\nvt 0 0\nvt 1 0\nvt 0 1\n"
           "vn 0 0 1\nusemtl red\nf 1/1/1 2/2/1 3/3/1\nf 2/2/1 4/1/1 3/3/1\n")
    return {"seed.glb": glb, "seed.gltf": json.dumps(embedded).encode(),
            "seed.ply": ply_bin, "seedascii.ply": ply_ascii.encode(), "seed.stl": stl,
            "seedascii.stl": stl_ascii.encode(), "seed.off": off.encode(),
            "seed.obj": obj.encode()}


SEEDS = seed_files()


def test_the_seed_files_load(folder):
    (folder / "m.mtl").write_text("newmtl red\nKd 1 0 0\n")
    for name, data in SEEDS.items():
        path = folder / name
        path.write_bytes(data)
        assert load_or_refuse(path) is not None, name


@st.composite
def damage(draw, data: bytes) -> bytes:
    """Cut, flip, overwrite with an extreme number, insert or repeat bytes, a few times."""
    data = bytearray(data)
    for _ in range(draw(st.integers(1, 4))):
        what = draw(st.sampled_from(["cut", "flip", "number", "insert", "repeat"]))
        at = draw(st.integers(0, max(len(data) - 1, 0)))
        if what == "cut":
            data = data[:at]
        elif what == "flip" and data:
            data[at] ^= 1 << draw(st.integers(0, 7))
        elif what == "number":
            word = draw(st.sampled_from([struct.pack("<I", 0xFFFFFFFF), struct.pack("<I", 0),
                                         struct.pack("<f", math.nan),
                                         struct.pack("<f", math.inf),
                                         struct.pack("<i", -1), struct.pack("<I", 1 << 30),
                                         b"nan", b"1e999", b"-1", b"99999999"]))
            data[at:at + len(word)] = word
        elif what == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=8))
        elif what == "repeat":
            data[at:at] = data[at:at + draw(st.integers(1, 32))]
    return bytes(data)


@fuzz(60)
@given(st.sampled_from(sorted(SEEDS)), st.data())
def test_damaged_files_load_or_are_refused_in_one_line(folder, name, data):
    (folder / "m.mtl").write_text("newmtl red\nKd 1 0 0\n")
    path = folder / f"damaged-{name}"
    path.write_bytes(data.draw(damage(SEEDS[name])))
    load_or_refuse(path)


JSON_VALUES = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-2 ** 63, 2 ** 64),
              st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=6),
              st.sampled_from([0, -1, 1, 2 ** 31, 10 ** 12, "data:", "../x.bin",
                               "http://127.0.0.1:9/x", "/etc/passwd", "VEC3", 5126])),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner,
                                                                 max_size=3),
    max_leaves=6)


def paths_in(doc, prefix=()):
    """Every place in a JSON document, as a tuple of keys and indices."""
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from paths_in(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from paths_in(v, prefix + (i,))


GLTF_DOC = json.loads(SEEDS["seed.gltf"])
GLTF_PATHS = [p for p in paths_in(GLTF_DOC) if p]


@fuzz(80)
@given(st.lists(st.tuples(st.sampled_from(GLTF_PATHS), JSON_VALUES), min_size=1, max_size=3))
def test_gltf_documents_with_any_value_replaced_load_or_are_refused(folder, edits):
    doc = json.loads(json.dumps(GLTF_DOC))
    for where, value in edits:
        node = doc
        try:
            for key in where[:-1]:
                node = node[key]
            node[where[-1]] = value
        except (KeyError, IndexError, TypeError):
            continue  # an earlier edit changed the shape above this place
    path = folder / "edited.gltf"
    path.write_text(json.dumps(doc))
    load_or_refuse(path)


# ================================================================== make_scene

EXTREMES = [0.0, -0.0, 1.0, -1.0, 1e-300, 5e-324, 1e150, -1e150, 1e151, 1e308, math.inf,
            -math.inf, math.nan]
coordinate = st.one_of(st.integers(-2, 2).map(float), st.sampled_from(EXTREMES),
                       st.floats(-1e3, 1e3, allow_nan=False))


@fuzz(150)
@given(st.lists(st.tuples(coordinate, coordinate, coordinate), max_size=8),
       st.lists(st.lists(st.integers(-2, 9), max_size=6), max_size=6))
def test_make_scene_accepts_only_what_the_pipeline_can_draw(points, faces):
    positions = np.array(points, float).reshape(-1, 3)
    start = np.concatenate([[0], np.cumsum([len(f) for f in faces])]).astype(np.int64)
    vert = np.array([i for f in faces for i in f], np.int64)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            scene = make_scene("fuzz", positions, start, vert)
        except SceneError as err:
            assert "\n" not in str(err) and str(err).startswith("fuzz: ")
            return
    assert all(issubclass(w.category, SceneWarning) for w in caught)
    assert_valid_scene(scene)


# ================================================================== clipping

# values that sit exactly on clip planes, tiny and huge ones
plane_values = st.sampled_from([0.0, -0.0, 1.0, -1.0, 1e-300, -1e-300, 1e-150, 1e150,
                                -1e150, 0.5])
clip_coord = st.one_of(st.floats(-4, 4, allow_nan=False), plane_values,
                       st.floats(-1e12, 1e12, allow_nan=False))


@st.composite
def clip_polygons(draw):
    """Convex polygons in clip space: random ones, ones whose vertices sit on a plane
    (x = w, z = 0, z = w), through the eye (w = 0), collinear and with coincident points."""
    polys = []
    for _ in range(draw(st.integers(1, 6))):
        kind = draw(st.sampled_from(["random", "on-plane", "eye", "collinear", "coincident"]))
        n = draw(st.integers(3, 6))
        rows = np.array([[draw(clip_coord) for _ in range(4)] for _ in range(n)])
        if kind == "on-plane":
            p = draw(st.integers(0, 5))
            w = abs(rows[:, 3]) + 0.5
            rows[:, 3] = w
            if p < 4:
                rows[:, p // 2] = w if p % 2 else -w
            elif p == 4:
                rows[:, 2] = 0.0
            else:
                rows[:, 2] = w
        elif kind == "eye":
            rows[0] = 0.0
            rows[:, 3] = np.where(np.arange(n) % 2, -1.0, 1.0) * abs(rows[:, 3])
        elif kind == "collinear":
            t = np.linspace(0, 1, n)[:, None]
            rows = rows[0] + t * (rows[1] - rows[0])
        elif kind == "coincident":
            rows[1:3] = rows[0]
        polys.append(rows)
    return polys


def clip_batch(polygons):
    xyzw = np.concatenate(polygons).astype(float)
    start = np.concatenate([[0], np.cumsum([len(p) for p in polygons])]).astype(np.int64)
    return Polys(xyzw=xyzw, attr=xyzw.copy(), start=start,
                 vert=np.arange(len(xyzw), dtype=np.int64),
                 face=np.arange(len(polygons), dtype=np.int64), space="clip",
                 attr_names=("x", "y", "z", "w"))


@fuzz(300)
@given(clip_polygons(), st.sampled_from([clip_mod.ALL, clip_mod.NEAR | clip_mod.FAR,
                                         clip_mod.NEAR, clip_mod.SIDES]))
def test_clipping_adversarial_polygons_gives_finite_polygons_inside_the_volume(polygons,
                                                                                mask):
    batch = clip_batch(polygons)
    with np.errstate(all="raise"):
        out, stats = clip_mod.clip(batch, mask)
    used = out.xyzw[out.vert]
    assert np.isfinite(used).all()
    assert np.all(np.diff(out.start) >= 3)
    # in the input order, each input polygon at most once
    assert np.all(np.diff(out.face) > 0)
    d = used @ clip_mod.PLANES.T
    active = [(mask >> p) & 1 for p in range(6)]
    # a cut vertex is on its plane up to rounding relative to the polygon it was cut from
    source = np.array([np.abs(polygons[f]).max() for f in out.face])
    scale = np.repeat(source, np.diff(out.start))[:, None]
    assert np.all(d[:, np.array(active, bool)] >= -1e-12 * scale), "a vertex outside a plane"
    # the attributes (here the position itself) are interpolated with the position
    assert np.all(np.abs(out.attr[out.vert] - used) <= 1e-12 * scale)
    # polygons wholly inside are kept untouched
    inside = [i for i, p in enumerate(polygons)
              if np.all((p @ clip_mod.PLANES.T)[:, np.array(active, bool)] >= 0)]
    assert set(inside) <= set(out.face.tolist())


# ================================================================== culling

npc_coord = st.one_of(st.floats(-2, 2, allow_nan=False), st.integers(-2, 2).map(float),
                      st.sampled_from([1e-300, -1e-300, 1e-160, 1e100, -1e100, 0.0]))


@st.composite
def npc_polygons(draw):
    """Convex polygons in NPC, as clipping leaves them: the hull of random points, either
    way round, sometimes with a repeated vertex, sometimes collinear (edge-on)."""
    from vrender.renderer.kernels.geometry import convex_hull_2d

    polys = []
    for _ in range(draw(st.integers(1, 8))):
        n = draw(st.integers(3, 7))
        xy = np.array([[draw(npc_coord), draw(npc_coord)] for _ in range(n)])
        kind = draw(st.sampled_from(["hull", "hull", "repeated", "collinear"]))
        if kind == "collinear":
            t = np.linspace(0, 1, n)[:, None]
            ring = xy[0] + t * (xy[1] - xy[0])
        else:
            hull = convex_hull_2d(xy)
            ring = xy[hull] if len(hull) >= 3 else xy[:3]
            if kind == "repeated":
                ring = np.vstack([ring[:1], ring])
        if draw(st.booleans()):
            ring = ring[::-1]
        rows = np.ones((len(ring), 4))
        rows[:, :2] = ring
        rows[:, 2] = draw(st.floats(0, 1))
        polys.append(rows)
    return polys


def shoelace(p):
    x, y = p[:, 0], p[:, 1]
    return float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


@fuzz(300)
@given(npc_polygons(), st.booleans())
def test_culling_keeps_the_front_faces_and_drops_the_edge_on_ones(polygons, back_faces):
    batch = clip_batch(polygons).replace(space="npc")
    out, stats = cull_mod.cull(batch, back_faces=back_faces)
    areas = cull_mod.signed_areas(batch)
    assert not np.isnan(areas).any()
    kept = set(out.face.tolist())
    for i, p in enumerate(polygons):
        a = shoelace(p)
        scale = np.abs(p[:, :2]).max() ** 2
        # slivers, and areas near the bottom of the double range, are a matter of rounding
        if abs(a) <= max(1e-9 * scale, 1e-290) or not np.isfinite(a) or \
                not np.isfinite(scale):
            continue  # the sign of a sliver is a matter of rounding
        assert (i in kept) == (a > 0 or not back_faces), (i, a)
    assert stats["culled"] == len(polygons) - len(kept)


@fuzz(150)
@given(npc_polygons())
def test_reversing_every_polygon_swaps_front_and_back(polygons):
    batch = clip_batch(polygons).replace(space="npc")
    flipped = clip_batch([p[::-1] for p in polygons]).replace(space="npc")
    front = set(cull_mod.cull(batch, True)[0].face.tolist())
    back = set(cull_mod.cull(flipped, True)[0].face.tolist())
    edge_on = set(range(len(polygons))) - set(cull_mod.cull(batch, False)[0].face.tolist())
    # slivers (area below rounding of their coordinates) may come out either way
    clear = {i for i, p in enumerate(polygons)
             if abs(shoelace(p)) > max(1e-9 * np.abs(p[:, :2]).max() ** 2, 1e-290)}
    assert not front & back & clear
    assert clear <= front | back | edge_on


# ================================================================== rasterising

device_coord = st.one_of(st.floats(-20, 40, allow_nan=False), st.integers(-4, 40).map(float),
                         st.integers(-80, 80).map(lambda k: k / 2),  # pixel centres, edges
                         st.sampled_from([1e300, -1e300, 1e9, -1e9, 2.0 ** 23, 1e-300,
                                          math.inf, -math.inf, math.nan]))
depth_value = st.one_of(st.floats(0, 1), st.sampled_from([0.0, 1.0, math.nan, 1e30, -1e30]))


@st.composite
def device_triangles(draw):
    n = draw(st.integers(1, 8))
    xyzw = np.array([[draw(device_coord), draw(device_coord), draw(depth_value),
                      draw(st.sampled_from([1.0, 0.5, 2.0, 1e-6]))] for _ in range(3 * n)])
    tri = np.arange(3 * n).reshape(n, 3)
    if draw(st.booleans()):
        tri[0, 2] = tri[0, 1]  # a repeated vertex
    return xyzw, tri


PAD = 8


def raster_padded(xyzw, tri, width, height, depth_test, bits, bary):
    """``rasterize`` with its kernel given buffers larger than the viewport, so that what
    it writes outside the width x height corner shows: the kernel is wrapped for the call,
    each (height, width, ...) frame buffer handed to it swapped for a padded one, whatever
    the kernel's other arguments are. Returns the frame and the padding of each buffer."""
    kernel = raster._raster
    margins = []

    def padded(*args):
        args = list(args)
        swaps = []
        for i, a in enumerate(args):
            # the frame buffers: 32-bit arrays of the viewport's shape (the triangle and
            # vertex tables are 64-bit)
            if isinstance(a, np.ndarray) and a.ndim >= 2 and a.shape[:2] == (height, width) \
                    and a.dtype in (np.int32, np.float32):
                # a value no render writes around the viewport, which starts as handed over
                # (the kernel clears it itself, or it holds the depths to start from)
                fill = a.dtype.type(0x5A5A5A5A if a.dtype == np.int32 else 1234.5)
                big = np.full((height + PAD, width + PAD) + a.shape[2:], fill, a.dtype)
                big[:height, :width] = a
                swaps.append((a, big, fill))
                args[i] = big
        kernel(*args)
        for a, big, fill in swaps:
            a[...] = big[:height, :width]
            outside = np.ones(big.shape[:2], bool)
            outside[:height, :width] = False
            margins.append((big[outside], fill))

    raster._raster = padded
    try:
        frame = raster.rasterize(xyzw, tri, width, height, depth_test=depth_test,
                                 depth_bits=bits, want_bary=bary, threads=2)
    finally:
        raster._raster = kernel
    return frame, margins


@fuzz(300)
@given(device_triangles(), st.integers(1, 24), st.integers(1, 24), st.booleans(),
       st.sampled_from([24, 32]), st.booleans())
def test_the_rasteriser_writes_only_inside_the_viewport(tris, width, height, depth_test,
                                                        bits, bary):
    xyzw, tri = tris
    frame, margins = raster_padded(xyzw, tri, width, height, depth_test, bits, bary)
    assert margins, "the kernel was not handed the frame buffers"
    for outside, fill in margins:
        assert np.all(outside == fill), "a pixel outside the viewport was written"
    seen = frame.tri_id
    assert seen.min() >= -1 and seen.max() < len(tri)
    # a pixel belongs to a triangle whose vertices are all finite, inside its bounding box
    for t in np.unique(seen[seen >= 0]):
        v = xyzw[tri[t]]
        assert np.isfinite(v).all()
        ys, xs = np.nonzero(seen == t)
        lo = np.clip(v[:, :2].min(axis=0), -2.0 ** 23, 2.0 ** 23)
        hi = np.clip(v[:, :2].max(axis=0), -2.0 ** 23, 2.0 ** 23)
        assert np.all(xs + 0.5 >= lo[0] - 0.01) and np.all(xs + 0.5 <= hi[0] + 0.01)
        assert np.all(ys + 0.5 >= lo[1] - 0.01) and np.all(ys + 0.5 <= hi[1] + 0.01)
    if bary:
        assert np.isfinite(frame.bary[seen >= 0]).all()


@fuzz(200)
@given(device_triangles(), st.sampled_from([24, 32]))
def test_rasterised_depths_are_finite_where_the_vertices_are(tris, bits):
    xyzw, tri = tris
    frame = raster.rasterize(xyzw, tri, 24, 24, depth_bits=bits, want_bary=True)
    hit = frame.tri_id >= 0
    if bits == 32:
        # a triangle's depth plane at its pixel centres, unless the depths are absurd
        sane = np.abs(np.nan_to_num(xyzw[:, 2], nan=1e30)) < 1e20
        ok = hit & sane[tri[np.maximum(frame.tri_id, 0)]].all(axis=-1)
        assert np.isfinite(frame.depth[ok]).all()
    else:
        assert frame.depth[hit].min(initial=0) >= 0
        assert frame.depth[hit].max(initial=0) <= (1 << 24) - 1


# ================================================================== the whole pipeline

SCALES = [1e-140, 1e-9, 1.0, 1e9, 1e140]


@st.composite
def adversarial_scenes(draw):
    """Triangles and quads on a coarse grid (coincident, collinear and coplanar points,
    polygons sharing edges or lying in one plane), at a tiny or huge scale, maybe far from
    the origin; per-vertex colours sometimes."""
    n_faces = draw(st.integers(1, 10))
    grid = st.integers(-2, 2).map(float)
    n_vert = draw(st.integers(3, 12))
    base = np.array([[draw(grid), draw(grid), draw(grid)] for _ in range(n_vert)])
    if draw(st.booleans()):
        base = base + np.array([[draw(st.floats(-0.5, 0.5)) for _ in range(3)]
                                for _ in range(n_vert)])
    scale = draw(st.sampled_from(SCALES))
    offset = draw(st.sampled_from([0.0, 0.0, 10.0, 1e6])) * scale
    positions = base * scale + offset
    faces = [draw(st.lists(st.integers(0, n_vert - 1), min_size=3, max_size=4, unique=True))
             for _ in range(n_faces)]
    start = np.concatenate([[0], np.cumsum([len(f) for f in faces])]).astype(np.int64)
    vert = np.array([i for f in faces for i in f], np.int64)
    colours = None
    if draw(st.booleans()):
        colours = np.array([[draw(st.floats(0, 1)) for _ in range(3)] + [1.0]
                            for _ in range(n_vert)], np.float32)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SceneWarning)
        try:
            return make_scene("fuzz", positions, start, vert, vertex_colors=colours)
        except SceneError:
            return None


@st.composite
def adversarial_views(draw, scene):
    """A standard view, or a perspective from a scene vertex (polygons through the eye),
    from the middle of the scene, or from far away."""
    if draw(st.booleans()):
        return STANDARD_VIEWS[draw(st.sampled_from(sorted(STANDARD_VIEWS)))]
    lo, hi = scene.bounds()
    size = float(np.max(hi - lo)) or 1.0
    where = draw(st.sampled_from(["vertex", "centre", "far", "face"]))
    if where == "vertex":
        eye = scene.positions[draw(st.integers(0, scene.n_vertices - 1))]
    elif where == "centre":
        eye = (lo + hi) / 2
    elif where == "face":
        f = draw(st.integers(0, scene.n_faces - 1))
        eye = scene.positions[scene.poly_vert[scene.poly_start[f]:scene.poly_start[f + 1]]
                              ].mean(axis=0)
    else:
        eye = (lo + hi) / 2 + size * np.array([3.0, -2.0, 1.5])
    direction = np.array([draw(st.sampled_from([-1.0, 0.0, 1.0, 0.3])) for _ in range(3)])
    assume(np.any(direction != 0))
    target = eye + direction * size
    up = draw(st.sampled_from([(0, 0, 1), (0, 1, 0), (1, 0, 0)]))
    try:
        return look_at(tuple(eye), tuple(target), up,
                       draw(st.sampled_from([10.0, 60.0, 170.0])))
    except RenderError:  # up along the line of sight: refused, rightly
        assume(False)


def assert_valid_picture(result, scene, size, ssaa):
    W, H = size
    assert result.rgba.shape == (H, W, 4) and result.rgba.dtype == np.uint8
    assert result.tri_id.shape == (H * ssaa, W * ssaa)
    assert result.tri_id.min() >= -1 and result.tri_id.max() < len(result.tri_face)
    fid = result.face_id
    assert fid.min() >= -1 and fid.max() < scene.n_faces
    hit = result.tri_id >= 0
    depth = result.depth[hit].astype(float)
    assert np.isfinite(depth).all()
    if result.depth.dtype == np.float32:
        assert depth.min(initial=0.5) >= -1e-3 and depth.max(initial=0.5) <= 1 + 1e-3


@fuzz(120)
@given(st.data())
def test_the_pipeline_draws_adversarial_scenes_from_adversarial_views(data):
    scene = data.draw(adversarial_scenes())
    assume(scene is not None)
    vm = data.draw(adversarial_views(scene))
    size = (data.draw(st.integers(1, 40)), data.draw(st.integers(1, 30)))
    ssaa = data.draw(st.sampled_from([1, 1, 2]))
    opts = RenderOptions(view=vm, size=size, ssaa=ssaa,
                         hsr=data.draw(st.sampled_from(["zbuffer", "depthsort", "bsp"])),
                         cull=data.draw(st.sampled_from([None, False, True])),
                         clip=data.draw(st.sampled_from(["none", "front", "back", "both"])),
                         frame=data.draw(st.sampled_from(["fit", "window"])),
                         shading=data.draw(st.sampled_from(["auto", "flat", "gouraud"])))
    if opts.backend.value == "zbuffer":  # the depth's precision is the z-buffer's only
        opts = opts.replace(depth_bits=data.draw(st.sampled_from([24, 32])))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # underflow to zero or a subnormal is harmless, and numpy's default is to ignore it
        with np.errstate(over="warn", invalid="warn", divide="warn", under="ignore"):
            try:
                result = render(scene, opts)
            except RenderError as err:
                assert "\n" not in str(err)
                event("refused: " + re.sub(r"[-+\d.e]{2,}", "#", str(err))[:70])
                return
    assert not [str(w.message) for w in caught], "numpy warned on the way"
    assert_valid_picture(result, scene, size, ssaa)
    event("drawn")


@fuzz(150)
@given(st.data())
def test_the_geometry_stages_give_finite_npc_for_views_through_the_polygons(data):
    """World -> clip -> clipped -> NPC for adversarial scenes seen from their own vertices,
    faces and middle: every vertex left is finite, with w > 0, inside the depth range."""
    from vrender.renderer.model import batch
    from vrender.renderer.stages import project, transform
    from vrender.renderer.stages.view import resolve

    scene = data.draw(adversarial_scenes())
    assume(scene is not None)
    vm = data.draw(adversarial_views(scene))
    sides = data.draw(st.booleans())
    try:
        viewing = resolve(vm, scene.bounds())
    except RenderError:
        return
    mask = clip_mod.NEAR | clip_mod.FAR | (clip_mod.SIDES if sides else 0)
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        polys, codes = transform.to_clip(batch.from_scene(scene), viewing.clip_from_world,
                                         mask)
        # cut vertices are on their planes up to rounding of the coordinates they are cut
        # from
        tol = 1e-12 * np.abs(polys.xyzw[polys.vert]).max()
        polys, _ = clip_mod.clip(polys, mask, codes)
        npc = project.to_npc(polys)
    h = polys.xyzw[polys.vert]
    assert np.all(h[:, 3] > 0)
    assert np.all(h[:, 2] >= -tol) and np.all(h[:, 2] <= h[:, 3] + tol)
    if sides:
        assert np.all(np.abs(h[:, :2]) <= h[:, 3:] + tol)
    assert np.isfinite(npc.xyzw[npc.vert]).all()


def two_boxes_and_a_sphere():
    """Two crossing boxes and a sphere above them: (V, 3) vertices and a list of faces."""
    from scenes_for_tests import box, uv_sphere

    verts, faces = [], []
    for (v, f), shift in ((box((0, 0, 0), (2, 1, 1)), (0, 0, 0)),
                          (box((0.5, -1, 0.25), (1, 2, 0.75)), (0, 0, 0)),
                          (uv_sphere(8, 12, 0.6), (1, 0.5, 1.8))):
        faces += [[len(verts) + i for i in face] for face in f]
        verts += list(np.asarray(v, float) + shift)
    return np.array(verts), faces


@pytest.mark.parametrize("hsr", [
    "zbuffer",
    "depthsort",
    "bsp"])
def test_scaling_a_scene_by_a_power_of_two_changes_no_pixel(hsr):
    """A fitted parallel view of a scene scaled by 2^k is the same picture to the bit: every
    operation scales exactly, from 2^-460 (about 1e-138) to 2^460 (about 3e138)."""
    from scenes_for_tests import scene_from

    v, f = two_boxes_and_a_sphere()
    pictures = {}
    for k in (0, -460, -200, -30, 30, 200, 460):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            scene = scene_from(v * 2.0 ** k, f)
            result = render(scene, RenderOptions(view="trimetric", size=(64, 48), hsr=hsr))
        pictures[k] = result.face_id
        assert (result.face_id >= 0).sum() > 500
    for k, picture in pictures.items():
        assert np.array_equal(picture, pictures[0]), f"scale 2^{k}"


# ================================================================== backends agree

def rotation(q):
    q = np.asarray(q, float)
    q = q / np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


@st.composite
def scenes_without_ties(draw):
    """Triangles in distinct parallel planes (nothing intersects, nothing is coplanar),
    turned and scaled as a whole; each triangle its own face."""
    n = draw(st.integers(2, 8))
    levels = draw(st.lists(st.integers(0, 12), min_size=n, max_size=n, unique=True))
    tris = []
    for level in levels:
        xy = np.array([[draw(st.floats(-1, 1)), draw(st.floats(-1, 1))] for _ in range(3)])
        area = (xy[1, 0] - xy[0, 0]) * (xy[2, 1] - xy[0, 1]) - \
            (xy[2, 0] - xy[0, 0]) * (xy[1, 1] - xy[0, 1])
        assume(abs(area) > 0.05)
        tris.append(np.c_[xy, np.full(3, level * 0.25)])
    q = [draw(st.floats(-1, 1)) for _ in range(4)]
    assume(np.linalg.norm(q) > 0.1)
    # in front of every standard perspective's eye (the nearest is 35 units from the origin)
    scale = draw(st.sampled_from([1.0, 1e-3, 10.0]))
    points = np.concatenate(tris) @ rotation(q).T * scale
    n_tri = len(tris)
    return make_scene("layers", points, np.arange(0, 3 * n_tri + 1, 3), np.arange(3 * n_tri))


PARALLEL_AND_PERSPECTIVE = ["isometric", "dimetric", "trimetric", "orthox", "orthoy",
                            "orthoz", "cabinet", "xCavalier", "onepoint", "twopoints",
                            "threepoints"]


@fuzz(40)
@given(scenes_without_ties(), st.sampled_from(PARALLEL_AND_PERSPECTIVE))
def test_the_three_backends_agree_on_scenes_without_ties(scene, view):
    """z-buffer, depth-sort and BSP see the same face at every pixel (SPEC §5): with no
    intersections and no coplanar faces the painter's order is the per-pixel order, and all
    three draw with the same rasteriser."""
    opts = dict(view=view, size=(48, 40), cull=False)
    seen = {hsr: render(scene, RenderOptions(hsr=hsr, **opts)).face_id
            for hsr in ("zbuffer", "depthsort", "bsp")}
    ref = seen["zbuffer"]
    for hsr in ("depthsort", "bsp"):
        differ = seen[hsr] != ref
        assert not differ.any(), f"{hsr} differs from zbuffer at {int(differ.sum())} pixels"


# ================================================================== what the fuzzing found

def test_clipping_a_star_that_crosses_every_side_many_times_stays_in_its_buffers():
    """A polygon that is not convex gains a vertex at every crossing, more than the one per
    plane of a convex one: the clipper's buffers grow instead of being overrun (which
    corrupted memory, and crashed a later, unrelated kernel)."""
    import shapely

    n = 16
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = np.where(np.arange(n) % 2, 0.2, 3.0)
    star = np.c_[r * np.cos(a), r * np.sin(a), np.full(n, 0.5), np.ones(n)]
    out, stats = clip_mod.clip(clip_batch([star]), clip_mod.ALL)
    assert stats["clipped"] == 1 and out.n_faces == 1
    kept = out.polygon(0)
    assert len(kept) > n + 7  # more than the room a convex polygon needs
    expected = shapely.Polygon(star[:, :2]).intersection(shapely.box(-1, -1, 1, 1)).area
    assert abs(shoelace(kept)) / 2 == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("thickness", [1e-3, 1e-12, 1e-30, 1e-140])
def test_the_perspective_depth_mapping_is_finite_for_a_scene_of_any_thickness(thickness):
    """A scene far thinner than its distance from the eye: 1/d at its near and far sides
    may round to the same number; the depth range is then deepened instead of dividing by
    their difference, zero."""
    from vrender.renderer.stages.view import resolve

    bounds = np.array([[0.0, 0.0, 0.0], [thickness] * 3])
    for view in ("onepoint", "twopoints", "threepoints"):
        viewing = resolve(STANDARD_VIEWS[view], bounds)
        assert np.isfinite(viewing.clip_from_world).all()
        assert viewing.n_near > viewing.n_far


def test_obj_vertex_colours_far_out_of_range_are_clipped_without_a_warning(folder):
    """'v x y z r g b' with b = 1e150 overflowed the float32 colour table: numpy's warning
    reached the user as 'render: warning: overflow encountered in cast'."""
    path = folder / "loud.obj"
    path.write_text("v 0 0 0 0 0 1e150\nv 1 0 0 0.5 0.5 0.5\nv 0 1 0 300 0 0\nf 1 2 3\n")
    scene = load_or_refuse(path)
    assert scene.vertex_colors.max() <= 1.0 and scene.vertex_colors.min() >= 0.0


@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_a_polygon_cut_into_an_unprojectable_vertex_is_dropped_not_drawn():
    """A triangle from the front plane to 1e140 behind the eye: clipping it at the near plane
    interpolates across 140 orders of magnitude, and rounding can put the cut vertex on the
    eye plane (w = 0), whose NPC coordinates are not finite. Culling drops it, so that no
    later stage (the depth-sort's grid first) meets a NaN."""
    scene = make_scene("far", np.array([[0, 0, 0], [0, 0, 1e140], [1e140, 0, 0]], float),
                       [0, 3], [0, 1, 2])
    from vrender.renderer.stages.view import STANDARD_VIEWS, with_fields

    # onepoint's septuple as the seed gives it, not carried onto this scene's size (SPEC §3)
    seeds = with_fields(STANDARD_VIEWS["onepoint"], name="onepoint as given")
    for hsr in ("zbuffer", "depthsort", "bsp"):
        result = render(scene, RenderOptions(view=seeds, size=(8, 8), hsr=hsr,
                                             clip="front"))
        assert result.stats["cull"]["not_finite"] == 1
        assert (result.tri_id >= 0).sum() == 0

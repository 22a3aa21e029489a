"""Property-based fuzzing of the loaders and of ``make_scene`` on random and adversarial input.

Random OBJ text, and valid files of every format with bytes cut, flipped or inserted, and
glTF documents with a value anywhere replaced by a random one: each load gives a valid Scene
or a one-line SceneError naming the file, and no other warning than a SceneWarning.
``make_scene`` on arbitrary arrays, likewise.

The default profile runs a moderate number of examples; ``HYPOTHESIS_PROFILE=long`` (see
conftest.py) runs 50 times as many.
"""
from __future__ import annotations

import json
import math
import struct
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fuzzing import event, fuzz
from vrender.renderer.errors import SceneError
from vrender.renderer.kernels.geometry import degenerate_faces
from vrender.renderer.load import load_file
from vrender.renderer.model.scene import MAX_COORDINATE, SceneWarning, make_scene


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


# ================================================================== what the fuzzing found

def test_obj_vertex_colours_far_out_of_range_are_clipped_without_a_warning(folder):
    """'v x y z r g b' with b = 1e150 overflowed the float32 colour table: numpy's warning
    reached the user as 'render: warning: overflow encountered in cast'."""
    path = folder / "loud.obj"
    path.write_text("v 0 0 0 0 0 1e150\nv 1 0 0 0.5 0.5 0.5\nv 0 1 0 300 0 0\nf 1 2 3\n")
    scene = load_or_refuse(path)
    assert scene.vertex_colors.max() <= 1.0 and scene.vertex_colors.min() >= 0.0

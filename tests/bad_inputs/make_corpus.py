"""Write the corpus of bad scene files beside this script (run it to regenerate them).

    .venv/bin/python tests/bad_inputs/make_corpus.py [FOLDER]

(FOLDER defaults to this script's folder.) Each file is small and damaged in one way; ``expected.toml`` says what ``render`` must do with
it. Everything is written byte by byte here, without trimesh, so that the files do not change
when a library does. Running the script again rewrites the same bytes.
"""
from __future__ import annotations

import base64
import json
import shutil
import struct
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DEST = HERE
FOLDERS = ("obj", "gltf", "glb", "ply", "stl", "off", "misc")

SQUARE = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
TRIANGLE = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]


def write(rel: str, data) -> None:
    path = DEST / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    path.write_bytes(data)


# ------------------------------------------------------------------------------- OBJ

def obj_files():
    good = SQUARE + "f 1 2 3\nf 1 3 4\n"
    write("obj/truncated-in-a-vertex.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1")
    write("obj/truncated-in-a-face.obj", SQUARE + "f 1 2 3\nf 1 3/")
    write("obj/index-out-of-range.obj", SQUARE + "f 1 2 3\nf 1 3 9\n")
    write("obj/index-negative.obj", SQUARE + "f -1 -2 -3\nf -1 -2 -5\n")
    write("obj/index-zero.obj", SQUARE + "f 0 1 2\n")
    write("obj/texture-index-out-of-range.obj", SQUARE + "vt 0 0\nf 1/1 2/2 3/1\n")
    write("obj/normal-index-out-of-range.obj", SQUARE + "vn 0 0 1\nf 1//1 2//1 3//4\n")
    write("obj/nan.obj", "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n")
    write("obj/inf.obj", "v 0 0 0\nv 1 0 0\nv 0 -inf 0\nf 1 2 3\n")
    write("obj/overflow.obj", "v 0 0 0\nv 1e400 0 0\nv 0 1 0\nf 1 2 3\n")
    write("obj/huge.obj", "v 0 0 0\nv 1e308 0 0\nv 0 1 0\nf 1 2 3\n")
    write("obj/two-vertex-face.obj", SQUARE + "f 1 2 3\nf 1 2\n")
    write("obj/one-vertex-face.obj", SQUARE + "f 4\n")
    write("obj/malformed-number.obj", "v 0 0 0\nv 1 0,5 0\nv 0 1 0\nf 1 2 3\n")
    write("obj/malformed-corner.obj", SQUARE + "f 1 2 three\n")
    write("obj/no-faces.obj", SQUARE + "vn 0 0 1\n")
    write("obj/comments-only.obj", "# nothing but a comment\n\n")
    write("obj/empty.obj", "")
    write("obj/binary.obj", b"\x7fELF\x02\x01\x01\x00" + bytes(range(256)))
    write("obj/all-degenerate.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\n")
    # one good square, one zero-area (collinear) face and one with a repeated vertex
    write("obj/some-degenerate.obj",
          SQUARE + "v 2 0 0\nf 1 2 3 4\nf 1 2 5\nf 1 1 3\n")
    write("obj/missing-mtl.obj", "mtllib gone.mtl\n" + SQUARE + "usemtl red\nf 1 2 3 4\n")
    write("obj/missing-texture.mtl", "newmtl painted\nKd 1 0 0\nmap_Kd no-such-image.png\n")
    write("obj/missing-texture.obj", "mtllib missing-texture.mtl\n" + SQUARE
          + "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl painted\nf 1/1 2/2 3/3 4/4\n")
    write("obj/bad-mtl.mtl", "newmtl red\nKd 1 zero 0\n")
    write("obj/bad-mtl.obj", "mtllib bad-mtl.mtl\n" + good)


# ------------------------------------------------------------------------------- glTF

def gltf_document(positions, indices, uri=None, count=None):
    """A one-triangle-mesh glTF 2.0 document and its binary buffer."""
    with np.errstate(over="ignore"):  # 1e300 as a float is inf, on purpose
        pos = np.asarray(positions, "<f4").tobytes()
    idx = np.asarray(indices, "<u4").tobytes()
    p = np.asarray(positions, float)
    finite = p[np.isfinite(p).all(axis=1)] if np.isfinite(p).any() else np.zeros((1, 3))
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "buffers": [{"byteLength": len(pos) + len(idx)}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": len(pos)},
                        {"buffer": 0, "byteOffset": len(pos), "byteLength": len(idx)}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "type": "VEC3",
             "count": len(p) if count is None else count,
             "min": finite.min(axis=0).tolist(), "max": finite.max(axis=0).tolist()},
            {"bufferView": 1, "componentType": 5125, "type": "SCALAR", "count": len(indices)},
        ],
    }
    if uri is not None:
        doc["buffers"][0]["uri"] = uri
    return doc, pos + idx


def glb_bytes(doc, binary, declared_length=None, bin_chunk_length=None):
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    binary += b"\0" * (-len(binary) % 4)
    body = struct.pack("<II", len(text), 0x4E4F534A) + text
    body += struct.pack("<II", len(binary) if bin_chunk_length is None else bin_chunk_length,
                        0x004E4942) + binary
    length = 12 + len(body) if declared_length is None else declared_length
    return struct.pack("<4sII", b"glTF", 2, length) + body


def gltf_files():
    doc, data = gltf_document(TRIANGLE, [0, 1, 2], uri="triangle.bin")
    write("gltf/triangle.bin", data)
    text = json.dumps(doc, indent=1)
    write("gltf/truncated.gltf", text[:len(text) // 2])
    write("gltf/not-json.gltf", "<?xml version='1.0'?><scene/>\n")
    write("gltf/version-1.gltf", json.dumps({**doc, "asset": {"version": "1.0"}}))

    def variant(name, **changes):
        d = json.loads(json.dumps(doc))
        for key, value in changes.items():
            if key == "buffer_uri":
                d["buffers"][0]["uri"] = value
            elif key == "accessor_count":
                d["accessors"][0]["count"] = value
            elif key == "byte_length":
                d["buffers"][0]["byteLength"] = value
            else:
                d[key] = value
        write(f"gltf/{name}.gltf", json.dumps(d, indent=1))

    # the buffer file is shorter than the document says (a cut download)
    write("gltf/short-buffer.bin", data[:20])
    variant("truncated-buffer", buffer_uri="short-buffer.bin")
    variant("missing-buffer", buffer_uri="no-such-buffer.bin")
    variant("buffer-url", buffer_uri="http://127.0.0.1:9/triangle.bin")
    variant("buffer-file-url", buffer_uri="file:///etc/passwd")
    variant("buffer-absolute-path", buffer_uri="/etc/passwd")
    # the file exists, one folder up: still refused, the scene may read only its own folder
    write("gltf/outside.bin", data)
    d = json.loads(json.dumps(doc))
    d["buffers"][0]["uri"] = "../outside.bin"
    write("gltf/escape/escape.gltf", json.dumps(d, indent=1))
    variant("accessor-bomb", accessor_count=10 ** 9)
    variant("buffer-length-bomb", byte_length=2 ** 40)
    variant("no-meshes", nodes=[{"name": "empty"}], meshes=[])
    # an image named by a URL is refused; one that is merely missing is a warning
    textured = json.loads(json.dumps(doc))
    textured["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
    textured["textures"] = [{"source": 0}]
    textured["meshes"][0]["primitives"][0]["material"] = 0
    textured["images"] = [{"uri": "https://example.com/texture.png"}]
    write("gltf/image-url.gltf", json.dumps(textured, indent=1))
    textured["images"] = [{"uri": "no-such-texture.png"}]
    write("gltf/missing-texture.gltf", json.dumps(textured, indent=1))

    nan_doc, nan_data = gltf_document([[0, 0, 0], [1, np.nan, 0], [0, 1, 0]], [0, 1, 2])
    uri = "data:application/octet-stream;base64," + base64.b64encode(nan_data).decode()
    nan_doc["buffers"][0]["uri"] = uri
    write("gltf/nan.gltf", json.dumps(nan_doc, indent=1))
    far_doc, far_data = gltf_document([[0, 0, 0], [1e300, 0, 0], [0, 1, 0]], [0, 1, 2])
    far_doc["buffers"][0]["uri"] = ("data:application/octet-stream;base64,"
                                    + base64.b64encode(far_data).decode())
    write("gltf/huge.gltf", json.dumps(far_doc, indent=1))


def glb_files():
    doc, data = gltf_document(TRIANGLE, [0, 1, 2])
    good = glb_bytes(doc, data)
    write("glb/truncated.glb", good[:len(good) - 16])
    write("glb/header-only.glb", good[:12])
    write("glb/tiny.glb", b"glTF")
    write("glb/wrong-magic.glb", b"GLTF" + good[4:])
    write("glb/version-1.glb", good[:4] + struct.pack("<I", 1) + good[8:])
    # a header that declares far more than the file holds, as a decompression bomb would
    write("glb/declared-length-bomb.glb", glb_bytes(doc, data, declared_length=2 ** 32 - 4))
    write("glb/chunk-length-bomb.glb", glb_bytes(doc, data, bin_chunk_length=2 ** 31))
    write("glb/accessor-bomb.glb", glb_bytes(gltf_document(TRIANGLE, [0, 1, 2],
                                                           count=10 ** 9)[0], data))
    write("glb/index-out-of-range.glb", glb_bytes(*gltf_document(TRIANGLE, [0, 1, 7])))
    write("glb/inf.glb", glb_bytes(*gltf_document([[0, 0, 0], [1, 0, 0], [0, 0, np.inf]],
                                                  [0, 1, 2])))
    write("glb/garbage-json.glb", struct.pack("<4sII", b"glTF", 2, 32)
          + struct.pack("<II", 12, 0x4E4F534A) + b"{not json!!}")


# ------------------------------------------------------------------------------- PLY

PLY_HEAD = ("ply\nformat {fmt} 1.0\nelement vertex {nv}\nproperty float x\nproperty float y\n"
            "property float z\nelement face {nf}\nproperty list uchar int vertex_indices\n"
            "end_header\n")


def ply_ascii(vertices, faces, magic="ply"):
    head = PLY_HEAD.format(fmt="ascii", nv=len(vertices), nf=len(faces))
    head = magic + head[3:]
    body = "".join(" ".join(repr(float(c)) for c in v) + "\n" for v in vertices)
    body += "".join(f"{len(f)} " + " ".join(str(i) for i in f) + "\n" for f in faces)
    return head + body


def ply_binary(vertices, faces, nv=None, nf=None):
    head = PLY_HEAD.format(fmt="binary_little_endian", nv=len(vertices) if nv is None else nv,
                           nf=len(faces) if nf is None else nf).encode()
    body = np.asarray(vertices, "<f4").tobytes()
    for f in faces:
        body += bytes([len(f)]) + np.asarray(f, "<i4").tobytes()
    return head + body


def ply_files():
    square = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
    good = ply_binary(square, [[0, 1, 2], [0, 2, 3]])
    write("ply/truncated.ply", good[:len(good) - 7])
    write("ply/truncated-header.ply", good[:60])
    write("ply/truncated-ascii.ply", ply_ascii(square, [[0, 1, 2], [0, 2, 3]])[:-12])
    write("ply/wrong-magic.ply", ply_ascii(square, [[0, 1, 2]], magic="plx"))
    write("ply/index-out-of-range.ply", ply_ascii(square, [[0, 1, 2], [0, 2, 9]]))
    write("ply/index-negative.ply", ply_ascii(square, [[0, 1, 2], [0, 2, -1]]))
    write("ply/two-vertex-face.ply", ply_ascii(square, [[0, 1, 2], [0, 2]]))
    write("ply/nan.ply", ply_ascii([[0, 0, 0], [1, 0, float("nan")], [0, 1, 0]], [[0, 1, 2]]))
    write("ply/count-bomb.ply", ply_binary(square, [[0, 1, 2]], nv=2 ** 31 - 1, nf=2 ** 31 - 1))
    write("ply/points-only.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                 "property float y\nproperty float z\nend_header\n"
                                 "0 0 0\n1 0 0\n0 1 0\n")


# ------------------------------------------------------------------------------- STL

def stl_binary(triangles, count=None):
    out = b"binary STL written for the bad-input corpus".ljust(80, b" ")
    out += struct.pack("<I", len(triangles) if count is None else count)
    for t in triangles:
        out += struct.pack("<12fH", 0.0, 0.0, 1.0, *np.ravel(t), 0)
    return out


def stl_files():
    two = [TRIANGLE, [[1, 0, 0], [1, 1, 0], [0, 1, 0]]]
    good = stl_binary(two)
    write("stl/truncated.stl", good[:len(good) - 20])
    write("stl/truncated-header.stl", good[:40])
    write("stl/count-bomb.stl", stl_binary(two, count=2 ** 32 - 1))
    write("stl/zero-triangles.stl", stl_binary([]))
    write("stl/inf.stl", stl_binary([[[0, 0, 0], [1, 0, np.inf], [0, 1, 0]]]))
    write("stl/nan.stl", stl_binary([[[0, 0, 0], [np.nan, 0, 0], [0, 1, 0]]]))
    ascii_stl = ("solid cut\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n"
                 "   vertex 1 0 0\n   vertex 0 1 0\n  endloop\n endfacet\nendsolid cut\n")
    write("stl/truncated-ascii.stl", ascii_stl[:60])
    write("stl/empty.stl", "")


# ------------------------------------------------------------------------------- OFF

def off_files():
    square = "0 0 0\n1 0 0\n1 1 0\n0 1 0\n"
    write("off/truncated.off", "OFF\n4 2 0\n" + square + "3 0 1 2\n")
    write("off/wrong-magic.off", "OFX\n4 1 0\n" + square + "3 0 1 2\n")
    write("off/bad-counts.off", "OFF\nfour two zero\n" + square)
    write("off/index-out-of-range.off", "OFF\n4 2 0\n" + square + "3 0 1 2\n3 0 2 4\n")
    write("off/index-negative.off", "OFF\n4 2 0\n" + square + "3 0 1 2\n3 0 2 -1\n")
    write("off/two-vertex-face.off", "OFF\n4 2 0\n" + square + "3 0 1 2\n2 0 2\n")
    write("off/count-bomb.off", "OFF\n1000000000 1000000000 0\n" + square + "3 0 1 2\n")
    write("off/huge.off", "OFF\n3 1 0\n0 0 0\n1e308 0 0\n0 1 0\n3 0 1 2\n")
    write("off/no-faces.off", "OFF\n4 0 0\n" + square)


# ------------------------------------------------------------------------------- misc

def misc_files():
    write("misc/unknown-format.xyz", "0 0 0\n1 0 0\n0 1 0\n")
    write("misc/no-extension", SQUARE + "f 1 2 3\n")
    (DEST / "misc" / "a-folder.obj").mkdir(parents=True, exist_ok=True)
    write("misc/a-folder.obj/.keep", "")
    write("misc/malformed-view.toml", "vpn = [1, 1\n")
    write("misc/incomplete-view.json", '{"vpn": [1, 1, 1]}\n')


def main(dest: Path = HERE) -> None:
    global DEST
    DEST = Path(dest)
    for folder in FOLDERS:
        shutil.rmtree(DEST / folder, ignore_errors=True)
    for make in (obj_files, gltf_files, glb_files, ply_files, stl_files, off_files, misc_files):
        make()
    n = sum(1 for p in DEST.rglob("*") if p.is_file() and p.parent != DEST)
    print(f"wrote {n} files under {DEST}")


if __name__ == "__main__":
    import sys

    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)

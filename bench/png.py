#!/usr/bin/env python
"""PNG encoding: time and size of our writer (renderer/export/png.py) and of Pillow's zlib
levels and strategies, on our own pictures.

    .venv/bin/python bench/png.py                # 1920x1080 and 4096x4096, 5 rounds
    .venv/bin/python bench/png.py --rounds 3 --sizes 1920x1080

Pictures: the house (flat, outlined, mostly background) and the 1M-triangle torus knot of
../shared/bench/scenes.py (flat, every pixel of the knot a different shade), rendered once
each. Every setting encodes every picture once per round, the settings interleaved, so that
a noisy moment hits them alike; median wall seconds and the bytes (the same every round:
the check below stops if a setting is not deterministic). Prints a markdown table.
"""
import argparse
import io
import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "shared", "bench"))
# the generated meshes are kept where bench/run.py keeps them
os.environ.setdefault("PEER_BENCH_CACHE", os.path.join(HERE, "results", "cache"))

import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

#: (label, Pillow save keywords); compress_type is zlib's strategy (0 default, 1 filtered,
#: 2 Huffman only, 3 RLE)
SETTINGS = [
    ("level 6 (Pillow's default)", {"compress_level": 6}),
    ("level 9", {"compress_level": 9}),
    ("level 3", {"compress_level": 3}),
    ("level 1", {"compress_level": 1}),
    ("level 1, RLE", {"compress_level": 1, "compress_type": 3}),
    ("level 6, RLE", {"compress_level": 6, "compress_type": 3}),
    ("level 1, Huffman only", {"compress_level": 1, "compress_type": 2}),
    ("level 0 (stored)", {"compress_level": 0}),
    ("ours: Up filter, level 1 (the default)", {"ours": 1}),
    ("ours: Up filter, level 3", {"ours": 3}),
    ("ours: Up filter, level 6", {"ours": 6}),
]


def pictures(sizes):
    import scenes as peer_scenes

    import vrender
    from vrender.renderer.model.scene import make_scene

    mesh = peer_scenes.load("mesh", 1000000)
    faces = np.asarray(mesh["faces"], np.int64)
    knot = make_scene("knot", mesh["verts"], np.arange(0, 3 * len(faces) + 1, 3),
                      faces.reshape(-1), closed=True)
    house = vrender.load("house")
    out = []
    for w, h in sizes:
        for name, scene in (("house", house), ("knot 1M", knot)):
            pic = np.asarray(vrender.render(scene, size=f"{w}x{h}", shading="flat"))
            out.append((f"{name} {w}x{h}", np.ascontiguousarray(pic[..., :3])))
    return out


def encode(image, options):
    if "ours" in options:
        from vrender.renderer.export import png

        level, png.PNG_ZLIB_LEVEL = png.PNG_ZLIB_LEVEL, options["ours"]
        try:
            return png.png_bytes(np.asarray(image))
        finally:
            png.PNG_ZLIB_LEVEL = level
    buf = io.BytesIO()
    image.save(buf, format="PNG", **options)
    return buf.getvalue()


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--sizes", default="1920x1080,4096x4096")
    a = ap.parse_args()
    sizes = [tuple(int(v) for v in s.split("x")) for s in a.sizes.split(",")]
    pics = [(name, Image.fromarray(arr, "RGB")) for name, arr in pictures(sizes)]
    times = {(p, s): [] for p, _ in pics for s, _ in SETTINGS}
    size = {}
    for r in range(a.rounds):
        for pname, image in pics:
            for sname, options in SETTINGS:
                t = time.perf_counter()
                data = encode(image, options)
                times[(pname, sname)].append(time.perf_counter() - t)
                if size.setdefault((pname, sname), data) != data:
                    sys.exit(f"{sname} on {pname}: not the same bytes twice")
        print(f"round {r + 1}/{a.rounds} done", file=sys.stderr)
    print("| picture | setting | median ms | bytes | bytes / Pillow's default | "
          "time / Pillow's default |")
    print("|---|---|---:|---:|---:|---:|")
    for pname, _ in pics:
        base_t = statistics.median(times[(pname, SETTINGS[0][0])])
        base_b = len(size[(pname, SETTINGS[0][0])])
        for sname, _ in SETTINGS:
            t = statistics.median(times[(pname, sname)])
            b = len(size[(pname, sname)])
            print(f"| {pname} | {sname} | {1000 * t:.1f} | {b:,} | {b / base_b:.2f}x | "
                  f"{t / base_t:.2f}x |")


if __name__ == "__main__":
    import vrender

    vrender.tune_process()  # as the render command does
    main()

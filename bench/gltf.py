#!/usr/bin/env python
"""glTF benchmark: our glTF reader against trimesh's, and what glTF's rules cost a frame.

    python bench/gltf.py                          # loading, then warm frames
    python bench/gltf.py --before OTHER/python    # the frames of another checkout, in turns

1. Loading (``load.py``'s way: one process, trimesh imported first, page cache warm, one
   warm-up of each reader, then ``rounds`` rounds of ``trimesh.load(path, process=False)`` and
   our ``load_scene(path)`` in turns, medians): the Khronos MetalRoughSpheresNoTextures.glb
   of ../shared/models (1.04M triangles, 123 nodes, the start-up issue's target: within 1.5x
   of trimesh) and the 1M-triangle torus knot as one GLB mesh.
2. Warm frames, median of ``frames`` renders after one warm-up, in a fresh process per scene:
   the built-in house (800x600, defaults: flat with outlines), the 1M-triangle torus knot as
   binary PLY (1920x1080, flat, no outlines), the Duck (800x600, defaults: Gouraud, a
   texture, linear light) and AlphaBlendModeTest (800x600: MASK peeling, BLEND, textures).
   With ``--before PYTHON`` the same processes run with another interpreter (another
   checkout's code) in turns, and the table gives both and their ratio.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import warnings

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)

import load  # noqa: E402  (bench/load.py: the files and the loading rounds)

FRAME = r"""
import json, sys, time, warnings
warnings.simplefilter("ignore")
from vrender.renderer.load import load_scene
from vrender.renderer.options import RenderOptions
import vrender; getattr(vrender, "tune_process", lambda: None)()
from vrender.renderer.pipeline import render
scene = load_scene(sys.argv[1])
opts = RenderOptions(**json.loads(sys.argv[2]))
render(scene, opts)
times = []
for _ in range(int(sys.argv[3])):
    t = time.perf_counter(); render(scene, opts); times.append(time.perf_counter() - t)
print(json.dumps(sorted(times)[len(times) // 2]))
"""


def frame_cases():
    models = os.path.join(load.SHARED, "models")
    own = os.path.join(ROOT, "tests", "models")
    ply = dict(load.write_files())["PLY"]
    return [
        ("house, 800x600, defaults", "house", {}),
        ("1M PLY, 1920x1080, flat, no outlines", ply,
         {"size": [1920, 1080], "edges": False}),
        ("Duck, 800x600, defaults", os.path.join(models, "khronos-duck", "Duck.glb"), {}),
        ("AlphaBlendModeTest, 800x600", os.path.join(own, "khronos-alpha-blend-mode-test",
                                                     "AlphaBlendModeTest.glb"), {}),
    ]


def time_frame(python, path, options, frames) -> float:
    out = subprocess.run([python, "-c", FRAME, path, json.dumps(options), str(frames)],
                         capture_output=True, text=True, check=True, cwd=HERE)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rounds", type=int, default=7, help="loading rounds")
    ap.add_argument("--frames", type=int, default=9, help="warm frames per process")
    ap.add_argument("--pairs", type=int, default=3, help="processes per case and side")
    ap.add_argument("--before", help="interpreter of the code to compare the frames with")
    ap.add_argument("--no-load", action="store_true")
    a = ap.parse_args()
    warnings.simplefilter("ignore")
    if not a.no_load:
        files = [f for f in load.write_files() if f[0].startswith("GLB")]
        rows = load.time_loads(files, a.rounds)
        print("| 1M triangles | `trimesh.load(process=False)` s | `load_scene` s | ours / trimesh |")
        print("|---|---|---|---|")
        for label, them, us, _ in rows:
            print(f"| {label} | {them:.3f} | {us:.3f} | {us / them:.2f}x |")
        print()
    sides = [("after", sys.executable)] + ([("before", a.before)] if a.before else [])
    head = "| warm frame | after ms |" + (" before ms | after / before |" if a.before else "")
    print(head)
    print("|---|---|" + ("---|---|" if a.before else ""))
    for label, path, options in frame_cases():
        got = {side: [] for side, _ in sides}
        for _ in range(a.pairs):
            for side, python in sides:
                got[side].append(time_frame(python, path, options, a.frames))
        med = {side: statistics.median(v) for side, v in got.items()}
        line = f"| {label} | {1e3 * med['after']:.1f} |"
        if a.before:
            line += f" {1e3 * med['before']:.1f} | {med['after'] / med['before']:.2f}x |"
        print(line, flush=True)


if __name__ == "__main__":
    import vrender

    vrender.tune_process()  # as the render command does
    main()

#!/usr/bin/env python
"""Warm times of the kernels over faces, vertices and points, this checkout against another,
at a million items, in one run.

    python bench/kernels_ab.py --before ../other/.venv/bin/python [--rounds 3] [--threads 1]

Each round runs, for this checkout and the other in turn (each first in every other round;
their own interpreters, each in a fresh process tuned as the render command is), every
kernel below on the 1M-triangle torus knot of ../shared/bench/scenes.py (a grid of 1M quads
for the polygon kernels: culling's decisions, the fan): one warm-up call, then the fastest
of 9. A kernel is called through its module's wrapper where it has one, else directly, or
over blocks when the checkout's kernel is serial (``blocks.over_items``). Prints one table:
each side's fastest round and their ratio, and the ratio of the medians over the rounds.
``--threads``: NUMBA_NUM_THREADS.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))

KERNELS = r"""
import json, statistics, sys, time
import numpy as np
import vrender
getattr(vrender, "tune_process", lambda: None)()
sys.path.insert(0, sys.argv[1])
import scenes  # ../shared/bench/scenes.py
from vrender.renderer.model import batch
from vrender.renderer.model.batch import FaceTable, Polys
from vrender.renderer.model.scene import make_scene
from vrender.renderer.kernels import geometry
from vrender.renderer.shading import illumination, outline, shade
from vrender.renderer.stages import clip, cull, raster, transform


def call(k, n, *args):
    # the kernel as the checkout has it: one parallel call, or serial over blocks
    if k.targetoptions.get("parallel"):
        return k(*args)
    from vrender.renderer.runtime.blocks import over_items
    return over_items(k, n, *args)


m = scenes.load("mesh", 1_000_000)
v = np.asarray(m["verts"], np.float64)
f = np.asarray(m["faces"], np.int64)
F, V = len(f), len(v)
start = np.arange(0, 3 * F + 1, 3, dtype=np.int64)
vert = f.reshape(-1).copy()
knot = make_scene("knot", v, start, vert)
normals = np.ascontiguousarray(knot.unit_normals(), np.float64)
centres = v[f].mean(axis=1)
# a grid of 1000 x 1000 quads, counter-clockwise seen from +z
g = 1001
gx, gy = np.meshgrid(np.arange(g, dtype=np.float64), np.arange(g, dtype=np.float64))
gv = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(g * g)]) / g
c = (np.arange(g - 1)[None, :] + g * np.arange(g - 1)[:, None]).ravel()
qvert = np.column_stack([c, c + 1, c + 1 + g, c + g]).reshape(-1).astype(np.int64)
qstart = np.arange(0, len(qvert) + 1, 4, dtype=np.int64)
quads = Polys(xyzw=np.column_stack([gv, np.ones(len(gv))]), attr=np.zeros((len(gv), 0)),
              start=qstart, vert=qvert, face=np.arange(len(qstart) - 1, dtype=np.int64),
              space="npc")
mats = illumination.material_table(knot.materials, [-1] * len(knot.materials))
point_light = np.zeros((1, 19))
point_light[0, :13] = (1, 1, 1, 1, 0, 0, 0, 3.0, 2.0, 5.0, 0, 0, -1)
point_light[0, 13:17] = (np.inf, 1.0, 0.0, 0.0)
eye = np.array([0.0, 0.0, 10.0, 1.0])
npc = Polys(xyzw=np.column_stack([v, np.ones(V)]), attr=np.zeros((V, 0)), start=start,
            vert=vert, face=np.arange(F, dtype=np.int64), space="npc",
            faces=FaceTable(normals, np.zeros(F, np.int32)))
world = batch.from_scene(knot)
view = np.eye(4)
view[2, 3] = -10.0
fx, fy = np.empty(V, np.int32), np.empty(V, np.int32)
finite = np.empty(V, np.bool_)
device = np.ascontiguousarray(np.column_stack([v * 400 + 800, np.ones(V)]))
rows = np.empty((F, 2), np.int32)
planes = np.empty((F, 4))
lo, hi = v.min(axis=0), v.max(axis=0)

work = {
    "illumination._light_points (1M faces, a point light)": lambda: illumination.light_points(
        normals, centres, np.zeros((0, 3)), np.zeros(1, np.int32), mats, point_light, eye,
        side=0, spec_mode=0, clamp32=True),
    "cull._decide (1M quads)": lambda: cull.cull(quads, True),
    "shade._front (1M triangles)": lambda: shade.front_facing(
        npc, f, np.arange(F, dtype=np.int64), view, eye),
    "shade._face_base (1M faces)": lambda: shade.face_base_colours.__wrapped__(knot),
    "raster._snap (500k vertices)": lambda: call(raster._snap, V, device, 1.0, 1.0, 0.0, 0.0,
                                                 fx, fy, finite),
    "raster._rows (1M triangles)": lambda: call(raster._rows, F, fx, fy, f, 1920, 1080, rows),
    "geometry._unit_newell (1M faces)": lambda: geometry.unit_face_normals(v, start, vert,
                                                                           box=(lo, hi)),
    "outline._planes (1M faces)": lambda: call(outline._planes, F, normals, v, start, vert,
                                               planes),
    "geometry._fan (1M quads)": lambda: geometry.fan_triangles(qstart, qvert),
    "geometry._used_bounds (3M corners)": lambda: geometry.used_bounds(v, vert),
    "transform._to_clip (500k vertices)": lambda: transform.to_clip(world, view, clip.ALL),
}
only = sys.argv[2:]
out = {}
for name, run in work.items():
    if only and not any(o in name for o in only):
        continue
    run()
    times = []
    for _ in range(9):
        t = time.perf_counter()
        run()
        times.append(time.perf_counter() - t)
    # the fastest call: the one others' load on the machine disturbed least
    out[name] = min(times)
print(json.dumps(out))
"""


def times(python: str, threads, only) -> dict:
    env = dict(os.environ)
    if threads:
        env["NUMBA_NUM_THREADS"] = str(threads)
    shared = os.path.join(HERE, "..", "..", "shared", "bench")
    p = subprocess.run([python, "-c", KERNELS, os.path.abspath(shared), *only],
                       capture_output=True, text=True, timeout=1800, cwd="/", env=env)
    if p.returncode:
        raise SystemExit(f"{python}: {p.stderr.strip()}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, help="the other checkout's interpreter")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, default=None, help="NUMBA_NUM_THREADS")
    ap.add_argument("only", nargs="*", help="kernels whose names contain one of these")
    a = ap.parse_args()
    sides = {"now": sys.executable, "before": a.before}
    rows: dict = {}
    for r in range(a.rounds):
        order = list(sides.items()) if r % 2 == 0 else list(sides.items())[::-1]
        for side, python in order:
            for key, value in times(python, a.threads, a.only).items():
                rows.setdefault(key, {}).setdefault(side, []).append(value)
        print(f"round {r + 1}/{a.rounds} done", file=sys.stderr, flush=True)
    print("| kernel | now ms | before ms | now / before | of the medians |")
    print("|---|---:|---:|---:|---:|")
    for label, by in rows.items():
        # the fastest round of each side (others' load only ever adds), then the medians'
        n, b = min(by["now"]), min(by["before"])
        ratio = statistics.median(by["now"]) / statistics.median(by["before"])
        print(f"| {label} | {1e3 * n:.2f} | {1e3 * b:.2f} | {n / b:.2f}x | {ratio:.2f}x |")


if __name__ == "__main__":
    main()

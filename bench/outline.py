#!/usr/bin/env python
"""Benchmark of the outline pass (renderer/shading/outline.py) next to the raster stage of the same
frame, in the same run.

    python bench/outline.py                   # icospheres of 327k and 1.3M, bunny, house
    python bench/outline.py --reps 9 --size 1920x1080

Scenes: unit icospheres of 20 * 4^k triangles (k = 7, 8: 327,680 and 1,310,720; the
generator of tests/scenes_for_tests.py), the Stanford bunny (../shared/models) and the
house, in the default view and options (flat shading, outlines on). Each frame is run up to
its raster stage once; then the outline pass (the coverage of every sample, as the shade
stage asks for it) and the raster stage are each timed --reps times, after one untimed call
that loads the kernels. Prints a markdown table: the median (and minimum) seconds of both,
their ratio, and the share of the model's pixels on a line.

The figure is the pass itself (what ``--no-edges`` saves), not the lighting or the encoding.
It runs against whichever code is checked out, so a before/after pair is two runs of this
script on the two commits (it finds the pass under either API).
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SHARED = os.path.join(os.path.dirname(ROOT), "shared")
sys.path.insert(0, os.path.join(ROOT, "tests"))


def timed(fn, reps):
    """Median and minimum seconds of ``reps`` calls, after one untimed call."""
    fn()
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), min(times)


def scenes(folder):
    from scenes_for_tests import icosphere, write_binary_ply

    out = []
    for levels in (7, 8):
        v, f = icosphere(levels)
        path = os.path.join(folder, f"icosphere-{len(f)}.ply")
        write_binary_ply(path, v, f)
        out.append((f"icosphere {len(f):,}", path))
    out.append(("bunny 69,451", os.path.join(SHARED, "models", "stanford-bunny",
                                             "stanford-bunny.obj")))
    out.append(("house", "house"))
    return out


def bench(spec, size, reps):
    import numpy as np

    from vrender.renderer import pipeline
    from vrender.renderer.shading import outline, stage as picture, shade
    from vrender.renderer.load import load_scene
    from vrender.renderer.options import render_options

    scene = load_scene(spec)
    w = pipeline.prepare(scene, render_options(size=size))
    stage_list = pipeline.stages(w)
    w = pipeline.run(w, stage_list[:-1])  # up to the raster stage
    s, r = w.setup, w.raster
    tri_face = picture.triangle_faces(r)
    front = (shade.front_facing(r.polys, r.tri, tri_face, s.viewing.clip_from_world,
                                s.lighting.eye) if s.lighting.two_sided
             else np.ones(len(r.tri), np.bool_))
    joints = outline.smooth_joints(s.scene, s.crease)

    def outline_pass():
        return picture.outlines(s, r, tri_face, front, joints)

    def raster_stage():
        return picture.rasterize(s, r.polys, r.workstation)

    t_out = timed(outline_pass, reps)
    t_raster = timed(raster_stage, reps)
    model = r.frame.tri_id >= 0
    share = float((outline_pass() > 0)[model].mean())
    return t_out, t_raster, share, w.stats["triangles_raster"]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=7)
    parser.add_argument("--size", default="800x600")
    args = parser.parse_args(argv)
    size = tuple(int(x) for x in args.size.split("x"))
    print(f"outline pass at {args.size}, median (min) of {args.reps}; load average "
          f"{os.getloadavg()[0]:.1f}\n")
    print("| scene | raster triangles | outline pass s | raster stage s | pass / raster "
          "| model pixels on lines |")
    print("|---|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as folder:
        for name, spec in scenes(folder):
            (om, on), (rm, rn), share, n_tri = bench(spec, size, args.reps)
            print(f"| {name} | {n_tri:,} | {om:.4f} ({on:.4f}) | {rm:.4f} ({rn:.4f}) | "
                  f"{om / rm:.2f} | {share:.2%} |", flush=True)


if __name__ == "__main__":
    import vrender

    vrender.tune_process()  # as the render command does
    main()

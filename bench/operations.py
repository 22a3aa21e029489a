#!/usr/bin/env python
"""Benchmark of the scene operations (renderer/model/operations.py) next to a z-buffer frame of the
same scene and next to trimesh, in the same run.

    python bench/operations.py                 # the bunny and torus knots of 100k and 1M
    python bench/operations.py --n 100000      # one knot size only

Scenes: the Stanford bunny (69,451 triangles, ../shared/models) and the closed (2,3)
torus-knot tube of ../shared/bench/scenes.py (``torus_knot``) with N triangles. Per scene,
each figure the median (and minimum) of --reps repetitions, load excluded:

- frame: a whole ``render(scene, view="trimetric", size=1920x1080)`` z-buffer frame;
- up axis: ``turn_up`` (+y onto +z);
- cells: ``cells`` on a fresh copy of the scene (Script 10.8.4: merged vertices, pieces,
  the closed-and-convex test); trimesh's ``split`` needs a graph engine (scipy or networkx)
  that is not installed, so it has no peer here;
- explode: ``explode`` by nodes and by polygons;
- section: ``section`` by a plane through the box centre, next to trimesh's
  ``intersections.slice_faces_plane`` of the same triangles and plane (it cuts triangles
  into triangles and caps nothing, as ours; its ``slice_plane`` needs scipy);
- derived again: ``apply`` for options already seen (the cached derived scene).

Prints a markdown table: seconds and the ratio to the frame of the same scene.
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SHARED = os.path.join(os.path.dirname(ROOT), "shared")


def _module(name, path):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def timed(fn, reps):
    """Median and minimum seconds of ``reps`` calls, after one call that is not timed (it
    loads the compiled kernels)."""
    fn()
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), min(times)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", default="100000,1000000", help="torus knot sizes")
    parser.add_argument("--reps", type=int, default=5)
    args = parser.parse_args(argv)

    import numpy as np
    import trimesh

    import vrender
    from vrender.renderer.model import operations
    from vrender.renderer.options import RenderOptions
    from vrender.renderer.model.scene import make_scene

    scenes_mod = _module("peer_scenes", os.path.join(SHARED, "bench", "scenes.py"))
    cases = [("bunny", vrender.load(os.path.join(SHARED, "models", "stanford-bunny",
                                                 "stanford-bunny.obj")))]
    for n in (int(x) for x in args.n.split(",") if x):
        v, f = scenes_mod.torus_knot(n)
        f = np.asarray(f, np.int64)
        cases.append((f"knot-{len(f)}", make_scene(
            f"knot-{len(f)}", v, np.arange(0, 3 * len(f) + 1, 3), f.reshape(-1))))

    rows = []
    for name, scene in cases:
        mesh = trimesh.Trimesh(scene.positions, scene.poly_vert.reshape(-1, 3), process=False)
        lo, hi = scene.bounds()
        centre = (lo + hi) / 2
        normal = np.array([1.0, 0.3, 0.2])
        plane = tuple(normal) + (-float(normal @ centre),)
        frame_opts = RenderOptions(view="trimetric", size=(1920, 1080), up_axis="+z")
        figures = {"frame": timed(lambda: _render(scene, frame_opts), args.reps)}
        figures["up axis"] = timed(lambda: operations.turn_up(scene, "+y"), args.reps)
        figures["cells"] = timed(lambda: operations.cells(scene.replace()), args.reps)
        figures["explode nodes"] = timed(lambda: operations.explode(scene, (1.5,) * 3, "nodes"),
                                         args.reps)
        figures["explode polygons"] = timed(
            lambda: operations.explode(scene, (1.5,) * 3, "polygons"), args.reps)
        figures["section"] = timed(lambda: operations.section(scene, plane), args.reps)
        figures["trimesh slice_faces_plane"] = timed(
            lambda: trimesh.intersections.slice_faces_plane(
                mesh.vertices, mesh.faces, plane_normal=-normal, plane_origin=centre),
            args.reps)
        opts = RenderOptions(explode=(1.5, 1.5, 1.5), up_axis="+z")
        operations.apply(scene, opts)
        figures["derived again"] = timed(lambda: operations.apply(scene, opts), args.reps)
        rows.append((name, scene.n_faces, figures))

    frame_key = "frame"
    keys = list(rows[0][2])
    print("| scene | faces | " + " | ".join(keys) + " |")
    print("|---|---:|" + "---:|" * len(keys))
    for name, faces, figures in rows:
        frame = figures[frame_key][0]
        cells = [f"{figures[k][0] * 1e3:.1f} ms" + ("" if k == frame_key else
                                                     f" ({figures[k][0] / frame:.2f}x)")
                 for k in keys]
        print(f"| {name} | {faces:,} | " + " | ".join(cells) + " |")
    print("\nmedians of", args.reps, "repetitions; (Nx) = over the z-buffer frame of the same "
          "scene at 1920x1080, same run")


def _render(scene, options):
    from vrender.renderer.pipeline import render

    return render(scene, options)


if __name__ == "__main__":
    import vrender

    vrender.tune_process()  # as the render command does
    if not sys.prefix.startswith(os.path.join(ROOT, ".venv")) and os.path.exists(
            os.path.join(ROOT, ".venv", "bin", "python")):
        os.execv(os.path.join(ROOT, ".venv", "bin", "python"),
                 [os.path.join(ROOT, ".venv", "bin", "python")] + sys.argv)
    main()

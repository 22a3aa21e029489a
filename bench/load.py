#!/usr/bin/env python
"""Loading and first-frame benchmark: what a scene costs before and at its first picture.

    python bench/load.py              # every format at 1M triangles, 5 rounds; first frames
    python bench/load.py --rounds 3 --no-frames
    python bench/load.py --markdown bench/results/load.md

1. Loading: the 1M-triangle torus knot of ../shared/bench/scenes.py (seed of that module)
   written as binary PLY, binary PLY with a colour per vertex, binary STL, OBJ and GLB, the
   1M random soup with a colour per face as binary PLY, and the Khronos
   MetalRoughSpheresNoTextures.glb of ../shared/models (1.04M triangles, 123 nodes). In one
   process, trimesh imported beforehand, page cache warm: one warm-up of each reader, then
   ``rounds`` rounds of ``trimesh.load(path, process=False)`` and our ``load_scene(path)``
   interleaved (A B A B), medians. The ratio is ours over trimesh's.
2. First frame: ``render`` of the 1M PLY at 1920x1080 (flat, z-buffer, default view) in a
   fresh process after the load, against the warm frame (the same render again in that
   process), median over ``rounds`` fresh processes; what the first frame spends beyond the
   warm one is split by stage (``--stats``'s timings). A second kind of process renders a
   small built-in scene first, so that its 1M first frame pays the scene's own set-up
   (closedness, normals, face tables, outline joints) but not numba's loading of kernels.

``--before PYTHON`` runs all of it with another interpreter too (another checkout's venv, or
a script that sets PYTHONPATH to one), in turns with this one (A B A B), and prints both
tables with the ratio of the two.

Files are written once into bench/results/cache (git-ignored).
"""
from __future__ import annotations

import argparse
import gc
import json
import os
import statistics
import subprocess
import sys
import time
import warnings

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SHARED = os.path.abspath(os.environ.get("SHARED", os.path.join(ROOT, "..", "shared")))
CACHE = os.path.join(HERE, "results", "cache")
N = 1_000_000
SPHERES = os.path.join(SHARED, "models", "khronos-metal-rough-spheres-no-textures",
                       "MetalRoughSpheresNoTextures.glb")


def _scenes():
    sys.path.insert(0, os.path.join(SHARED, "bench"))
    import scenes
    return scenes


def write_files() -> list:
    """(label, path) of every file of the loading table, written once."""
    import numpy as np
    import trimesh

    scenes = _scenes()
    os.makedirs(CACHE, exist_ok=True)
    out = []
    verts = faces = None

    def mesh():
        nonlocal verts, faces
        if verts is None:
            verts, faces = scenes.torus_knot(N)
        return trimesh.Trimesh(verts, faces, process=False)

    for label, name, make in (
            ("PLY", "mesh.ply", lambda: mesh()),
            ("PLY, colour per vertex", "mesh-vc.ply", lambda: _vertex_coloured(mesh())),
            ("STL", "mesh.stl", lambda: mesh()),
            ("OBJ", "mesh.obj", lambda: mesh()),
            ("GLB", "mesh.glb", lambda: mesh()),
            ("soup PLY, colour per face", "soup.ply", lambda: _soup(scenes))):
        path = os.path.join(CACHE, f"{N}-{name}")
        if not os.path.exists(path):
            data = make().export(file_type=name.rsplit(".", 1)[1])
            data = data.encode() if isinstance(data, str) else data
            with open(path + ".tmp", "wb") as fh:
                fh.write(data)
            os.replace(path + ".tmp", path)
        out.append((label, path))
    if os.path.exists(SPHERES):
        out.append(("GLB, 123 nodes (MetalRoughSpheresNoTextures)", SPHERES))
    del np
    return out


def _vertex_coloured(m):
    import numpy as np

    v = np.asarray(m.vertices)
    rgb = ((v - v.min(0)) / np.ptp(v, axis=0) * 255).astype(np.uint8)
    m.visual.vertex_colors = np.column_stack([rgb, np.full(len(v), 255, np.uint8)])
    return m


def _soup(scenes):
    import numpy as np
    import trimesh

    v, f, c = scenes.triangle_soup(N)
    m = trimesh.Trimesh(v, f, process=False)
    c = np.asarray(c)
    if c.dtype != np.uint8:
        c = np.clip(np.round(c * 255), 0, 255).astype(np.uint8)
    if c.shape[1] == 3:
        c = np.column_stack([c, np.full(len(c), 255, np.uint8)])
    m.visual.face_colors = c
    return m


def time_loads(files, rounds):
    """(label, trimesh median s, ours median s, faces) per file, interleaved."""
    import trimesh
    # what a `render` command has imported before it loads: the pipeline sets how freed
    # memory is reused (memory.reuse_freed_buffers), for trimesh's arrays as for ours
    import vrender.renderer.pipeline  # noqa: F401
    from vrender.renderer.load import load_scene

    rows = []
    for label, path in files:
        t_them, t_us = [], []
        trimesh.load(path, process=False)
        load_scene(path)  # the warm-up: kernels loaded, page cache filled
        for _ in range(rounds):
            # each side's result dropped and collected before the next load, so that
            # neither allocates its arrays while the other's (or its own last) are held
            gc.collect()
            t = time.perf_counter()
            trimesh.load(path, process=False)
            t_them.append(time.perf_counter() - t)
            gc.collect()
            t = time.perf_counter()
            n_faces = load_scene(path).n_faces
            t_us.append(time.perf_counter() - t)
        rows.append((label, statistics.median(t_them), statistics.median(t_us), n_faces))
        print(f"  {label}: trimesh {rows[-1][1]:.3f} s, ours {rows[-1][2]:.3f} s, "
              f"{rows[-1][2] / rows[-1][1]:.2f}x", file=sys.stderr)
    return rows


FIRST_FRAME = r"""
import json, sys, time, warnings
warnings.simplefilter("ignore")
from vrender.renderer.load import load_scene
from vrender.renderer.options import RenderOptions
import vrender; getattr(vrender, "tune_process", lambda: None)()
from vrender.renderer.pipeline import render
t = time.perf_counter(); scene = load_scene(sys.argv[1]); load = time.perf_counter() - t
opts = RenderOptions(size=(1920, 1080))
t = time.perf_counter(); first = render(scene, opts); t_first = time.perf_counter() - t
warm = []
for _ in range(3):
    t = time.perf_counter(); w = render(scene, opts); warm.append(time.perf_counter() - t)
warm.sort()
print(json.dumps({"load": load, "first": t_first, "warm": warm[1],
                  "first_stages": first.stats["seconds"], "warm_stages": w.stats["seconds"]}))
"""
#: the same, after a small scene was rendered at the same size (kernels already loaded)
FIRST_FRAME_KERNELS_LOADED = FIRST_FRAME.replace(
    "t = time.perf_counter(); first =",
    "from vrender.renderer.load import load_scene as _l; render(_l('house'), opts)\n"
    "t = time.perf_counter(); first =")


def time_first_frames(path, rounds, python=sys.executable):
    """Medians over ``rounds`` fresh processes of each kind, taken in turns."""
    runs, loaded = [], []
    for _ in range(rounds):
        for script, into in ((FIRST_FRAME, runs), (FIRST_FRAME_KERNELS_LOADED, loaded)):
            out = subprocess.run([python, "-c", script, path], capture_output=True, text=True,
                                 check=True, cwd=HERE)
            into.append(json.loads(out.stdout.strip().splitlines()[-1]))
    med = {k: statistics.median(r[k] for r in runs) for k in ("load", "first", "warm")}
    med["first_kernels_loaded"] = statistics.median(r["first"] for r in loaded)
    med["warm_kernels_loaded"] = statistics.median(r["warm"] for r in loaded)
    stages = {}
    for k in runs[0]["first_stages"]:
        stages[k] = (statistics.median(r["first_stages"].get(k, 0.0) for r in runs),
                     statistics.median(r["warm_stages"].get(k, 0.0) for r in runs))
    return med, stages


def markdown(rows, frame) -> str:
    lines = ["| 1M triangles | faces | `trimesh.load(process=False)` s | ours s | ours / trimesh |",
             "|---|---|---|---|---|"]
    rows = [(r["label"], r["trimesh"], r["ours"], r["faces"]) if isinstance(r, dict) else r
            for r in rows]
    for label, them, us, faces in rows:
        lines.append(f"| {label} | {faces:,} | {them:.3f} | {us:.3f} | {us / them:.2f}x |")
    if frame:
        med, stages = frame
        lines += ["", "| 1M PLY, 1920x1080, flat, z-buffer | first frame s | warm frame s |",
                  "|---|---|---|"]
        lines.append(f"| render(), first in the process | {med['first']:.3f} "
                     f"({med['first'] / med['warm']:.2f}x) | {med['warm']:.3f} |")
        lines.append(f"| render(), first of this scene, kernels loaded | "
                     f"{med['first_kernels_loaded']:.3f} "
                     f"({med['first_kernels_loaded'] / med['warm_kernels_loaded']:.2f}x) | "
                     f"{med['warm_kernels_loaded']:.3f} |")
        for k, (a, b) in stages.items():
            lines.append(f"| {k} | {a:.3f} | {b:.3f} |")
        lines.append(f"| (load before it) | {med['load']:.3f} | - |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--no-frames", action="store_true", help="loading rows only")
    ap.add_argument("--only", default="", help="comma-separated labels' first words")
    ap.add_argument("--markdown", help="also write the tables to this file")
    ap.add_argument("--before", help="interpreter of the code to compare with, in turns")
    ap.add_argument("--pairs", type=int, default=2, help="turns of each side with --before")
    ap.add_argument("--json", action="store_true", help="print one JSON object (for --before)")
    ap.add_argument("--python", default=sys.executable,
                    help="interpreter of the first frames' processes (--before passes its own)")
    a = ap.parse_args()
    warnings.simplefilter("ignore")
    files = write_files()
    if a.only:
        want = [w.strip() for w in a.only.split(",")]
        files = [f for f in files if any(f[0].startswith(w) for w in want)]
    if a.before:
        return side_by_side(a)
    rows = time_loads(files, a.rounds)
    frame = None if a.no_frames else time_first_frames(dict(write_files())["PLY"], a.rounds,
                                                       a.python)
    if a.json:
        print(json.dumps({"rows": [dict(zip(("label", "trimesh", "ours", "faces"), r))
                                   for r in rows], "frame": frame}))
        return
    text = markdown(rows, frame)
    print(text)
    if a.markdown:
        with open(a.markdown, "w") as fh:
            fh.write(text + "\n")


def side_by_side(a):
    """This checkout and ``a.before``'s in turns, ``a.pairs`` runs each; medians over all."""
    args = [os.path.abspath(__file__), "--json", "--rounds", str(a.rounds)]
    args += ["--no-frames"] if a.no_frames else []
    args += ["--only", a.only] if a.only else []
    results = {"before": [], "after": []}
    for _ in range(a.pairs):
        for side, python in (("before", a.before), ("after", sys.executable)):
            out = subprocess.run([python, *args, "--python", python], capture_output=True,
                                 text=True, check=True, cwd=HERE)
            results[side].append(json.loads(out.stdout.strip().splitlines()[-1]))
            # each run kept as it ends, so that a long comparison cut short still has them
            os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
            with open(os.path.join(HERE, "results", "load-runs.jsonl"), "a") as fh:
                fh.write(json.dumps({"side": side, **results[side][-1]}) + "\n")
            print(f"  {side} run {len(results[side])} done", file=sys.stderr)
    text = []
    for side, runs in results.items():
        rows = []
        for i, row in enumerate(runs[0]["rows"]):
            them = statistics.median(r["rows"][i]["trimesh"] for r in runs)
            us = statistics.median(r["rows"][i]["ours"] for r in runs)
            rows.append((row["label"], them, us, row["faces"]))
        frame = None
        if runs[0]["frame"]:
            meds = [r["frame"][0] for r in runs]
            frame = ({k: statistics.median(m[k] for m in meds) for k in meds[0]},
                     {k: tuple(statistics.median(r["frame"][1][k][j] for r in runs)
                               for j in range(2)) for k in runs[0]["frame"][1]})
        text += [f"### {side}", "", markdown(rows, frame), ""]
    print("\n".join(text))
    if a.markdown:
        with open(a.markdown, "w") as fh:
            fh.write("\n".join(text) + "\n")


if __name__ == "__main__":
    import vrender

    vrender.tune_process()  # as the render command does
    main()

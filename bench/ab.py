#!/usr/bin/env python
"""Warm frames and whole processes of this checkout against another, in one run.

    python bench/ab.py --before ../other/.venv/bin/python [--rounds 5] [--sizes 10k,1M]

Each round runs, for this checkout and the other in turn, each first in every other round
(their own interpreters, each in a fresh process tuned as the render command is), the warm
frames of the torus knots of ../shared/bench/scenes.py (``--sizes``: 10k and 1M triangles
unless told, up to 5M) at 1920x1080 (flat, flat with outlines, Gouraud, Phong;
median of 5 re-renders after one warm-up), and the whole `render` process of the house and
of the 1M mesh. Prints one table of medians over the rounds and the ratio now / before.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))

FRAMES = r"""
import json, statistics, sys, time
import vrender
getattr(vrender, "tune_process", lambda: None)()
out = {}
for path in sys.argv[1:]:
    scene = vrender.load(path)
    for name, opts in (("flat", dict(edges=False)), ("flat+outlines", dict(edges=True)),
                       ("gouraud", dict(shading="gouraud")), ("phong", dict(shading="phong"))):
        kw = dict(view="isometric", size="1920x1080", **opts)
        vrender.render(scene, **kw)
        times = []
        for _ in range(5):
            t = time.perf_counter()
            vrender.render(scene, **kw)
            times.append(time.perf_counter() - t)
        out[f"{scene.n_faces:,} {name}"] = statistics.median(times)
print(json.dumps(out))
"""


def meshes(sizes=(10_000, 1_000_000)) -> list:
    """The knots of these sizes as PLY files (bench/results/cache, as bench/run.py writes
    them)."""
    sys.path.insert(0, os.path.join(HERE, "..", "..", "shared", "bench"))
    import numpy as np
    import scenes  # ../shared/bench/scenes.py

    cache = os.path.join(HERE, "results", "cache")
    os.makedirs(cache, exist_ok=True)
    paths = []
    for n in sizes:
        path = os.path.join(cache, f"ab-knot-{n}.ply")
        if not os.path.exists(path):
            m = scenes.load("mesh", n)
            v = np.asarray(m["verts"], np.float32)
            f = np.asarray(m["faces"], np.int32)
            with open(path, "wb") as fh:
                fh.write((f"ply\nformat binary_little_endian 1.0\nelement vertex {len(v)}\n"
                          "property float x\nproperty float y\nproperty float z\n"
                          f"element face {len(f)}\nproperty list uchar int vertex_indices\n"
                          "end_header\n").encode())
                rec = np.empty(len(f), [("n", "u1"), ("i", "<i4", (3,))])
                rec["n"], rec["i"] = 3, f
                fh.write(v.astype("<f4").tobytes() + rec.tobytes())
        paths.append(path)
    return paths


def frames(python: str, paths: list) -> dict:
    p = subprocess.run([python, "-c", FRAMES, *paths], capture_output=True, text=True,
                       timeout=1800, cwd="/")
    if p.returncode:
        raise SystemExit(f"{python}: {p.stderr.strip().splitlines()[-1]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def process(render: str, args: list) -> float:
    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        subprocess.run([render, *args, "-q", "-o", os.path.join(d, "o.png")], check=True,
                       capture_output=True, timeout=600)
        return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, help="the other checkout's interpreter")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--sizes", default="10k,1M",
                    help="the knots' triangles, comma-separated (10k, 100k, 1M, 5M)")
    ap.add_argument("--no-process", action="store_true",
                    help="warm frames only, not the whole processes")
    a = ap.parse_args()
    now = sys.executable
    sizes = [int(float(t[:-1]) * {"k": 1e3, "M": 1e6}[t[-1]]) if t[-1] in "kM" else int(t)
             for t in a.sizes.split(",")]
    paths = meshes(sizes)
    sides = {"now": now, "before": a.before}
    rows: dict = {}
    for r in range(a.rounds):
        # the two sides in turn, each first in every other round
        order = list(sides.items()) if r % 2 == 0 else list(sides.items())[::-1]
        for side, python in order:
            render = os.path.join(os.path.dirname(python), "render")
            for key, value in frames(python, paths).items():
                rows.setdefault(f"warm frame {key}", {}).setdefault(side, []).append(value)
            for label, args in () if a.no_process else (
                    ("process render house", ["house"]),
                    (f"process render {a.sizes.split(',')[-1]} mesh",
                     [paths[-1], "--view", "isometric", "--size", "1920x1080"])):
                rows.setdefault(label, {}).setdefault(side, []).append(process(render, args))
        print(f"round {r + 1}/{a.rounds} done", file=sys.stderr, flush=True)
    print("| what | now s | before s | now / before |")
    print("|---|---:|---:|---:|")
    for label, by in rows.items():
        n, b = statistics.median(by["now"]), statistics.median(by["before"])
        print(f"| {label} | {n:.4f} | {b:.4f} | {n / b:.2f}x |")


if __name__ == "__main__":
    main()

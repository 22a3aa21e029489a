#!/usr/bin/env python
"""Warm frames of kernels compiled for the baseline CPU (x86-64-v3, what the cache and the
wheels carry) against kernels compiled for this machine's own CPU, in one run.

    .venv/bin/python bench/target.py                 # a few minutes on 2 cores
    .venv/bin/python bench/target.py --rounds 3 --triangles 1000000

Each target renders in fresh processes (rounds interleaved: baseline, host, baseline, ...):
the torus-knot mesh of ../shared/bench/scenes.py at 1920x1080, z-buffer, flat / Gouraud /
Phong, the median of ``--repeats`` warm frames after one warm-up frame. The host's kernels
are compiled into a folder of their own first (``VRENDER_KERNEL_TARGET=host``,
``VRENDER_KERNEL_CACHE``), untimed. Prints a markdown table: per shading the two medians and
their ratio.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
PYTHON = os.path.join(ROOT, ".venv", "bin", "python")

SCRIPT = r"""
import json, statistics, sys, time
sys.path.insert(0, sys.argv[1])
import run as bench_run
import vrender; vrender.tune_process()
from vrender.renderer.pipeline import RenderOptions, render
from vrender.renderer.runtime import cache, jit
scene = bench_run.our_scene(bench_run.scenes.load("mesh", int(sys.argv[2])))
out = {"target": jit.TARGET}
for shading in ("flat", "gouraud", "phong"):
    opts = RenderOptions(view=bench_run.ortho_view(1920, 1080, "window"), size=(1920, 1080),
                         hsr="zbuffer", frame="window", shading=shading, edges=False)
    render(scene, opts)
    times = []
    for _ in range(int(sys.argv[3])):
        t = time.perf_counter(); render(scene, opts); times.append(time.perf_counter() - t)
    out[shading] = statistics.median(times)
print(json.dumps(out))
"""


def run(env, a):
    p = subprocess.run([PYTHON, "-c", SCRIPT, HERE, str(a.triangles), str(a.repeats)],
                       env=env, capture_output=True, text=True, check=True)
    return json.loads(p.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--triangles", type=int, default=1_000_000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=2)
    a = ap.parse_args()
    base = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_CPU", "VRENDER_"))}
    with tempfile.TemporaryDirectory(prefix="vrender-host-kernels-") as folder:
        host = dict(base, VRENDER_KERNEL_TARGET="host", VRENDER_KERNEL_CACHE=folder)
        envs = {"baseline": base, "host": host}
        runs = {name: [] for name in envs}
        for name, env in envs.items():          # compile (or load) each target's kernels
            run(env, argparse.Namespace(triangles=a.triangles, repeats=1))
        for _ in range(a.rounds):
            for name, env in envs.items():
                runs[name].append(run(env, a))
                print(f"{name}: {runs[name][-1]}", file=sys.stderr, flush=True)
    targets = {name: r[0]["target"] for name, r in runs.items()}
    print(f"| {a.triangles:,} triangles, 1920x1080, z-buffer | {targets['baseline']}, ms "
          f"| {targets['host']} (this CPU), ms | baseline / host |")
    print("|---|---:|---:|---:|")
    for shading in ("flat", "gouraud", "phong"):
        b = statistics.median(r[shading] for r in runs["baseline"])
        h = statistics.median(r[shading] for r in runs["host"])
        print(f"| {shading} | {1000 * b:.0f} | {1000 * h:.0f} | {b / h:.3f} |")


if __name__ == "__main__":
    main()

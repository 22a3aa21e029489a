#!/usr/bin/env python
"""First run: what a fresh installation pays for numba's JIT, as multiples of the import floor.

    .venv/bin/python bench/startup.py                       # about 10 minutes on 2 cores
    .venv/bin/python bench/startup.py --before ../main/.venv/bin/render
    .venv/bin/python bench/startup.py --skip-warmup --rows house,bsp

Each renderer gets an empty kernel cache of its own (``NUMBA_CACHE_DIR`` set to a fresh
temporary folder, so no other checkout's cache is touched), then runs the rows in order,
each in a fresh process: ``render house -o house.png`` first (every kernel a PNG z-buffer
render needs is compiled), then each other row, which pays only what it adds to the
kernels compiled before it, as a user meets them one after the other. With ``--before``
the same rows run for another checkout's ``render`` in its own empty cache, row by row
interleaved with ours. ``render warmup`` runs last, in one more empty cache, then again
with its cache full. The import floor (``python -c "import numpy, numba, trimesh, PIL"``,
median of 5) is measured between the rows. Prints a markdown table; writes
bench/results/startup-<timestamp>.json with every figure and each run's stderr.
"""
import argparse
import datetime
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
RENDER = os.path.join(ROOT, ".venv", "bin", "render")
PYTHON = os.path.join(ROOT, ".venv", "bin", "python")
RESULTS = os.path.join(HERE, "results")

#: (row, arguments after `render`); {out} is a folder of the run, {glb} a small GLB file
ROWS = [
    ("house", ["house", "-o", "{out}/house.png"]),
    ("bsp", ["house", "--hsr", "bsp", "-o", "{out}/house-bsp.png"]),
    ("depthsort", ["house", "--hsr", "depthsort", "-o", "{out}/house-ds.png"]),
    ("glb", ["{glb}", "-o", "{out}/box.png"]),
    ("svg", ["house", "-o", "{out}/house.svg"]),
    ("pdf", ["house", "-o", "{out}/house.pdf"]),
    ("swf", ["house", "-o", "{out}/house.swf"]),
    ("wrl", ["house", "-o", "{out}/house.wrl"]),
    ("x3d", ["house", "-o", "{out}/house.x3d"]),
    ("gif orbit", ["orbit", "house", "--frames", "4", "-o", "{out}/house.gif"]),
    ("apng orbit", ["orbit", "house", "--frames", "4", "-o", "{out}/house.apng"]),
]
#: for the table: what each row means
WHAT = {
    "house": "`render house -o house.png`, empty cache",
    "bsp": "then `render house --hsr bsp -o house.png`",
    "depthsort": "then `render house --hsr depthsort -o house.png`",
    "glb": "then `render box.glb -o box.png`",
    "svg": "then `render house -o house.svg`",
    "pdf": "then `render house -o house.pdf`",
    "swf": "then `render house -o house.swf`",
    "wrl": "then `render house -o house.wrl`",
    "x3d": "then `render house -o house.x3d`",
    "gif orbit": "then `render orbit house --frames 4 -o house.gif`",
    "apng orbit": "then `render orbit house --frames 4 -o house.apng`",
}


def timed(argv, env, cwd):
    t = time.perf_counter()
    p = subprocess.run(argv, env=env, cwd=cwd, capture_output=True, text=True)
    return {"wall_s": time.perf_counter() - t, "rc": p.returncode,
            "stderr": p.stderr.strip().splitlines()[:3]}


def import_floor(python, n=5):
    ts = [timed([python, "-c", "import numpy, numba, trimesh, PIL"], dict(os.environ), ROOT)
          for _ in range(n)]
    return statistics.median(t["wall_s"] for t in ts)


def write_glb(folder):
    subprocess.run([PYTHON, "-c", "import sys, trimesh; trimesh.creation.box()"
                    ".export(sys.argv[1])", os.path.join(folder, "box.glb")], check=True)
    return os.path.join(folder, "box.glb")


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--before", default=None, help="another checkout's render command")
    ap.add_argument("--rows", default=None, help="comma list of rows (default: all)")
    ap.add_argument("--skip-warmup", action="store_true")
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    rows = [r for r in ROWS if a.rows is None or r[0] in a.rows.split(",")]
    renders = [("ours", RENDER)] + ([("before", a.before)] if a.before else [])
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    res = {"timestamp": stamp, "loadavg_start": os.getloadavg(), "rows": {}, "floor": []}
    work = tempfile.mkdtemp(prefix="vrender-startup-")
    try:
        glb = write_glb(work)
        caches = {}
        for name, _ in renders:
            caches[name] = os.path.join(work, f"cache-{name}")
            os.makedirs(caches[name])
            os.makedirs(os.path.join(work, f"out-{name}"))
        res["floor"].append(import_floor(PYTHON))
        for row, args in rows:
            for name, cmd in renders:
                env = dict(os.environ, NUMBA_CACHE_DIR=caches[name])
                argv = [cmd] + [x.format(out=os.path.join(work, f"out-{name}"), glb=glb)
                                for x in args]
                r = timed(argv, env, work)
                res["rows"].setdefault(row, {})[name] = r
                print(f"{row} ({name}): {r['wall_s']:.1f} s, exit {r['rc']}"
                      + (f": {r['stderr'][0]}" if r["stderr"] else ""), file=sys.stderr)
            res["floor"].append(import_floor(PYTHON, 3))
        if not a.skip_warmup:
            cache = os.path.join(work, "cache-warmup")
            os.makedirs(cache)
            env = dict(os.environ, NUMBA_CACHE_DIR=cache)
            for label in ("warmup, empty cache", "warmup, full cache"):
                r = timed([RENDER, "warmup"], env, work)
                res["rows"][label] = {"ours": r}
                print(f"{label}: {r['wall_s']:.1f} s, exit {r['rc']}", file=sys.stderr)
            listing = subprocess.run([RENDER, "warmup", "--list", "--json"], env=env,
                                     capture_output=True, text=True, check=True)
            res["kernels"] = json.loads(listing.stdout)
            res["floor"].append(import_floor(PYTHON, 3))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    res["loadavg_end"] = os.getloadavg()
    floor = statistics.median(res["floor"])
    res["floor_s"] = floor
    os.makedirs(RESULTS, exist_ok=True)
    out = a.out or os.path.join(RESULTS, f"startup-{stamp}.json")
    with open(out, "w") as fh:
        json.dump(res, fh, indent=1)
    names = [n for n, _ in renders]
    print(f"Import floor {floor:.2f} s (median of {len(res['floor'])} medians); load average "
          f"{res['loadavg_start'][0]:.1f} at the start, {res['loadavg_end'][0]:.1f} at the end.\n")
    head = "| what | " + " | ".join(f"{n} s | {n} / floor" for n in names) + " | notice |"
    print(head)
    print("|---|" + "---:|---:|" * len(names) + "---|")
    for row, by in res["rows"].items():
        cells = []
        for n in names:
            r = by.get(n)
            cells.append("-" if r is None else f"{r['wall_s']:.1f}" + ("" if r["rc"] == 0
                                                                       else f" (exit {r['rc']})"))
            cells.append("-" if r is None else f"{r['wall_s'] / floor:.0f}x")
        said = next((line for line in by.get("ours", {}).get("stderr", [])
                     if line.startswith("render: compiling the renderer's kernels")), "")
        print(f"| {WHAT.get(row, '`render ' + row + '`')} | " + " | ".join(cells)
              + f" | {'yes' if said else 'no'} |")
    if "kernels" in res:
        ks = res["kernels"]
        own = [k for k in ks if k["kind"] != "inline"]
        print(f"\n{len(ks)} jitted functions: {len(own)} compiled on their own "
              f"({sum(k['kind'] == 'parallel' for k in ks)} parallel=True), "
              f"{len(ks) - len(own)} inlined; {sum(k['cached'] or 0 for k in own)} "
              f"signatures in the cache after the warmup.")
    print(f"\nwrote {out}", file=sys.stderr)


if __name__ == "__main__":
    import vrender

    vrender.tune_process()  # as the render command does
    main()

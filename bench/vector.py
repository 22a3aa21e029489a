"""Vector output benchmark: the visible-fragments SVG, the painter's SVG and matplotlib's SVG
of the same mesh, sizes and write times, measured in one run on one machine.

    .venv/bin/python bench/vector.py [--cases house,knot-10k,...] [--rounds 3] [--size 512x512]

Scenes: the built-in house; the closed torus-knot mesh of ../shared/bench/scenes.py at 1k,
10k and 100k triangles (the scene of the matplotlib anchor in ../shared/design/
perf-anchors.md: 7.4k triangles/s, about 145 bytes per input triangle); and models of
../shared/models/ of about 1k, 6k and 70k triangles (the assimp spider, spot, the Stanford
bunny). View: isometric (the peers' orthographic camera from (1, 1, 1)), fitted, flat.

Ours: the whole export of a scene that has not been rendered yet (``scene.replace()``: no
BSP tree kept), kernels compiled (one warm-up export first): ``pipeline.export`` to bytes,
median of ``--rounds``, with the stage split of the median round (fragments or ordered
polygons, colour, encode). matplotlib: mplot3d's Poly3DCollection of the same triangles with
flat Lambert colours, as ../shared/bench/peers.py's MplPeer draws them (painter's order by
centroid depth, no culling), timed around ``savefig(format="svg")`` (the anchor's measure)
and around the figure's making and its ``savefig`` (from the triangles to bytes, as ours
is from the scene); it runs in the peers'
venv (``bash bench/setup-peers.sh``), in a subprocess per mesh, one round for meshes over
50k triangles (tens of seconds each).

``--lines``: each case's SVG with the drawing's edges against the one without (the fills
alone, as the SVG was before it had lines), time and bytes, and the house's ``render`` as a
whole process with and without.
fogleman/ln's hidden-line drawing of the same scenes is compared by bench/ln_compare.py.

``--textures``: the textured models (the Duck, the milk truck, spot with its texture) as
whole ``render`` processes, SVG, PDF and SWF with their textures' images (the default) and
with ``--vector-textures mean``, each against the PNG: seconds, bytes, and the model file.

Output: a markdown table on stdout and bench/results/vector-<time>.json.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
PEERS_PYTHON = ROOT / "bench" / ".peers-venv" / "bin" / "python"

MODELS = {
    "spider": SHARED / "models" / "assimp-spider" / "spider.obj",
    "spot": SHARED / "models" / "spot" / "spot_quadrangulated.obj",
    "bunny": SHARED / "models" / "stanford-bunny" / "stanford-bunny.obj",
}
KNOTS = {"knot-1k": 1_000, "knot-10k": 10_000, "knot-100k": 100_000}
DEFAULT_CASES = ["house", *KNOTS, *MODELS]

MPL_SCRIPT = r"""
import io, json, math, sys, time
import numpy as np
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
from mpl_toolkits.mplot3d.art3d import Poly3DCollection
d = np.load(sys.argv[1]); W, H = int(sys.argv[2]), int(sys.argv[3]); rounds = int(sys.argv[4])
tri = d["tri"]; colours = d["colours"]
lo, hi = tri.reshape(-1, 3).min(0), tri.reshape(-1, 3).max(0)
centre, half = (lo + hi) / 2, (hi - lo).max() / 2


def figure():
    fig = plt.figure(figsize=(W / 100, H / 100), dpi=100)
    ax = fig.add_axes([0, 0, 1, 1], projection="3d")
    ax.set_axis_off()
    for setlim, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
        setlim(c - half, c + half)
    ax.set_box_aspect((1, 1, 1), zoom=1.45)
    pc = Poly3DCollection(tri, edgecolors="none", linewidths=0, antialiased=False)
    pc.set_facecolor(np.c_[colours, np.ones(len(colours))])
    ax.add_collection3d(pc)
    ax.view_init(elev=math.degrees(math.asin(1 / math.sqrt(3))), azim=45.0)
    ax.set_proj_type("ortho")
    return fig


savefig, whole, size = [], [], 0
for _ in range(rounds):
    t0 = time.perf_counter()
    fig = figure()
    buf = io.BytesIO()
    t1 = time.perf_counter()
    fig.savefig(buf, format="svg")
    t2 = time.perf_counter()
    plt.close(fig)
    savefig.append(t2 - t1)
    whole.append(t2 - t0)
    size = len(buf.getvalue())
import matplotlib as m
print(json.dumps({"seconds": savefig, "whole": whole, "bytes": size,
                  "matplotlib": m.__version__}))
"""


def load_case(name: str):
    from vrender.renderer.load import load_scene
    from vrender.renderer.model.scene import make_scene

    if name in KNOTS:
        sys.path.insert(0, str(SHARED / "bench"))
        import scenes

        verts, faces = scenes.torus_knot(KNOTS[name])
        start = np.arange(0, 3 * len(faces) + 1, 3)
        return make_scene(name, verts.astype(np.float64), start, faces.ravel().astype(np.int64),
                          closed=True)
    if name in MODELS:
        return load_scene(str(MODELS[name]))
    return load_scene(name)


def ours(scene, vector: str, size, rounds: int, **more) -> dict:
    from vrender.renderer import pipeline
    from vrender.renderer.options import render_options

    options = render_options(format="svg", view="isometric", size=size, vector=vector, **more)
    pipeline.export(scene.replace(), options)          # compile and warm up
    runs = []
    for _ in range(rounds):
        fresh = scene.replace()
        t = time.perf_counter()
        data, stats = pipeline.export(fresh, options)
        runs.append((time.perf_counter() - t, len(data), stats))
    runs.sort(key=lambda r: r[0])
    seconds, size_bytes, stats = runs[len(runs) // 2]
    split = {k: round(v, 4) for k, v in stats["seconds"].items() if k != "total"}
    return {"seconds": seconds, "all_seconds": [r[0] for r in runs], "bytes": size_bytes,
            "paths": stats.get("paths"), "stages": split}


def mpl(scene, size, rounds: int) -> dict | None:
    from vrender.renderer import pipeline
    from vrender.renderer.shading import shade
    from vrender.renderer.kernels.geometry import fan_triangles
    from vrender.renderer.options import render_options

    if not PEERS_PYTHON.exists():
        return None
    tri_idx, tri_face = fan_triangles(scene.poly_start, scene.poly_vert)
    work = pipeline.prepare(scene, render_options(format="svg", view="isometric"))
    colours = shade.light_faces(pipeline.face_table(scene), work.lighting)[tri_face]
    with tempfile.TemporaryDirectory() as tmp:
        npz = Path(tmp) / "mesh.npz"
        np.savez(npz, tri=scene.positions[tri_idx], colours=colours)
        p = subprocess.run([str(PEERS_PYTHON), "-c", MPL_SCRIPT, str(npz), str(size[0]),
                            str(size[1]), str(rounds)], capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"matplotlib run failed: {p.stderr[-500:]}")
    r = json.loads(p.stdout.strip().splitlines()[-1])
    r["all_seconds"] = r["seconds"]
    r["seconds"] = statistics.median(r["seconds"])
    r["whole_seconds"] = statistics.median(r["whole"])
    return r


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=",".join(DEFAULT_CASES))
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--size", default="512x512")
    ap.add_argument("--skip-mpl", action="store_true")
    ap.add_argument("--lines", action="store_true",
                    help="the drawing's edges: each case's SVG with lines (--edges) against "
                         "the one without (--no-edges, the fills alone as before), and the "
                         "house as whole processes")
    ap.add_argument("--textures", action="store_true",
                    help="textured models: SVG, PDF, SWF with images and with mean colours, "
                         "as whole processes")
    args = ap.parse_args()
    size = tuple(int(v) for v in args.size.split("x"))
    if args.textures:
        return textures_bench(args.rounds, args.size if args.size != "512x512" else None)
    if args.lines:
        return lines_bench(args.cases.split(","), size, args.rounds)
    rows = []
    for name in args.cases.split(","):
        scene = load_case(name)
        n = scene.n_triangles()
        print(f"{name}: {n:,} triangles", file=sys.stderr, flush=True)
        row = {"case": name, "triangles": n,
               "fragments": ours(scene, "fragments", size, args.rounds),
               "painter": ours(scene, "painter", size, args.rounds)}
        if not args.skip_mpl:
            row["matplotlib"] = mpl(scene, size, 1 if n > 50_000 else args.rounds)
        rows.append(row)
    print(report(rows, size))
    out = ROOT / "bench" / "results"
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"vector-{time.strftime('%Y%m%d-%H%M%S')}.json"
    path.write_text(json.dumps({"size": size, "rows": rows, "cpus": os.cpu_count(),
                                "load": os.getloadavg()}, indent=2, default=str))
    print(f"\n(written {path.relative_to(ROOT)})", file=sys.stderr)


def lines_bench(cases, size, rounds):
    """SVG with the drawing's edges against the same SVG without (what the fills alone were),
    in one run: the export's time and bytes, and the house's ``render`` as a process."""
    rows = []
    for name in cases:
        scene = load_case(name)
        n = scene.n_triangles()
        print(f"{name}: {n:,} triangles", file=sys.stderr, flush=True)
        rows.append({"case": name, "triangles": n,
                     "lines": ours(scene, "fragments", size, rounds, edges=True),
                     "fills": ours(scene, "fragments", size, rounds, edges=False),
                     "hidden": ours(scene, "fragments", size, rounds, edges=True,
                                    hidden_lines="dashed")})
    render = str(ROOT / ".venv" / "bin" / "render")
    proc = {}
    with tempfile.TemporaryDirectory() as tmp:
        for label, extra in (("lines", []), ("fills", ["--no-edges"])):
            runs = []
            for _ in range(rounds + 1):
                t = time.perf_counter()
                subprocess.run([render, "house", "--size", f"{size[0]}x{size[1]}", *extra,
                                "-o", str(Path(tmp) / "h.svg")], check=True)
                runs.append(time.perf_counter() - t)
            proc[label] = statistics.median(runs[1:])
    lines = [f"SVG at {size[0]}x{size[1]}, isometric, flat: with the drawing's edges against "
             "without (the fills alone, as before); seconds (median), bytes\n",
             "| scene | triangles | without s | with s | ratio | with hidden dashed s | "
             "without bytes | with bytes | ratio | hidden dashed bytes |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        f, ln, h = r["fills"], r["lines"], r["hidden"]
        lines.append(f"| {r['case']} | {r['triangles']:,} | {f['seconds']:.3f} | "
                     f"{ln['seconds']:.3f} | {ln['seconds'] / f['seconds']:.2f}x | "
                     f"{h['seconds']:.3f} | {f['bytes']:,} | {ln['bytes']:,} | "
                     f"{ln['bytes'] / f['bytes']:.2f}x | {h['bytes']:,} |")
    lines.append(f"\nhouse as a whole process (render house -o h.svg): with {proc['lines']:.3f} s,"
                 f" without (--no-edges) {proc['fills']:.3f} s, "
                 f"{proc['lines'] / proc['fills']:.2f}x")
    print("\n".join(lines))


TEXTURED = {
    "duck": [str(SHARED / "models" / "khronos-duck" / "Duck.glb")],
    "milk-truck": [str(ROOT / "tests" / "models" / "khronos-cesium-milk-truck"
                       / "CesiumMilkTruck.glb")],
    "spot": [str(SHARED / "models" / "spot" / "spot_triangulated.obj"), "--texture",
             str(SHARED / "models" / "spot" / "spot_texture.png")],
}


def textures_bench(rounds, size):
    """Each textured model's ``render`` as a whole process (median of ``rounds`` after one):
    PNG, and SVG, PDF, SWF with images and with ``--vector-textures mean``; bytes."""
    render = str(ROOT / ".venv" / "bin" / "render")
    sized = ["--size", size] if size else []
    lines = ["Textured models, default view and size, whole `render` processes (median of "
             f"{rounds} after one), seconds and bytes\n",
             "| model | file bytes | PNG s | format | images s | images bytes | mean s | "
             "mean bytes | images / mean bytes |",
             "|---|---:|---:|---|---:|---:|---:|---:|---:|"]
    with tempfile.TemporaryDirectory() as tmp:
        def run(args, out):
            times = []
            for _ in range(rounds + 1):
                t = time.perf_counter()
                subprocess.run([render, *args, *sized, "-q", "-o", str(out)], check=True)
                times.append(time.perf_counter() - t)
            return statistics.median(times[1:]), out.stat().st_size
        for name, args in TEXTURED.items():
            png_s, _ = run(args, Path(tmp) / "p.png")
            model = Path(args[0]).stat().st_size
            for fmt in ("svg", "pdf", "swf"):
                img_s, img_b = run(args, Path(tmp) / f"i.{fmt}")
                mean_s, mean_b = run([*args, "--vector-textures", "mean"],
                                     Path(tmp) / f"m.{fmt}")
                lines.append(f"| {name} | {model:,} | {png_s:.2f} | {fmt.upper()} | "
                             f"{img_s:.2f} | {img_b:,} | {mean_s:.2f} | {mean_b:,} | "
                             f"{img_b / mean_b:.1f}x |")
                print(lines[-1], file=sys.stderr, flush=True)
    print("\n".join(lines))


def report(rows, size) -> str:
    head = (f"SVG at {size[0]}x{size[1]}, isometric, flat; seconds to write (median), bytes, "
            "bytes per input triangle\n\n"
            "| scene | triangles | fragments s | fragments bytes (B/tri) | painter s | "
            "painter bytes (B/tri) | matplotlib savefig s | matplotlib bytes (B/tri) | "
            "matplotlib / fragments time | matplotlib / fragments size | matplotlib figure + "
            "savefig s | fragments: hsr + fragments s, colour + encode s |\n"
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    lines = [head]
    for r in rows:
        n = r["triangles"]
        f, p, m = r["fragments"], r["painter"], r.get("matplotlib")

        def cell(x):
            return f"{x['seconds']:.3f} | {x['bytes']:,} ({x['bytes'] / n:.0f})"
        mcell = cell(m) if m else "- | -"
        ratio = (f"{m['seconds'] / f['seconds']:.1f}x | {m['bytes'] / f['bytes']:.1f}x"
                 if m else "- | -")
        st = f["stages"]
        hsr = sum(v for k, v in st.items() if k not in ("colour", "encode"))
        split = f"{hsr:.3f}, {st.get('colour', 0) + st.get('encode', 0):.3f}"
        whole = f"{m['whole_seconds']:.3f}" if m else "-"
        lines.append(f"| {r['case']} | {n:,} | {cell(f)} | {cell(p)} | {mcell} | {ratio} | "
                     f"{whole} | {split} |")
    return "\n".join(lines)


if __name__ == "__main__":
    import vrender

    vrender.tune_process()  # as the render command does
    main()

#!/usr/bin/env python
"""Benchmark of the object-space hidden-surface backends next to the z-buffer, same run.

    python bench/hsr.py                    # every case (a few minutes on 2 cores)
    python bench/hsr.py --quick            # 1k and 10k only, fewer repetitions
    python bench/hsr.py --cases bunny,convex-10k

Cases (scenes built once, load excluded from every figure):

- ``mesh-N``: the closed (2,3) torus-knot tube of ../shared/bench/scenes.py (``torus_knot``)
  with N = 1k, 10k, 100k triangles; back faces culled (the default for a closed mesh).
- ``soup-N``: N random overlapping triangles (``triangle_soup``), no culling (``cull=False``).
- ``convex-10k``: a UV sphere of about 10k faces (quads and the pole triangles), a convex
  polyhedron: its BSP tree is a chain of depth n, built without recursion.
- ``bunny``: the Stanford bunny (69,451 triangles, an open mesh, so nothing is culled), the
  ``trimetric`` standard view at 800x600.

The scenes of the first three kinds are seen along (1,1,1), up +z, in parallel projection at
512x512 (the peers' ``ortho`` direction). Per case:

- depth-sort: ``stats["depthsort"]["seconds"]`` and splits, and the whole depth-sort frame
  (the sort is redone every frame).
- BSP: ``BSPTree.build`` on the scene's world batch, each repetition a new tree (build time,
  nodes, depth, splits, growth = output polygons / input polygons, default seed and
  parameters, as the pipeline builds it).
- z-buffer frames and bsp frames, interleaved so that both see the same load on a shared
  machine: a whole ``render(..., hsr="zbuffer")`` frame, and a whole bsp frame once the tree
  is in the scene's cache (traversal + painting: the first bsp render of a scene builds the
  tree, later renders of the same scene object reuse it); traversal = ``order_seconds`` (the
  in-order walk for the view's eye, writing the ordered polygons).
- fragments: ``fragments(scene, RenderOptions(..., hsr="bsp"))`` with the tree cached (the
  exact visible fragments of Script 10.3.7: projection, front-to-back order, Clipper).

The backends run with their work limits scaled far up (--hsr-budget), so that every case is
measured; the JSON records for each case whether the default limits would have let the
depth-sort and the BSP build through (``within_default_limit``).

Depth-sort and fragments of a case predicted to take longer than --slow-limit and
--fragments-limit seconds (extrapolated from the smaller cases of the same kind) are skipped
and reported as such. Before each case the script waits (up to --quiet-wait seconds) for the
other processes to leave the machine mostly idle, and it records the share of the CPU they
took during the case ("others' CPU").

Every time is the median (and the minimum) of several repetitions: the machine is shared, so
single runs are noisy. Ratios are medians over the z-buffer frame's median (the JSON also
has the ratios of the fastest repetitions, the least disturbed by other processes). The
bunny row is checked against three requirements: BSP build and depth-sort within 100x the
z-buffer frame, traversal + painting within 2x.

Prints a markdown table and writes bench/results/hsr-<timestamp>.json.
"""
import argparse
import contextlib
import datetime
import gc
import importlib.util
import json
import os
import platform
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
PROJECT_PY = os.path.join(ROOT, ".venv", "bin", "python")
SHARED = os.path.abspath(os.environ.get("SHARED", os.path.join(ROOT, "..", "shared")))
SCENES_PY = os.path.join(SHARED, "bench", "scenes.py")
BUNNY = os.path.join(SHARED, "models", "stanford-bunny", "stanford-bunny.obj")
RESULTS = os.path.join(HERE, "results")

# requirements checked on the bunny (ratios to the z-buffer frame of the same view)
MAX_BUILD_RATIO = 100.0
MAX_DEPTHSORT_RATIO = 100.0
MAX_PAINT_RATIO = 2.0

try:
    import numpy as np
    from vrender.renderer.model import batch as batch_mod
    from vrender.renderer.hsr import bsp as bsp_mod
    from vrender.renderer.hsr import depthsort as depthsort_mod
    from vrender.renderer.hsr.bsp import BSPTree
    from vrender.renderer.load import load_file
    from vrender.renderer.pipeline import RenderOptions, fragments, render
    from vrender.renderer.model.scene import make_scene
    from vrender.renderer.stages.view import ViewModel, standard_view
except ImportError:
    if os.path.exists(PROJECT_PY) and os.environ.get("BENCH_REEXEC") != "1":
        os.environ["BENCH_REEXEC"] = "1"
        os.execv(PROJECT_PY, [PROJECT_PY, os.path.abspath(__file__)] + sys.argv[1:])
    raise


def load_module(name, path):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def log(*parts):
    print(*parts, file=sys.stderr, flush=True)


# ------------------------------------------------------------------ scenes and views
def triangles_scene(name, verts, faces, closed):
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    start = np.arange(0, 3 * len(faces) + 1, 3, dtype=np.int64)
    return make_scene(name, verts, start, faces.reshape(-1), closed=closed)


def uv_sphere(n_lon=100, n_lat=101):
    """A convex polyhedron: n_lon * (n_lat - 2) planar quads (isosceles trapezoids) and
    2 * n_lon pole triangles, vertices on the unit sphere, counter-clockwise from outside."""
    theta = np.linspace(0.0, np.pi, n_lat + 1)[1:-1]          # latitude rings, no poles
    phi = np.linspace(0.0, 2 * np.pi, n_lon, endpoint=False)
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    ring = np.stack([st * np.cos(phi), st * np.sin(phi), np.repeat(ct, n_lon, axis=1)], -1)
    verts = np.concatenate([[[0.0, 0.0, 1.0]], ring.reshape(-1, 3), [[0.0, 0.0, -1.0]]])
    top, bottom = 0, len(verts) - 1

    def vid(i, j):  # ring i (0 = nearest the north pole), longitude j
        return 1 + i * n_lon + (j % n_lon)

    start, vert = [0], []
    for j in range(n_lon):
        vert += [top, vid(0, j), vid(0, j + 1)]
        start.append(len(vert))
    for i in range(n_lat - 2):
        for j in range(n_lon):
            vert += [vid(i, j), vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1)]
            start.append(len(vert))
    for j in range(n_lon):
        vert += [bottom, vid(n_lat - 2, j + 1), vid(n_lat - 2, j)]
        start.append(len(vert))
    scene = make_scene("uv-sphere", verts, np.array(start), np.array(vert))
    assert scene.closed, "the UV sphere must be closed and consistently oriented"
    return scene


def ortho_view():
    """Parallel projection along (1,1,1), up +z."""
    return ViewModel(name="ortho", vrp=(0, 0, 0), vpn=(1, 1, 1), vuv=(0, 0, 1), prp=(0, 0, 1))


def make_case(name, scenes_mod):
    """(scene, view, size, cull, description) of a case name."""
    kind, _, size_label = name.partition("-")
    if kind == "bunny":
        scene = load_file(BUNNY)
        return scene, standard_view("trimetric"), (800, 600), None, \
            "Stanford bunny, trimetric, 800x600"
    if kind == "convex":
        scene = uv_sphere()
        return scene, ortho_view(), (512, 512), None, \
            f"UV sphere ({scene.n_faces} faces), ortho (1,1,1), 512x512"
    n = int(size_label.rstrip("k")) * (1000 if size_label.endswith("k") else 1)
    if kind == "mesh":
        v, f = scenes_mod.torus_knot(n)
        return triangles_scene(name, v, f, closed=True), ortho_view(), (512, 512), None, \
            "closed torus knot, ortho (1,1,1), 512x512, culled"
    if kind == "soup":
        v, f, _ = scenes_mod.triangle_soup(n)
        return triangles_scene(name, v, f, closed=False), ortho_view(), (512, 512), False, \
            "triangle soup, ortho (1,1,1), 512x512, no culling"
    raise SystemExit(f"unknown case {name!r}")


# ------------------------------------------------------------------ timing
class Contention:
    """CPU time used by other processes while it is alive, as a fraction of the machine
    (0: idle otherwise; 0.5: another process kept one of two cores busy)."""

    def __init__(self):
        self.busy0, self.own0, self.t0 = self._busy(), self._own(), time.monotonic()

    @staticmethod
    def _busy():
        try:
            with open("/proc/stat") as fh:
                v = [int(x) for x in fh.readline().split()[1:9]]
        except (OSError, ValueError):
            return None
        # user nice system idle iowait irq softirq steal: all but idle and iowait
        return (sum(v) - v[3] - v[4]) / os.sysconf("SC_CLK_TCK")

    @staticmethod
    def _own():
        t = os.times()
        return t.user + t.system + t.children_user + t.children_system

    def others(self):
        busy, wall = self._busy(), time.monotonic() - self.t0
        if busy is None or self.busy0 is None or wall <= 0:
            return None
        used = (busy - self.busy0) - (self._own() - self.own0)
        return round(max(0.0, used) / (wall * os.cpu_count()), 3)


def wait_for_quiet(max_wait, threshold=0.10, sample=1.0):
    """Wait (at most max_wait s) for a `sample`-second window in which other processes use
    less than `threshold` of the machine. Returns (seconds waited, last sample)."""
    t0 = time.monotonic()
    while True:
        meter = Contention()
        time.sleep(sample)
        last = meter.others()
        waited = time.monotonic() - t0
        if last is None or last < threshold or waited >= max_wait:
            return round(waited, 1), last


def repeat(fn, reps, budget, min_reps=3):
    """Call fn up to `reps` times; stop once `budget` seconds are spent and `min_reps` calls
    are made, or after a single call that alone took longer than the budget. Returns the
    wall times and fn's last value."""
    times, value = [], None
    gc.collect()
    t_start = time.perf_counter()
    with gc_paused():
        while len(times) < reps:
            t = time.perf_counter()
            value = fn()
            times.append(time.perf_counter() - t)
            spent = time.perf_counter() - t_start
            if spent > budget and (len(times) >= min_reps or times[0] > budget):
                break
    return times, value


@contextlib.contextmanager
def gc_paused():
    """No garbage collection while timing (a collection between two frames also empties
    the caches, which costs the frame with the larger working set more)."""
    gc.disable()
    try:
        yield
    finally:
        gc.enable()


def summary(xs):
    xs = [float(x) for x in xs]
    if not xs:
        return None
    return {"median": statistics.median(xs), "min": min(xs), "max": max(xs), "n": len(xs),
            "all": xs}


def stage_medians(stage_lists):
    return {k: statistics.median(v) for k, v in stage_lists.items()}


class Extrapolation:
    """Seconds of a figure predicted for a larger case of a kind already measured: a power
    law through the last two sizes (exponent kept in [1, 2]), or linear with a 30 % margin
    from a single size."""

    def __init__(self):
        self.points = {}

    def add(self, kind, what, faces, seconds):
        self.points.setdefault((kind, what), []).append((faces, seconds))

    def predict(self, kind, what, faces):
        pts = self.points.get((kind, what), [])
        if not pts:
            return None
        if len(pts) == 1:
            f0, t0 = pts[0]
            return t0 * faces / f0 * 1.3
        (f0, t0), (f1, t1) = pts[-2:]
        k = 1.0
        if f1 > f0 and t0 > 0 and t1 > 0:
            k = min(max(np.log(t1 / t0) / np.log(f1 / f0), 1.0), 2.0)
        return t1 * (faces / f1) ** k


def run_case(name, scenes_mod, args, extra):
    scene, view, size, cull, what = make_case(name, scenes_mod)
    kind = name.split("-")[0]
    reps, budget = args.reps, args.budget
    opts = dict(view=view, size=size, cull=cull, hsr_budget=args.hsr_budget)
    row = {"case": name, "what": what, "faces": scene.n_faces,
           "triangles": scene.n_triangles(), "closed": bool(scene.closed),
           "size": list(size), "view": view.name}
    if args.quiet_wait > 0:
        row["waited_for_quiet_s"], row["others_cpu_before"] = wait_for_quiet(args.quiet_wait)
    row["loadavg_1min_start"] = round(os.getloadavg()[0], 2)
    meter = Contention()
    log(f"== {name}: {what}, {scene.n_faces} faces")

    # the z-buffer has no work limits: a budget given to it would be refused as doing nothing
    oz = RenderOptions(hsr="zbuffer", **{k: v for k, v in opts.items() if k != "hsr_budget"})
    res = render(scene, oz)
    row["culled"] = res.stats["cull"]["culled"]
    row["back_face_culling"] = res.stats["cull"]["back_face_culling"]
    row["zbuffer_triangles_raster"] = res.stats["triangles_raster"]

    # depth-sort: the sort (stats) and the whole frame, which redoes the sort
    predicted = extra.predict(kind, "depthsort", scene.n_faces)
    if predicted is not None and predicted > args.slow_limit:
        row["depthsort_frame"] = row["depthsort_sort"] = row["depthsort"] = None
        row["depthsort_note"] = (f"skipped: about {predicted:.0f} s a frame predicted from the "
                                 f"smaller {kind} cases, over the {args.slow_limit:.0f} s limit")
        log(f"   depth-sort {row['depthsort_note']}")
    else:
        od = RenderOptions(hsr="depthsort", **opts)
        sort_s, ds = [], {}

        def ds_frame():
            r = render(scene, od)
            sort_s.append(r.stats["depthsort"]["seconds"])
            ds.update(r.stats["depthsort"])
            return r

        t, _ = repeat(ds_frame, reps, budget)
        row["depthsort_frame"] = summary(t)
        row["depthsort_sort"] = summary(sort_s)
        row["depthsort"] = {k: v for k, v in ds.items() if k != "seconds"}
        row["depthsort"]["within_default_limit"] = bool(
            ds["work"] <= depthsort_mod.work_limit(ds["n_in"]))
        extra.add(kind, "depthsort", scene.n_faces, row["depthsort_frame"]["median"])
        log(f"   depth-sort {row['depthsort_sort']['median']:.3f} s, {ds['splits']} splits "
            f"(split limit {8 * ds['n_in'] + 64}), {ds['unresolved']} unresolved, "
            f"frame {row['depthsort_frame']['median']:.3f} s")

    # BSP build: a new tree every repetition, on the world batch the pipeline builds it from
    world = batch_mod.from_scene(scene)
    trees = []

    def build():
        trees[:] = [BSPTree.build(world, seed=0, budget=args.hsr_budget)]

    t, _ = repeat(build, reps, budget)
    tree = trees[0]
    row["bsp_build"] = summary(t)
    row["bsp"] = {k: v for k, v in tree.stats.items() if k != "build_seconds"}
    max_work, max_polys = bsp_mod.limits(tree.stats["polygons_in"] - tree.stats["degenerate"])
    row["bsp"]["within_default_limit"] = bool(tree.stats["work"] <= max_work
                                              and tree.stats["polygons_out"] <= max_polys)
    log(f"   bsp build {row['bsp_build']['median']:.3f} s, nodes {tree.stats['nodes']}, "
        f"depth {tree.stats['depth']}, splits {tree.stats['splits']}, "
        f"growth {tree.stats['growth']:.2f}")
    del trees[:], tree

    # z-buffer frames and bsp frames (tree cached: traversal + painting), interleaved so that
    # both see the same load; the first bsp render of the scene builds its tree
    ob = RenderOptions(hsr="bsp", **opts)
    scene.cache.clear()
    t0 = time.perf_counter()
    r = render(scene, ob)
    row["bsp_first_frame_s"] = time.perf_counter() - t0
    render(scene, oz)
    zt, bt, order_s, zst, bst = [], [], [], {}, {}
    gc.collect()
    t_start = time.perf_counter()
    with gc_paused():
        while len(zt) < args.frames or (time.perf_counter() - t_start < args.frame_time
                                        and len(zt) < 5 * args.frames):
            for o, times, stages in ((oz, zt, zst), (ob, bt, bst)):
                t = time.perf_counter()
                r = render(scene, o)
                times.append(time.perf_counter() - t)
                for k, v in r.stats["seconds"].items():
                    stages.setdefault(k, []).append(v)
                if o is ob:
                    order_s.append(r.stats["bsp"]["order_seconds"])
                    row["bsp_triangles_raster"] = r.stats["triangles_raster"]
    row["zbuffer_frame"] = summary(zt)
    row["bsp_frame"] = summary(bt)
    row["bsp_order"] = summary(order_s)
    row["zbuffer_stages_s"] = stage_medians(zst)
    row["bsp_stages_s"] = stage_medians(bst)
    log(f"   zbuffer frame {row['zbuffer_frame']['median'] * 1e3:.1f} ms, bsp traversal "
        f"{row['bsp_order']['median'] * 1e3:.1f} ms, traversal+painting "
        f"{row['bsp_frame']['median'] * 1e3:.1f} ms")

    # exact visible fragments (tree cached)
    predicted = extra.predict(kind, "fragments", scene.n_faces)
    if predicted is not None and predicted > args.fragments_limit:
        row["fragments"] = None
        row["fragments_note"] = (f"skipped: about {predicted:.0f} s predicted from the smaller "
                                 f"{kind} cases, over the {args.fragments_limit:.0f} s limit")
        log(f"   fragments {row['fragments_note']}")
    else:
        fs = []

        def frag():
            f = fragments(scene, ob)
            fs.append(f.stats)
            return f

        t, _ = repeat(frag, reps, budget, min_reps=1 if (predicted or 0) > budget / 3 else 3)
        row["fragments"] = summary(t)
        st = fs[-1]
        row["fragments_stats"] = {k: st[k] for k in ("polygons", "fragments", "rings", "pairs",
                                                     "clipped")}
        extra.add(kind, "fragments", scene.n_faces, row["fragments"]["median"])
        log(f"   fragments {row['fragments']['median']:.3f} s "
            f"({st['fragments']} fragments, {st['pairs']} overlapping pairs)")

    z = row["zbuffer_frame"]["median"]
    row["ratios"] = {}
    for key in ("depthsort_sort", "depthsort_frame", "bsp_build", "bsp_order", "bsp_frame",
                "fragments"):
        row["ratios"][key] = row[key]["median"] / z if row.get(key) else None
    # the same with the fastest repetitions of both, the least disturbed by other processes
    row["ratios_of_minima"] = {k: (row[k]["min"] / row["zbuffer_frame"]["min"]
                                   if row.get(k) else None) for k in row["ratios"]}
    row["others_cpu"] = meter.others()
    row["loadavg_1min_end"] = round(os.getloadavg()[0], 2)
    del scene, world
    gc.collect()
    return row


# ------------------------------------------------------------------ report
def ms(s):
    if s is None:
        return "-"
    return f"{s * 1e3:.1f} ms" if s < 1.0 else f"{s:.2f} s"


def t_cell(d):
    """median (min) of a summary."""
    if not d:
        return "skipped"
    return f"{ms(d['median'])} ({ms(d['min'])})"


def x(r):
    return "-" if r is None else (f"{r:.2f}x" if r < 10 else f"{r:.1f}x" if r < 1000 else
                                  f"{r:.0f}x")


def report(rows):
    out = ["Times: median (min) over the repetitions (n in the JSON). z-buffer and bsp frames "
           "are interleaved; the bsp frame reuses the scene's tree (traversal + painting).", ""]
    head = ["case", "faces", "z-buffer frame", "depth-sort", "DS splits", "depth-sort frame",
            "BSP build", "traversal", "nodes", "depth", "BSP splits", "growth",
            "traversal+painting", "fragments"]
    out.append("| " + " | ".join(head) + " |")
    out.append("|" + "---|" * len(head))
    for r in rows:
        b = r["bsp"]
        ds = r.get("depthsort") or {}
        out.append("| " + " | ".join([
            r["case"], str(r["faces"]), t_cell(r["zbuffer_frame"]), t_cell(r["depthsort_sort"]),
            str(ds.get("splits", "-")), t_cell(r["depthsort_frame"]), t_cell(r["bsp_build"]),
            t_cell(r["bsp_order"]), str(b["nodes"]), str(b["depth"]), str(b["splits"]),
            f"{b['growth']:.2f}", t_cell(r["bsp_frame"]), t_cell(r.get("fragments"))]) + " |")
    out += ["", "Ratios to the z-buffer frame of the same case (medians over median):", ""]
    head = ["case", "depth-sort", "depth-sort frame", "BSP build", "traversal",
            "traversal+painting", "fragments", "others' CPU"]
    out.append("| " + " | ".join(head) + " |")
    out.append("|" + "---|" * len(head))
    for r in rows:
        q = r["ratios"]
        oc = r.get("others_cpu")
        out.append("| " + " | ".join([r["case"]] + [x(q[k]) for k in (
            "depthsort_sort", "depthsort_frame", "bsp_build", "bsp_order", "bsp_frame",
            "fragments")] + ["-" if oc is None else f"{oc:.0%}"]) + " |")
    notes = []
    for r in rows:
        for key, label in (("depthsort_note", "depth-sort"), ("fragments_note", "fragments")):
            if r.get(key):
                notes.append(f"- {r['case']}: {label} {r[key]}")
        ds = r.get("depthsort")
        if ds and ds.get("unresolved"):
            notes.append(f"- {r['case']}: depth-sort used its whole split budget (8 n + 64 = "
                         f"{8 * ds['n_in'] + 64}) and painted {ds['unresolved']} cycles unsplit")
    if notes:
        out += [""] + notes
    bunny = next((r for r in rows if r["case"] == "bunny"), None)
    if bunny:
        zs, bs = bunny["zbuffer_stages_s"], bunny["bsp_stages_s"]
        stages = [k for k in ("prepare", "hsr", "view", "clip", "cull", "device", "raster",
                              "shade", "total") if k in zs or k in bs]
        out += ["", "Bunny frame by stage (medians; raster triangles: z-buffer "
                f"{bunny['zbuffer_triangles_raster']}, bsp {bunny['bsp_triangles_raster']}):", ""]
        out.append("| frame | " + " | ".join(stages) + " |")
        out.append("|" + "---|" * (len(stages) + 1))
        for label, st in (("z-buffer", zs), ("bsp, tree built", bs)):
            out.append(f"| {label} | " + " | ".join(ms(st.get(k)) for k in stages) + " |")
    return "\n".join(out)


def requirements(rows):
    """PASS/FAIL lines for the bunny row."""
    bunny = next((r for r in rows if r["case"] == "bunny"), None)
    if bunny is None:
        return [], None
    q, qm = bunny["ratios"], bunny["ratios_of_minima"]
    checks = [
        ("BSP build", "bsp_build", MAX_BUILD_RATIO),
        ("depth-sort", "depthsort_sort", MAX_DEPTHSORT_RATIO),
        ("traversal+painting", "bsp_frame", MAX_PAINT_RATIO),
    ]
    lines, result = [], {}
    for label, key, limit in checks:
        ratio = q[key]
        ok = ratio is not None and ratio <= limit
        text = f"bunny: {label} <= {limit:g}x the z-buffer frame"
        lines.append(f"{'PASS' if ok else 'FAIL'}  {text}: {x(ratio)} "
                     f"(median over median; {x(qm[key])} fastest over fastest)")
        result[text] = {"ratio": ratio, "ratio_of_minima": qm[key], "limit": limit,
                        "pass": ok}
    return lines, result


def machine_info():
    def git(*a):
        try:
            return subprocess.run(["git", *a], cwd=ROOT, capture_output=True, text=True,
                                  timeout=10).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return None

    import numba
    return {"python": platform.python_version(), "numpy": np.__version__,
            "numba": numba.__version__, "numba_threads": numba.get_num_threads(),
            "cpu_count": os.cpu_count(), "platform": platform.platform(),
            "git_head": git("rev-parse", "HEAD"),
            "git_dirty": bool(git("status", "--porcelain", "--untracked-files=no"))}


ALL_CASES = ["mesh-1k", "mesh-10k", "mesh-100k", "soup-1k", "soup-10k", "soup-100k",
             "convex-10k", "bunny"]
QUICK_CASES = ["mesh-1k", "mesh-10k", "soup-1k", "soup-10k", "convex-10k", "bunny"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", help="comma-separated, from " + ",".join(ALL_CASES))
    ap.add_argument("--quick", action="store_true", help="skip the 100k cases, fewer repeats")
    ap.add_argument("--reps", type=int, default=5, help="repetitions per figure (at most)")
    ap.add_argument("--budget", type=float, default=20.0,
                    help="seconds per figure after which repetitions stop (at least 3 made)")
    ap.add_argument("--frames", type=int, default=9,
                    help="interleaved z-buffer and bsp frames per case (at least)")
    ap.add_argument("--frame-time", type=float, default=3.0,
                    help="keep adding interleaved frames until this many seconds are spent")
    ap.add_argument("--slow-limit", type=float, default=120.0,
                    help="skip depth-sort where a frame is predicted to take longer (seconds)")
    ap.add_argument("--fragments-limit", type=float, default=60.0,
                    help="skip fragments of a case predicted to take longer (seconds)")
    ap.add_argument("--quiet-wait", type=float, default=20.0,
                    help="before each case, wait up to this long for the other processes to "
                         "leave the machine mostly idle (0: do not wait)")
    ap.add_argument("--hsr-budget", type=float, default=1e6,
                    help="scale of the backends' work limits (default: far past them, so "
                         "that every case is measured; the JSON says whether the default "
                         "limits would have let it through)")
    ap.add_argument("--out", default=None, help="JSON path (default bench/results/hsr-*.json)")
    args = ap.parse_args()
    if args.quick:
        args.reps, args.budget, args.frames, args.frame_time = 3, 8.0, 5, 1.0
    cases = args.cases.split(",") if args.cases else (QUICK_CASES if args.quick else ALL_CASES)
    scenes_mod = load_module("peer_scenes", SCENES_PY)

    rows, extra = [], Extrapolation()
    t_all = time.perf_counter()
    for name in cases:
        rows.append(run_case(name, scenes_mod, args, extra))

    table = report(rows)
    lines, checks = requirements(rows)
    print(table)
    if lines:
        print()
        print("\n".join(lines))

    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    os.makedirs(RESULTS, exist_ok=True)
    path = args.out or os.path.join(RESULTS, f"hsr-{stamp}.json")
    doc = {"benchmark": "hsr", "timestamp": stamp, "machine": machine_info(),
           "seconds_total": time.perf_counter() - t_all,
           "options": {k: v for k, v in vars(args).items() if k != "out"} | {"seed": 0},
           "requirements": checks, "cases": rows, "table_md": table,
           "pass_fail": lines}
    with open(path, "w") as fh:
        json.dump(doc, fh, indent=1)
    log(f"wrote {os.path.relpath(path, ROOT)}")


if __name__ == "__main__":
    import vrender

    vrender.tune_process()  # as the render command does
    main()

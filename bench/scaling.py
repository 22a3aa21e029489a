#!/usr/bin/env python
"""Cost of a warm frame against triangles and pixels, for each backend and shading mode,
with the split by stage; the speed-up from one to two threads; peak memory.

    python bench/scaling.py              # every table, about 10 minutes on 2 busy cores
    python bench/scaling.py --quick      # fewer sizes and re-renders
    python bench/scaling.py --tables threads,memory

Tables (each a markdown table on stdout; every figure also in bench/results/scaling-*.json):

- ``peers``: target 3: our flat frame of the mesh at 10k to 5M triangles, 1920x1080, with and
  without outlines, next to pyrender/llvmpipe and the naive one-thread numba z-buffer
  (bench/run.py's peers, same mesh and camera) and to another checkout's frame (``--before``),
  in interleaved rounds; and the 5M / 1M cost per triangle;
- ``triangles``: the torus-knot mesh of ../shared/bench/scenes.py at 1k, 10k, 100k, 1M and 5M
  triangles, 1920x1080, z-buffer, flat / Gouraud / Phong, the peers' orthographic camera and
  window (as bench/run.py), no outlines (the peers draw none);
- ``pixels``: the 1M mesh at 256x256, 512x512, 1920x1080 and 4096x4096, same modes;
- ``objectspace``: depth-sort and BSP (flat, 512x512) up to ``--objectspace-max`` triangles,
  next to the z-buffer frame of the same case; the BSP tree is built once per scene (its
  build is timed alone, as bench/hsr.py does) and the frame is the traversal and painting;
- ``soup``: the 1M random soup (a colour per face, given per vertex: every soup vertex
  belongs to one face; no culling), flat, 1920x1080;
- ``threads``: the 1M mesh at 1920x1080, flat, in fresh processes with NUMBA_NUM_THREADS=1
  and 2, interleaved (1 2 1 2 ...), median of each;
- ``memory``: peak resident set (VmHWM) of a fresh process that builds the 1M mesh and
  renders it at 4096x4096, per shading mode, and the same process's peak before the render.

Each frame is the median of ``--repeats`` warm re-renders (after one warm-up render); the
stage columns are the medians of ``result.stats["seconds"]``. Times are wall clock on a
shared machine: the JSON keeps every repetition and the share of the machine others used.
"""
import argparse
import datetime
import json
import os
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
PROJECT_PY = os.path.join(ROOT, ".venv", "bin", "python")
try:
    import numpy as np
    from vrender.renderer.pipeline import RenderOptions, render
except ImportError:
    if os.path.exists(PROJECT_PY) and os.environ.get("BENCH_REEXEC") != "1":
        os.environ["BENCH_REEXEC"] = "1"
        os.execv(PROJECT_PY, [PROJECT_PY, os.path.abspath(__file__)] + sys.argv[1:])
    raise

sys.path.insert(0, HERE)
import run as bench_run  # noqa: E402  (the scenes, the camera and the contention meter)

scenes = bench_run.scenes
STAGES = ("setup", "world", "bsp", "view", "clip", "project", "cull", "depthsort", "device",
          "raster", "shade")
SHADINGS = ("flat", "gouraud", "phong")


def log(*parts):
    print(*parts, file=sys.stderr, flush=True)


def mesh_scene(n_target):
    return bench_run.our_scene(scenes.load("mesh", n_target))


def soup_scene(n_target):
    from vrender.renderer.model.scene import make_scene

    d = scenes.load("soup", n_target)
    faces = d["faces"]
    colours = np.repeat(np.asarray(d["face_rgb"], np.float64), 3, axis=0)
    return make_scene("soup", d["verts"], np.arange(0, 3 * len(faces) + 1, 3),
                      faces.reshape(-1), vertex_colors=colours)


def frame(scene, width, height, repeats, hsr="zbuffer", shading="flat", **more):
    """Warm median of ``repeats`` frames after one warm-up, with the stage split."""
    opts = RenderOptions(view=bench_run.ortho_view(width, height, "window"),
                         size=(width, height), hsr=hsr, frame="window", shading=shading,
                         edges=False, **more)
    meter = bench_run.Contention()
    t = time.perf_counter()
    result = render(scene, opts)
    first = time.perf_counter() - t
    times, stages = [], {}
    for _ in range(repeats):
        t = time.perf_counter()
        result = render(scene, opts)
        times.append(time.perf_counter() - t)
        for k, v in result.stats["seconds"].items():
            stages.setdefault(k, []).append(v)
    return {"n": scene.n_triangles(), "res": f"{width}x{height}", "hsr": hsr,
            "shading": shading, "render_s": statistics.median(times), "min_s": min(times),
            "first_s": first, "times_s": times,
            "stages_s": {k: statistics.median(v) for k, v in stages.items()},
            "triangles_raster": result.stats.get("triangles_raster"),
            "others_cpu": meter.others()}


def ms(x):
    """Seconds as milliseconds, for the tables' "ms" columns."""
    return "-" if x is None else f"{x * 1e3:.1f}"


def split_table(rows, first_cols):
    used = [s for s in STAGES if any(r["stages_s"].get(s, 0) > 0 for r in rows)]
    head = first_cols + ["frame ms", "ns / triangle", "ns / pixel"] + [f"{s} ms" for s in used] \
        + ["others' CPU"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        w, h = (int(x) for x in r["res"].split("x"))
        cells = [f"{r['n']:,}", r["res"], r["hsr"], r["shading"], ms(r["render_s"]),
                 f"{r['render_s'] / r['n'] * 1e9:.0f}", f"{r['render_s'] / (w * h) * 1e9:.1f}"]
        cells += [ms(r["stages_s"].get(s)) for s in used]
        cells.append("-" if r["others_cpu"] is None else f"{r['others_cpu'] * 100:.0f} %")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def triangles_table(a, res):
    rows = []
    for n_target in a.n:
        scene = mesh_scene(n_target)
        for shading in SHADINGS:
            r = frame(scene, 1920, 1080, a.repeats, shading=shading)
            log(f"triangles: {r['n']:,} {shading}: {r['render_s'] * 1e3:.1f} ms")
            rows.append(r)
        del scene
    res["triangles"] = rows
    # the per-triangle cost of 5M against 1M (target 3: at most 2x)
    by = {(r["n"] // 100000, r["shading"]): r for r in rows}
    notes = []
    for shading in SHADINGS:
        big, one = by.get((50, shading)), by.get((9, shading))
        if big and one:
            ratio = (big["render_s"] / big["n"]) / (one["render_s"] / one["n"])
            notes.append(f"5M / 1M per triangle, {shading}: {ratio:.2f}x")
    res["triangles_notes"] = notes
    return ("### Cost against triangles (torus knot, 1920x1080, z-buffer)\n\n"
            + split_table(rows, ["triangles", "size", "backend", "shading"]) + "\n\n"
            + "\n".join(f"- {x}" for x in notes) + "\n")


def pixels_table(a, res):
    scene = mesh_scene(a.pixels_n)
    rows = []
    for (w, h) in a.sizes:
        for shading in SHADINGS:
            r = frame(scene, w, h, a.repeats, shading=shading)
            log(f"pixels: {w}x{h} {shading}: {r['render_s'] * 1e3:.1f} ms")
            rows.append(r)
    res["pixels"] = rows
    return (f"### Cost against pixels (torus knot of {scene.n_triangles():,} triangles, "
            "z-buffer)\n\n" + split_table(rows, ["triangles", "size", "backend", "shading"])
            + "\n")


def objectspace_table(a, res):
    rows, builds = [], []
    for n_target in [n for n in a.n if n <= a.objectspace_max]:
        scene = mesh_scene(n_target)
        rows.append(frame(scene, 512, 512, a.repeats, hsr="zbuffer"))
        r = frame(scene, 512, 512, max(3, a.repeats // 3), hsr="depthsort")
        rows.append(r)
        # the tree is built on the first frame and kept with the scene: time its build
        # alone on a copy of the cache, then the frames (traversal and painting)
        t = time.perf_counter()
        opts = RenderOptions(view=bench_run.ortho_view(512, 512, "window"), size=(512, 512),
                             hsr="bsp", frame="window", shading="flat", edges=False)
        render(scene, opts)
        builds.append({"n": scene.n_triangles(), "build_and_first_s": time.perf_counter() - t})
        rows.append(frame(scene, 512, 512, a.repeats, hsr="bsp"))
        log(f"objectspace: {scene.n_triangles():,}: " + ", ".join(
            f"{x['hsr']} {x['render_s'] * 1e3:.1f} ms" for x in rows[-3:])
            + f", bsp build + first frame {builds[-1]['build_and_first_s']:.2f} s")
        del scene
    res["objectspace"] = rows
    res["bsp_build"] = builds
    text = ("### Object-space backends (torus knot, 512x512, flat)\n\n"
            + split_table(rows, ["triangles", "size", "backend", "shading"]) + "\n\n")
    text += "\n".join(f"- BSP tree build and first frame, {b['n']:,} triangles: "
                      f"{b['build_and_first_s']:.2f} s" for b in builds) + "\n"
    return text


FIRST_FRAME_SCRIPT = r"""
import json, sys, time
sys.path.insert(0, sys.argv[1])
import scaling
import vrender; getattr(vrender, "tune_process", lambda: None)()
from vrender.renderer.pipeline import RenderOptions, render
scene = scaling.soup_scene(int(sys.argv[2]))
opts = RenderOptions(view=scaling.bench_run.ortho_view(1920, 1080, "window"),
                     size=(1920, 1080), hsr="zbuffer", frame="window", shading="flat",
                     edges=False, cull=False)
t = time.perf_counter()
r = render(scene, opts)
print(json.dumps({"wall_s": time.perf_counter() - t, "stages_s": r.stats["seconds"]}))
"""


def soup_table(a, res):
    scene = soup_scene(a.soup_n)
    rows, peers, firsts = [], [], []
    have_peers = os.path.exists(bench_run.PEERS_PY)
    for _ in range(2):  # ours, pyrender, ours in a fresh process; twice, interleaved
        rows.append(frame(scene, 1920, 1080, max(3, a.repeats // 2), shading="flat",
                          cull=False))
        if have_peers:
            peers.append(bench_run.run_peer("pyrender", a.soup_n, 1920, 1080, 20.0,
                                            scene="soup"))
        p = subprocess.run([sys.executable, "-c", FIRST_FRAME_SCRIPT, HERE, str(a.soup_n)],
                           capture_output=True, text=True, check=True)
        firsts.append(json.loads(p.stdout.strip().splitlines()[-1]))
        log(f"soup: warm {rows[-1]['render_s'] * 1e3:.1f} ms, first frame in a fresh process "
            f"{firsts[-1]['stages_s']['total'] * 1e3:.1f} ms"
            + (f", pyrender {peers[-1].get('render_s', 0) * 1e3:.1f} ms" if peers else ""))
    best = min(rows, key=lambda r: r["render_s"])
    first = min(f["stages_s"]["total"] for f in firsts)
    ok = [p["render_s"] for p in peers if p.get("status") == "ok"]
    pyr = min(ok) if ok else None
    res["soup"] = {"ours": rows, "pyrender": peers, "first_frame": firsts}
    text = ("### Deep scene: random soup, a colour per face, no culling, 1920x1080\n\n"
            + split_table([best], ["triangles", "size", "backend", "shading"]) + "\n\n")
    text += (f"- warm frame {ms(best['render_s'])} ms; first frame in a fresh process (the "
             f"render stage of a CLI run, `--stats` total) {ms(first)} ms; pyrender warm "
             f"frame {ms(pyr)} ms")
    if pyr:
        text += (f"; pyrender / ours: warm {pyr / best['render_s']:.2f}x, first frame "
                 f"{pyr / first:.2f}x (target 1.5x)")
    return text + "\n"


THREAD_SCRIPT = r"""
import json, statistics, sys, time
sys.path.insert(0, sys.argv[1])
import run as bench_run
import vrender; getattr(vrender, "tune_process", lambda: None)()
from vrender.renderer.pipeline import RenderOptions, render
import numba
scene = bench_run.our_scene(bench_run.scenes.load("mesh", int(sys.argv[2])))
opts = RenderOptions(view=bench_run.ortho_view(1920, 1080, "window"), size=(1920, 1080),
                     hsr="zbuffer", frame="window", shading="flat", edges=False)
render(scene, opts)
times, stages = [], {}
for _ in range(int(sys.argv[3])):
    t = time.perf_counter(); r = render(scene, opts); times.append(time.perf_counter() - t)
    for k, v in r.stats["seconds"].items():
        stages.setdefault(k, []).append(v)
print(json.dumps({"threads": numba.get_num_threads(), "times_s": times,
                  "stages_s": {k: statistics.median(v) for k, v in stages.items()}}))
"""


def threads_table(a, res):
    runs = {1: [], 2: []}
    for _ in range(a.thread_rounds):
        for k in (1, 2):
            env = dict(os.environ, NUMBA_NUM_THREADS=str(k))
            p = subprocess.run([sys.executable, "-c", THREAD_SCRIPT, HERE, str(a.pixels_n),
                                str(a.repeats)], capture_output=True, text=True, env=env,
                               check=True)
            runs[k].append(json.loads(p.stdout.strip().splitlines()[-1]))
            log(f"threads {k}: {statistics.median(runs[k][-1]['times_s']) * 1e3:.1f} ms")
    med = {k: statistics.median([statistics.median(r["times_s"]) for r in v])
           for k, v in runs.items()}
    res["threads"] = {"runs": runs, "median_s": med}
    stage_names = [s for s in STAGES if s in runs[1][0]["stages_s"]]
    lines = ["| threads | frame ms | " + " | ".join(f"{s} ms" for s in stage_names) + " |",
             "|" + "---|" * (len(stage_names) + 2)]
    for k in (1, 2):
        st = {s: statistics.median([r["stages_s"][s] for r in runs[k]]) for s in stage_names}
        lines.append(f"| {k} | {ms(med[k])} | " + " | ".join(ms(st[s]) for s in stage_names)
                     + " |")
    return ("### One thread against two (1M mesh, 1920x1080, flat; fresh processes, "
            f"{a.thread_rounds} interleaved rounds)\n\n" + "\n".join(lines)
            + f"\n\nSpeed-up from 1 to 2 threads: {med[1] / med[2]:.2f}x\n")


MEMORY_SCRIPT = r"""
import json, resource, sys
def peak_kib():
    # VmHWM belongs to this address space, made new by exec; ru_maxrss is carried over from
    # the process that forked this one (the benchmark, which may hold a 5M mesh by now)
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
sys.path.insert(0, sys.argv[1])
import run as bench_run
import vrender; getattr(vrender, "tune_process", lambda: None)()
from vrender.renderer.pipeline import RenderOptions, render
scene = bench_run.our_scene(bench_run.scenes.load("mesh", int(sys.argv[2])))
before = peak_kib()
w = h = int(sys.argv[3])
more = {"edges": False} if sys.argv[5] == "none" else {}
opts = RenderOptions(view=bench_run.ortho_view(w, h, "window"), size=(w, h), hsr="zbuffer",
                     frame="window", shading=sys.argv[4], **more)
render(scene, opts)
print(json.dumps({"before_mib": before / 1024, "peak_mib": peak_kib() / 1024}))
"""


def memory_table(a, res):
    rows = []
    # flat shading draws outlines by default; its row without them isolates their cost
    for shading, lines in [(s, "default") for s in SHADINGS] + [("flat", "none")]:
        p = subprocess.run([sys.executable, "-c", MEMORY_SCRIPT, HERE, str(a.pixels_n),
                            str(a.memory_size), shading, lines], capture_output=True,
                           text=True, check=True)
        r = json.loads(p.stdout.strip().splitlines()[-1])
        r["shading"] = shading + (", no outlines" if lines == "none" else "")
        rows.append(r)
        log(f"memory {shading}: {r['peak_mib']:.0f} MiB")
    res["memory"] = rows
    lines = ["| shading | peak MiB | before the render MiB |", "|---|---|---|"]
    lines += [f"| {r['shading']} | {r['peak_mib']:.0f} | {r['before_mib']:.0f} |" for r in rows]
    return (f"### Peak memory, 1M mesh at {a.memory_size}x{a.memory_size} (fresh process, "
            "VmHWM; default outlines)\n\n" + "\n".join(lines) + "\n")


BEFORE_SCRIPT = r"""
import json, statistics, sys, time
sys.path.insert(0, sys.argv[1])
import run as bench_run
import vrender; getattr(vrender, "tune_process", lambda: None)()
from vrender.renderer.pipeline import RenderOptions, render
scene = bench_run.our_scene(bench_run.scenes.load("mesh", int(sys.argv[2])))
more = {} if sys.argv[4] == "outlines" else {"edges": False}
opts = RenderOptions(view=bench_run.ortho_view(1920, 1080, "window"), size=(1920, 1080),
                     hsr="zbuffer", frame="window", shading="flat", **more)
render(scene, opts)
times = []
for _ in range(int(sys.argv[3])):
    t = time.perf_counter(); render(scene, opts); times.append(time.perf_counter() - t)
print(json.dumps({"render_s": statistics.median(times), "times_s": times}))
"""


def _before(a, n_target, outlines):
    """The same frame from another checkout's interpreter (``--before``), this run."""
    if not os.path.exists(a.before):
        return None
    p = subprocess.run([a.before, "-c", BEFORE_SCRIPT, HERE, str(n_target), str(a.repeats),
                        "outlines" if outlines else "none"], capture_output=True, text=True,
                       cwd="/")
    if p.returncode != 0:
        return None
    return json.loads(p.stdout.strip().splitlines()[-1])["render_s"]


def peers_table(a, res):
    """Target 3: our flat frame at 1920x1080 against pyrender/llvmpipe and the naive
    one-thread numba z-buffer, and against the frame before this work (``--before``)."""
    have_peers = os.path.exists(bench_run.PEERS_PY)
    rows = []
    for n_target in a.n:
        scene = mesh_scene(n_target)
        row = {"n": scene.n_triangles()}
        for rnd in range(a.peer_rounds):  # interleaved: ours, before, peers, ours, ...
            for outlines in (False, True):
                key = "outlines" if outlines else "ours"
                more = {} if outlines else {"edges": False}
                r, _ = bench_run.time_ours(scene, 1920, 1080, a.repeats, "window", 0.5,
                                           shading="flat", **more)
                row[key] = min(row.get(key, 1e9), r["render_s"])
                if a.before:
                    b = _before(a, n_target, outlines)
                    if b:
                        row["before_" + key] = min(row.get("before_" + key, 1e9), b)
            if have_peers:
                for peer in ("pyrender", "numba"):
                    p = bench_run.run_peer(peer, n_target, 1920, 1080, 20.0)
                    if p.get("status") == "ok":
                        row[peer] = min(row.get(peer, 1e9), p["render_s"])
        log("peers: " + ", ".join(f"{k} {v:.4f}" if isinstance(v, float) else f"{k} {v}"
                                  for k, v in row.items()))
        rows.append(row)
        del scene
    res["peers"] = rows

    def x(num, den):
        return f"{num / den:.2f}x" if num and den else "-"

    head = ["triangles", "ours ms", "before ms", "before/ours", "pyrender ms", "pyrender/ours",
            "naive ms", "naive/ours", "ours + outlines ms", "before + outlines ms",
            "pyrender/(ours + outlines)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        g = r.get
        lines.append("| " + " | ".join([
            f"{r['n']:,}", ms(g("ours")), ms(g("before_ours")), x(g("before_ours"), g("ours")),
            ms(g("pyrender")), x(g("pyrender"), g("ours")), ms(g("numba")),
            x(g("numba"), g("ours")), ms(g("outlines")), ms(g("before_outlines")),
            x(g("pyrender"), g("outlines"))]) + " |")
    by = {r["n"] // 100000: r for r in rows}
    text = ("### Against the peers (torus knot, 1920x1080, flat; fastest of "
            f"{a.peer_rounds} interleaved rounds, each a median of warm frames)\n\n"
            + "\n".join(lines) + "\n")
    if 50 in by and 9 in by:
        per = (by[50]["ours"] / by[50]["n"]) / (by[9]["ours"] / by[9]["n"])
        text += f"\n5M / 1M cost per triangle: {per:.2f}x (target at most 2x)\n"
    return text


TABLES = {"peers": peers_table, "triangles": triangles_table, "pixels": pixels_table,
          "objectspace": objectspace_table, "soup": soup_table, "threads": threads_table,
          "memory": memory_table}


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer sizes and re-renders")
    ap.add_argument("--tables", default=",".join(TABLES), help="comma list of " + ", ".join(TABLES))
    ap.add_argument("--repeats", type=int, default=None, help="warm re-renders per case")
    ap.add_argument("--objectspace-max", type=int, default=100000,
                    help="largest mesh for depth-sort and BSP (BSP's build grows faster than "
                         "n: about 2 s at 100k triangles)")
    ap.add_argument("--thread-rounds", type=int, default=3)
    ap.add_argument("--peer-rounds", type=int, default=2)
    ap.add_argument("--before", default=None,
                    help="interpreter of another checkout (e.g. ../main/.venv/bin/python) whose "
                         "flat frame the peers table measures in the same run")
    ap.add_argument("--n", dest="n_list", default=None, help="comma list of mesh sizes (triangle targets)")
    a = ap.parse_args()
    a.n = [1000, 10000, 100000, 1000000, 5000000]
    a.sizes = [(256, 256), (512, 512), (1920, 1080), (4096, 4096)]
    a.pixels_n, a.soup_n, a.memory_size = 1000000, 1000000, 4096
    a.repeats = a.repeats or (3 if a.quick else 7)
    if a.quick:
        a.n = [1000, 100000, 1000000]
        a.thread_rounds = min(a.thread_rounds, 2)
    if a.n_list:
        a.n = [int(x) for x in a.n_list.split(",")]
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    res = {"timestamp": stamp, "machine": bench_run.machine_info(), "repeats": a.repeats}
    text = ""
    for name in a.tables.split(","):
        text += TABLES[name](a, res) + "\n"
    res["machine"]["loadavg_end"] = [round(x, 2) for x in os.getloadavg()]
    os.makedirs(bench_run.RESULTS, exist_ok=True)
    out = os.path.join(bench_run.RESULTS, f"scaling-{stamp}.json")
    with open(out, "w") as fh:
        json.dump(res, fh, indent=1, default=float)
    with open(os.path.splitext(out)[0] + ".md", "w") as fh:
        fh.write(text)
    log(f"wrote {out}")
    print(text)


if __name__ == "__main__":
    import vrender

    vrender.tune_process()  # as the render command does
    main()

#!/usr/bin/env python
"""Benchmark of the z-buffer path next to peer renderers, all measured in the same run.

    python bench/run.py            # full run (about 5 minutes on 2 cores)
    python bench/run.py --quick    # 10k and 1M triangles at 1920x1080 only, fewer cold runs

What it measures (see bench/README.md for what each figure means):

1. Our z-buffer render of the closed torus-knot mesh of ../shared/bench/scenes.py (10k, 100k
   and 1M triangles, same seed, so every renderer gets the same arrays) at 512x512 and
   1920x1080, orthographic view from (1,1,1) with up +z, the peers' ``ortho`` camera: scene
   built once (load excluded), one warm-up render, then the median of N re-renders in this
   process, with the per-stage split the renderer reports in ``result.stats``.
2. In the same run, by subprocess from the peers venv (bench/setup-peers.sh):
   pyrender on Mesa llvmpipe and the naive one-thread numba z-buffer of
   ../shared/bench/peers.py, same mesh, size and camera; their JSON lines are parsed.
3. Image agreement between our picture and the naive numba peer's picture (silhouette IoU,
   fraction of pixels where the same face is seen), so that the timings compare like with like.
4. Whole-process ("cold") times of the ``render`` command (fresh process, numba's on-disk
   cache warm): ``render house -o out.png`` and ``render MESH.ply -o out.png`` (10k at
   512x512, 1M at 1920x1080) next to ``python -c "import numpy, numba, trimesh, PIL"`` and
   the pyrender and VTK ``--cold`` scripts of ../shared/bench/peers.py (import, load, one
   render, PNG), interleaved, median of 5 after 1 warm-up; ``--before-render`` adds another
   checkout's ``render`` to the same rounds.

Prints markdown tables and writes bench/results/<timestamp>.json (and .md).
"""
import argparse
import datetime
import importlib.util
import json
import os
import platform
import resource
import shlex
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
PROJECT_VENV = os.path.join(ROOT, ".venv")
PROJECT_PY = os.path.join(PROJECT_VENV, "bin", "python")
RENDER_CMD = os.path.join(PROJECT_VENV, "bin", "render")
SHARED_BENCH = os.path.abspath(os.environ.get("SHARED_BENCH", os.path.join(ROOT, "..", "shared", "bench")))
PEERS_VENV = os.path.abspath(os.environ.get("PEERS_VENV", os.path.join(HERE, ".peers-venv")))
PEERS_PY = os.path.join(PEERS_VENV, "bin", "python")
RESULTS = os.path.join(HERE, "results")
CACHE = os.path.join(RESULTS, "cache")

# Targets the figures are reported against.
TARGET_PYRENDER_RATIO = 3.0      # pyrender warm frame / ours, 1M triangles, 1920x1080: at least
TARGET_COLD_HOUSE_RATIO = 1.3    # render house / import baseline, whole process: at most
# issue 13, whole process: ours / theirs at most
TARGET_COLD = {("1M", "pyrender"): 0.55, ("1M", "vtk"): 0.8, ("10k", "import baseline"): 1.3,
               ("10k", "pyrender"): 0.7}
#: the meshes and sizes of the whole-process rows
COLD_CASES = {10000: (512, 512), 1000000: (1920, 1080)}

# The renderer must be importable: run with the project venv's interpreter if we are not.
try:
    import numpy as np
    from vrender.renderer.pipeline import RenderOptions, render
    from vrender.renderer.model.scene import make_scene
    from vrender.renderer.stages.view import ViewModel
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


# The peers' scene generator, used as it is so that every renderer gets the same arrays.
# Its .npz cache goes where the peer subprocesses look too (PEER_BENCH_CACHE).
os.makedirs(CACHE, exist_ok=True)
os.environ.setdefault("PEER_BENCH_CACHE", CACHE)
scenes = load_module("peer_scenes", os.path.join(SHARED_BENCH, "scenes.py"))


def log(*parts):
    print(*parts, file=sys.stderr, flush=True)


def median(xs):
    return statistics.median(xs) if xs else None


# ------------------------------------------------------------------ our renderer, in-process
def our_scene(mesh):
    """The peers' (V, 3) float32 vertices and (F, 3) int32 triangles as one of our scenes."""
    faces = mesh["faces"]
    start = np.arange(0, 3 * len(faces) + 1, 3, dtype=np.int64)
    return make_scene("mesh", mesh["verts"], start, faces.reshape(-1), closed=True)


def ortho_view(width, height, frame):
    """Parallel projection along (1,1,1), up +z: the peers' ``ortho`` camera.

    With frame='window' the window is the peers' (half-height 1.1, the image's aspect), so
    that both pictures cover the same pixels; with frame='fit' our default framing is used.
    """
    if frame == "window":
        h = scenes.ORTHO_HALF
        a = width / height
        window = (-h * a, -h, h * a, h)
    else:
        window = (-1.0, -1.0, 1.0, 1.0)
    return ViewModel(name="ortho", vrp=(0, 0, 0), vpn=(1, 1, 1), vuv=(0, 0, 1), prp=(0, 0, 1),
                     projection="parallel", window=window)


def time_ours(scene, width, height, repeats, frame, min_time=1.0, max_repeats=50,
              shading="auto", **more):
    """Warm median of at least `repeats` re-renders, after one warm-up render (JIT cache load).

    Fast renders are repeated until `min_time` seconds have been spent (at most
    `max_repeats`), so that one noisy moment on a shared machine does not move the median.
    """
    opts = RenderOptions(view=ortho_view(width, height, frame), size=(width, height),
                         hsr="zbuffer", frame=frame, shading=shading, **more)
    t = time.perf_counter()
    result = render(scene, opts)
    first = time.perf_counter() - t
    times, stages = [], {}
    t_start = time.perf_counter()
    while len(times) < repeats or (time.perf_counter() - t_start < min_time
                                   and len(times) < max_repeats):
        t = time.perf_counter()
        result = render(scene, opts)
        times.append(time.perf_counter() - t)
        for k, v in result.stats.get("seconds", {}).items():
            stages.setdefault(k, []).append(v)
    t_render = median(times)
    n = scene.n_triangles()
    stats = {k: v for k, v in result.stats.items() if k != "seconds"}
    row = {"renderer": "ours", "n": n, "res": f"{width}x{height}", "frame": frame,
           "first_s": first, "render_s": t_render, "render_min_s": min(times),
           "render_max_s": max(times), "repeats": len(times), "times_s": times,
           "loadavg_1min": round(os.getloadavg()[0], 2),
           "tri_per_s": n / t_render, "mpix_per_s": width * height / t_render / 1e6,
           "stages_s": {k: median(v) for k, v in stages.items()},
           "coverage": float((result.face_id >= 0).mean()), "stats": stats}
    return row, result


# ------------------------------------------------------------------ peers, by subprocess
def peers_env():
    env = dict(os.environ)
    env["PEER_BENCH_CACHE"] = CACHE
    env["PYOPENGL_PLATFORM"] = "osmesa"
    # the naive numba peer keeps its JIT on disk, in our cache folder (shared/ is read-only)
    env["PEER_NUMBA_CACHE"] = "1"
    env["NUMBA_CACHE_DIR"] = os.path.join(CACHE, "numba-peer")
    env.pop("BENCH_REEXEC", None)
    return env


def run_peer(peer, n_target, width, height, budget, save_png=None, timeout=600,
             shading="flat", scene="mesh"):
    cmd = [PEERS_PY, os.path.join(SHARED_BENCH, "peers.py"), "--peer", peer, "--scene", scene,
           "--n", str(n_target), "--res", f"{width}x{height}", "--camera", "ortho",
           "--shading", shading, "--budget", str(budget)]
    if save_png:
        cmd += ["--save-png", save_png]
    t = time.perf_counter()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=peers_env())
    except subprocess.TimeoutExpired:
        return {"renderer": peer, "status": f"timeout after {timeout} s", "cmd": cmd}
    wall = time.perf_counter() - t
    rows = [json.loads(line) for line in p.stdout.splitlines() if line.startswith("{")]
    if p.returncode != 0 or not rows:
        err = (p.stderr.strip().splitlines() or ["no output"])[-1]
        return {"renderer": peer, "status": f"exit {p.returncode}: {err}", "cmd": cmd}
    row = rows[-1]
    row.update({"renderer": peer, "status": "ok", "process_wall_s": wall,
                "cmd": " ".join(cmd[1:])})
    return row


def peer_cold_cmd(peer, n_target, width, height, png):
    """A peer's whole-process script (import, load, set up, one render, PNG, exit) as an argv
    for bench/spawn_timer.py: its environment is given through env(1)."""
    env = peers_env()
    keep = ["PEER_BENCH_CACHE", "PYOPENGL_PLATFORM", "PEER_NUMBA_CACHE", "NUMBA_CACHE_DIR"]
    return (["/usr/bin/env"] + [f"{k}={env[k]}" for k in keep] +
            [PEERS_PY, os.path.join(SHARED_BENCH, "peers.py"), "--peer", peer, "--scene", "mesh",
             "--n", str(n_target), "--res", f"{width}x{height}", "--camera", "ortho",
             "--shading", "flat", "--cold", "--save-png", png])


# ------------------------------------------------------------------ image agreement
_naive = None


def naive_face_ids(mesh, width, height):
    """Which face the naive numba peer shows at each pixel (-1: background).

    Runs the peer's own kernel (../shared/bench/numba_kernels.py) on the same screen
    coordinates, with each face's index written into its colour bytes.
    """
    global _naive
    if _naive is None:
        _naive = load_module("peer_numba_kernels", os.path.join(SHARED_BENCH, "numba_kernels.py"))
    cam = scenes.camera("ortho", width, height)
    s = scenes.to_screen(mesh["verts"], cam, width, height)
    ids = np.arange(len(mesh["faces"]), dtype=np.int64)
    code = np.stack([ids & 255, (ids >> 8) & 255, (ids >> 16) & 255], axis=1)
    fcol = ((code + 0.5) / 255.0).astype(np.float32)
    zbuf = np.full((height, width), np.inf, np.float32)
    cbuf = np.full((height, width, 3), 255, np.uint8)
    _naive.raster(s, mesh["faces"], fcol, np.zeros((1, 3), np.float32), zbuf, cbuf, True, False)
    c = cbuf.astype(np.int64)
    face = c[..., 0] | (c[..., 1] << 8) | (c[..., 2] << 16)
    return np.where(np.isinf(zbuf), -1, face)


def naive_colours(mesh, face):
    """The naive peer's flat colours (peers.py: base colour x (0.25 + 0.75 max(0, N.L)))."""
    fn = scenes.face_normals(mesh["verts"], mesh["faces"])
    light = scenes.view_dir(scenes.camera("ortho", 2, 2)).astype(np.float32)
    lam = 0.25 + 0.75 * np.maximum(fn @ light, 0.0)
    rgb = np.asarray(scenes.MESH_RGB, np.float32)[None, :] * lam[:, None]
    rgb8 = (np.clip(rgb.astype(np.float32).astype(np.float64), 0.0, 1.0) * 255.0).astype(np.uint8)
    img = np.full(face.shape + (3,), 255, np.uint8)
    hit = face >= 0
    img[hit] = rgb8[face[hit]]
    return img


def agreement(result, mesh, peer_png, width, height):
    from PIL import Image

    ours = result.face_id
    peer_img = np.asarray(Image.open(peer_png).convert("RGB"))
    peer_mask = (peer_img != 255).any(axis=2)
    ours_mask = ours >= 0
    inter = int((ours_mask & peer_mask).sum())
    union = int((ours_mask | peer_mask).sum())
    naive = naive_face_ids(mesh, width, height)
    # the face ids are those of the peer's picture: its colours rebuilt from them match it
    rebuilt = float((naive_colours(mesh, naive) == peer_img).all(axis=2).mean())
    both = ours_mask & (naive >= 0)
    same = int((both & (ours == naive)).sum())
    return {"n": len(mesh["faces"]), "res": f"{width}x{height}",
            "silhouette_iou": inter / union if union else 1.0,
            "pixels_ours": int(ours_mask.sum()), "pixels_peer": int(peer_mask.sum()),
            "same_face_of_common": same / int(both.sum()) if both.any() else None,
            "same_face_of_union": same / union if union else None,
            "peer_png_rebuilt_from_face_ids": rebuilt}


# ------------------------------------------------------------------ whole-process runs
def write_ply(mesh, path):
    """Binary little-endian PLY of the mesh (float32 vertices, int32 triangles)."""
    v = np.ascontiguousarray(mesh["verts"], dtype="<f4")
    f = mesh["faces"]
    rec = np.empty(len(f), dtype=[("k", "u1"), ("v", "<i4", (3,))])
    rec["k"] = 3
    rec["v"] = f
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(v)}\n"
              "property float x\nproperty float y\nproperty float z\n"
              f"element face {len(f)}\nproperty list uchar int vertex_indices\nend_header\n")
    tmp = path + ".tmp"
    with open(tmp, "wb") as fh:
        fh.write(header.encode("ascii"))
        fh.write(v.tobytes())
        fh.write(rec.tobytes())
    os.replace(tmp, path)


def write_obj(mesh, path):
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        np.savetxt(fh, mesh["verts"], fmt="v %.7g %.7g %.7g")
        np.savetxt(fh, mesh["faces"] + 1, fmt="f %d %d %d")
    os.replace(tmp, path)


def mesh_file(mesh, n_target, fmt):
    path = os.path.join(CACHE, f"mesh-{n_target}-{scenes.SEED}.{fmt}")
    if not os.path.exists(path):
        (write_ply if fmt == "ply" else write_obj)(mesh, path)
    return path


def cold_runs(commands, runs, workdir):
    """One warm-up of each command, then `runs` rounds, each command once per round.

    The processes are started by bench/spawn_timer.py, a small launcher, so that their peak
    memory is not inflated by the size of this process.
    """
    plan_path = os.path.join(workdir, "cold-plan.json")
    with open(plan_path, "w") as fh:
        json.dump({"cwd": workdir, "runs": runs, "commands": commands}, fh)
    p = subprocess.run([sys.executable, "-I", "-S", os.path.join(HERE, "spawn_timer.py"), plan_path],
                       stdout=subprocess.PIPE, text=True, check=True)
    raw = json.loads(p.stdout)
    out = {}
    for name, cmd in commands:
        c = {"cmd": shlex.join(cmd), **raw[name]}
        w = c["warmup"]
        if w["rc"] != 0:
            c["status"] = f"exit {w['rc']}: {w['stderr_tail']}"
            log(f"  cold: {name}: {c['status']}")
        else:
            rs = c["runs"]
            c.update({"status": "ok" if all(r["rc"] == 0 for r in rs) else "failed",
                      "wall_s": median([r["wall_s"] for r in rs]),
                      "wall_min_s": min(r["wall_s"] for r in rs),
                      "wall_max_s": max(r["wall_s"] for r in rs),
                      "cpu_s": median([r["cpu_s"] for r in rs]),
                      "peak_mib": max(r["peak_mib"] for r in rs)})
        out[name] = c
    return out


def render_cli_ok():
    if not os.path.exists(RENDER_CMD):
        return False, f"{RENDER_CMD} not found"
    p = subprocess.run([RENDER_CMD, "--help"], capture_output=True, text=True)
    if p.returncode != 0:
        return False, "render --help failed: " + ((p.stderr.strip().splitlines() or ["?"])[-1])
    return True, ""



# ------------------------------------------------------------------ noise on a shared machine
class Contention:
    """CPU time used by other processes (and lost to the hypervisor) while it is alive.

    others() is that time as a fraction of the machine's capacity over the window: 0 on an
    otherwise idle machine, 0.5 when another process kept one of two cores busy.
    """

    def __init__(self):
        self.busy0, self.own0, self.t0 = self._busy(), self._own(), time.monotonic()

    @staticmethod
    def _busy():
        try:
            with open("/proc/stat") as fh:
                v = [int(x) for x in fh.readline().split()[1:9]]
        except OSError:
            return None
        # user nice system idle iowait irq softirq steal: all but idle and iowait
        return (sum(v) - v[3] - v[4]) / os.sysconf("SC_CLK_TCK")

    @staticmethod
    def _own():
        t = os.times()
        return t.user + t.system + t.children_user + t.children_system

    def others(self):
        busy = self._busy()
        wall = time.monotonic() - self.t0
        if busy is None or self.busy0 is None or wall <= 0:
            return None
        used = (busy - self.busy0) - (self._own() - self.own0)
        return round(max(0.0, used) / (wall * os.cpu_count()), 3)


def wait_for_quiet(max_wait, threshold=0.10, sample=1.0):
    """Wait (at most max_wait s) for a `sample`-second window in which other processes use
    less than `threshold` of the machine. Returns (seconds waited, last sample)."""
    t0 = time.monotonic()
    last = None
    while True:
        meter = Contention()
        time.sleep(sample)
        last = meter.others()
        waited = time.monotonic() - t0
        if last is None or last < threshold or waited >= max_wait:
            return round(waited, 1), last


def best_of_rounds(cases):
    """One case from several rounds: each renderer's fastest round (noise only adds time)."""
    best = dict(cases[0])
    for key in ("ours", "pyrender", "numba"):
        rows = [c[key] for c in cases if key in c]
        ok = [r for r in rows if r.get("status", "ok") == "ok" and r.get("render_s")]
        if ok:
            pick = dict(min(ok, key=lambda r: r["render_s"]))
            pick["round_medians_s"] = [r.get("render_s") for r in rows]
            pick["round_others_cpu"] = [r.get("others_cpu") for r in rows]
            best[key] = pick
    return best


# ------------------------------------------------------------------ report
def fs(x):
    """Seconds with 3 significant digits."""
    if x is None:
        return "-"
    return f"{x:.3g}" if x < 100 else f"{x:.0f}"


def fr(x):
    """A rate with a k/M/G suffix."""
    if x is None:
        return "-"
    for div, suf in ((1e9, "G"), (1e6, "M"), (1e3, "k")):
        if x >= div:
            return f"{x / div:.3g}{suf}"
    return f"{x:.3g}"


def fx(x):
    return "-" if x is None else f"{x:.2f}x"


NOISY = 0.15


def fpct(x):
    return "-" if x is None else f"{100 * x:.0f} %"


def max_others(*rows):
    xs = [r.get("others_cpu") for r in rows if r.get("others_cpu") is not None]
    return max(xs) if xs else None


def table(head, rows):
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def report(res):
    out = []
    m = res["machine"]
    out.append(f"# Benchmark {res['timestamp']}\n")
    out.append(f"{m['cpus']} CPUs, load average {m['loadavg_start']} at start and "
               f"{m['loadavg_end']} at end; Python {m['python']}, numba {m['numba']} "
               f"({m['numba_threads']} threads); git {m['git']}. Mode: {res['mode']}, "
               f"frame={res['frame']}, our re-renders: at least {res['repeats']} "
               f"and {res['min_time']} s; {res['rounds']} round(s), each renderer's fastest kept.\n")

    out.append("## Warm render, closed mesh, ortho view from (1,1,1), flat shading\n")
    out.append("Median seconds of warm re-renders (ours: in-process, scene built once; peers: "
               "their `render_s`). Ratios > 1 mean ours is faster.\n")
    rows = []
    for case in res["cases"]:
        o, p, nb = case["ours"], case.get("pyrender", {}), case.get("numba", {})
        ok = lambda r: r.get("status", "ok") == "ok" and r.get("render_s")  # noqa: E731
        rp = p["render_s"] if ok(p) else None
        rn = nb["render_s"] if ok(nb) else None
        rows.append([f"{o['n']:,}", o["res"],
                     fs(o["render_s"]), fr(o["tri_per_s"]), f"{o['mpix_per_s']:.3g}",
                     fs(rp), fr(p.get("tri_per_s")) if rp else "-",
                     f"{p['mpix_per_s']:.3g}" if rp else "-",
                     fs(rn), fr(nb.get("tri_per_s")) if rn else "-",
                     f"{nb['mpix_per_s']:.3g}" if rn else "-",
                     fx(rp / o["render_s"]) if rp else "-",
                     fx(rn / o["render_s"]) if rn else "-",
                     fpct(max_others(o, p, nb))])
    out.append(table(["triangles", "size", "ours s", "ours tri/s", "ours Mpix/s",
                      "pyrender s", "pyrender tri/s", "pyrender Mpix/s",
                      "naive numba s", "naive tri/s", "naive Mpix/s",
                      "pyrender/ours", "naive/ours", "others' CPU"], rows))
    out.append("\nothers' CPU: the largest share of the machine that other processes used while "
               "one of the three figures of the row was measured (0 % on an idle machine, 50 % "
               "when another process kept one of the two cores busy).")
    noisy = [c for c in res["cases"] if (max_others(c["ours"], c.get("pyrender", {}),
                                                     c.get("numba", {})) or 0) > NOISY]
    if noisy:
        out.append(f"**{len(noisy)} of {len(res['cases'])} rows were measured while other processes "
                   f"used more than {NOISY:.0%} of the machine: treat them with care, or run again.**")
    for case in res["cases"]:
        for peer in ("pyrender", "numba"):
            r = case.get(peer, {})
            if r.get("status", "ok") != "ok":
                out.append(f"\n{peer} at {case['ours']['n']:,} {case['ours']['res']}: {r['status']}")

    out.append("\n## Where our render time goes (median seconds per stage)\n")
    stage_names = []
    for case in res["cases"]:
        for k in case["ours"]["stages_s"]:
            if k != "total" and k not in stage_names:
                stage_names.append(k)
    rows = []
    for case in res["cases"]:
        o = case["ours"]
        st = o["stages_s"]
        other = o["render_s"] - st.get("total", sum(st.get(k, 0) for k in stage_names))
        rows.append([f"{o['n']:,}", o["res"]] + [fs(st.get(k)) for k in stage_names]
                    + [fs(other), fs(o["render_s"]), fs(o["first_s"]),
                       f"{o['stats'].get('triangles_raster', 0):,}"])
    out.append(table(["triangles", "size"] + stage_names
                     + ["outside stages", "render s", "first render s", "triangles rastered"],
                     rows))

    out.append("\n## Image agreement with the naive numba peer\n")
    out.append("Silhouette IoU of covered pixels; same face = pixels where both show the same "
               "triangle, of those both cover; the last column checks that the peer's face ids "
               "(re-run of its kernel with face ids for colours) rebuild its PNG exactly.\n")
    rows = []
    for case in res["cases"]:
        a = case.get("agreement")
        if not a:
            continue
        if "error" in a:
            rows.append([f"{a['n']:,}", a["res"], a["error"], "", "", "", ""])
            continue
        rows.append([f"{a['n']:,}", a["res"], f"{a['silhouette_iou']:.5f}",
                     f"{100 * a['same_face_of_common']:.3f} %",
                     f"{a['pixels_ours']:,}", f"{a['pixels_peer']:,}",
                     f"{100 * a['peer_png_rebuilt_from_face_ids']:.3f} %"])
    out.append(table(["triangles", "size", "silhouette IoU", "same face", "pixels ours",
                      "pixels peer", "peer PNG rebuilt"], rows))

    cold = res.get("cold")
    if cold:
        out.append("\n## Whole process (fresh process, numba cache warm)\n")
        out.append(f"Median of {res['cold_runs']} runs after 1 warm-up, commands interleaved "
                   "round by round; cpu = user + system; ratio = wall / import baseline. "
                   f"Other processes used {fpct(res.get('cold_others_cpu'))} of the machine "
                   "meanwhile.\n")
        base = cold.get("import baseline", {}).get("wall_s")
        rows = []
        for name, c in cold.items():
            if c.get("status") != "ok":
                rows.append([name, c.get("status", "?"), "", "", "", f"`{c['cmd']}`"])
                continue
            rows.append([name, f"{c['wall_s']:.3f} ({c['wall_min_s']:.3f}-{c['wall_max_s']:.3f})",
                         f"{c['cpu_s']:.3f}", f"{c['peak_mib']:.0f}",
                         fx(c["wall_s"] / base) if base else "-", f"`{c['cmd']}`"])
        out.append(table(["what", "wall s median (min-max)", "cpu s", "peak MiB",
                          "ratio", "command"], rows))
    elif res.get("cold_note"):
        out.append(f"\n## Whole process\n\n{res['cold_note']}")

    out.append("\n## Targets\n")
    for t in res["targets"]:
        out.append(f"- {t}")
    return "\n".join(out) + "\n"


# ------------------------------------------------------------------ shading (issue 9)
TARGET_GOURAUD_RATIO = 4.0   # pyrender smooth frame / our Gouraud frame, 1M 1920x1080: at least
TARGET_PHONG_RATIO = 2.0     # pyrender smooth frame / our Phong frame: at least

BEFORE_SCRIPT = r"""
import json, os, statistics, sys, time
sys.path.insert(0, os.path.dirname(sys.argv[1]))
import importlib.util
spec = importlib.util.spec_from_file_location("run", sys.argv[1])
import numpy as np
import vrender; getattr(vrender, "tune_process", lambda: None)()
from vrender.renderer.pipeline import RenderOptions, render
from vrender.renderer.model.scene import make_scene
from vrender.renderer.stages.view import ViewModel
d = np.load(sys.argv[2])
faces = d["faces"]
scene = make_scene("mesh", d["verts"], np.arange(0, 3 * len(faces) + 1, 3), faces.reshape(-1),
                   closed=True)
w, h, half = int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5])
a = w / h
vm = ViewModel(name="ortho", vrp=(0, 0, 0), vpn=(1, 1, 1), vuv=(0, 0, 1), prp=(0, 0, 1),
               projection="parallel", window=(-half * a, -half, half * a, half))
opts = RenderOptions(view=vm, size=(w, h), hsr="zbuffer", frame="window")
render(scene, opts)
times = []
t0 = time.perf_counter()
while len(times) < 7 or (time.perf_counter() - t0 < 1.0 and len(times) < 50):
    t = time.perf_counter(); render(scene, opts); times.append(time.perf_counter() - t)
print(json.dumps({"render_s": statistics.median(times), "render_min_s": min(times),
                  "repeats": len(times)}))
"""


def time_before(python, mesh, n_target, width, height):
    """The flat frame of another checkout of the renderer (its own interpreter), same mesh
    and camera: the 'before' of a change, measured in the same run."""
    path = os.path.join(CACHE, f"mesh-{n_target}-{scenes.SEED}.npz")
    if not os.path.exists(path):
        np.savez(path, verts=mesh["verts"], faces=mesh["faces"])
    p = subprocess.run([python, "-c", BEFORE_SCRIPT, os.path.abspath(__file__), path,
                        str(width), str(height), str(scenes.ORTHO_HALF)],
                       capture_output=True, text=True, timeout=900, cwd="/")
    if p.returncode != 0:
        return {"status": f"exit {p.returncode}: {(p.stderr.strip().splitlines() or ['?'])[-1]}"}
    row = json.loads(p.stdout.strip().splitlines()[-1])
    row["status"] = "ok"
    return row


def shading_cases(meshes, ours_scenes, sizes, repeats, a, have_peers):
    """Our flat, Gouraud and Phong frames next to pyrender's flat and smooth frames (and the
    flat frame before this work, with --before), every case in the same run."""
    out = []
    for rnd in range(a.rounds):
        for n_target, mesh in meshes.items():
            scene = ours_scenes[n_target]
            for (w, h) in sizes:
                if a.quiet_wait > 0:
                    wait_for_quiet(a.quiet_wait)
                case = {"n": len(mesh["faces"]), "res": f"{w}x{h}", "round": rnd}
                # flat without outlines is the frame of before this work; with them, the
                # default of flat shading now
                for sh, more in (("flat", {"edges": False}), ("flat_edges", {}),
                                 ("gouraud", {}), ("phong", {})):
                    meter = Contention()
                    row, _ = time_ours(scene, w, h, repeats, a.frame, a.min_time,
                                       shading=sh.split("_")[0], **more)
                    row["others_cpu"] = meter.others()
                    case[sh] = row
                if have_peers:
                    for sh in ("flat", "smooth"):
                        meter = Contention()
                        case[f"pyrender_{sh}"] = run_peer("pyrender", n_target, w, h, a.budget,
                                                          shading=sh)
                        case[f"pyrender_{sh}"]["others_cpu"] = meter.others()
                if a.before:
                    meter = Contention()
                    case["before_flat"] = time_before(a.before, mesh, n_target, w, h)
                    case["before_flat"]["others_cpu"] = meter.others()
                log(f"shading round {rnd + 1}: {case['n']:>9,} {w}x{h}: " + ", ".join(
                    f"{k} {case[k]['render_s']:.4f}" for k in case
                    if isinstance(case[k], dict) and case[k].get("render_s")))
                out.append(case)
    best = {}
    for c in out:
        key = (c["n"], c["res"])
        b = best.setdefault(key, {"n": c["n"], "res": c["res"]})
        for k, v in c.items():
            if isinstance(v, dict) and v.get("render_s") and v.get("status", "ok") == "ok":
                if k not in b or v["render_s"] < b[k]["render_s"]:
                    b[k] = v
    return list(best.values())


def shading_report(cases):
    rows = []
    for c in cases:
        def t(k):
            return c.get(k, {}).get("render_s")
        ps = t("pyrender_smooth")
        rows.append([f"{c['n']:,}", c["res"], fs(t("flat")), fs(t("before_flat")),
                     fx(t("before_flat") / t("flat")) if t("before_flat") else "-",
                     fs(t("flat_edges")),
                     fs(t("gouraud")), fs(t("phong")), fs(t("pyrender_flat")), fs(ps),
                     fx(ps / t("gouraud")) if ps else "-", fx(ps / t("phong")) if ps else "-",
                     fpct(max_others(*[v for v in c.values() if isinstance(v, dict)]))])
    return table(["triangles", "size", "flat s", "flat before s", "before/flat",
                  "flat + outlines s", "Gouraud s",
                  "Phong s", "pyrender flat s", "pyrender smooth s", "pyr smooth/Gouraud",
                  "pyr smooth/Phong", "others' CPU"], rows)


def shading_targets(cases):
    lines = []
    for c in cases:
        if c["n"] < 900000 or c["res"] != "1920x1080":
            continue
        ps = c.get("pyrender_smooth", {}).get("render_s")
        if ps:
            g, p = ps / c["gouraud"]["render_s"], ps / c["phong"]["render_s"]
            lines.append(f"pyrender smooth / our Gouraud, {c['n']:,} triangles 1920x1080: "
                         f"{g:.2f}x (target >= {TARGET_GOURAUD_RATIO:g}x): "
                         f"{'met' if g >= TARGET_GOURAUD_RATIO else 'NOT met'}")
            lines.append(f"pyrender smooth / our Phong: {p:.2f}x (target >= "
                         f"{TARGET_PHONG_RATIO:g}x): {'met' if p >= TARGET_PHONG_RATIO else 'NOT met'}")
        b = c.get("before_flat", {}).get("render_s")
        if b:
            r = b / c["flat"]["render_s"]
            lines.append(f"flat frame before / now: {r:.2f}x (target >= 1x, within noise): "
                         f"{'met' if r >= 0.95 else 'NOT met'}")
    return lines


def targets(res):
    lines = []
    key = [c for c in res["cases"] if c["ours"]["n"] > 900000 and c["ours"]["res"] == "1920x1080"]
    if key and key[0].get("pyrender", {}).get("status") == "ok":
        c = key[0]
        r = c["pyrender"]["render_s"] / c["ours"]["render_s"]
        lines.append(f"pyrender warm frame / ours, {c['ours']['n']:,} triangles 1920x1080: "
                     f"{r:.2f}x (target >= {TARGET_PYRENDER_RATIO:g}x): "
                     f"{'met' if r >= TARGET_PYRENDER_RATIO else 'NOT met'}")
    else:
        lines.append("pyrender / ours at 1M 1920x1080: not measured in this run")
    cold = res.get("cold") or {}
    h, b = cold.get("render house", {}), cold.get("import baseline", {})
    if h.get("status") == "ok" and b.get("status") == "ok":
        r = h["wall_s"] / b["wall_s"]
        lines.append(f"`render house -o out.png` / import baseline, whole process: {r:.2f}x "
                     f"(target <= {TARGET_COLD_HOUSE_RATIO:g}x): "
                     f"{'met' if r <= TARGET_COLD_HOUSE_RATIO else 'NOT met'}")
    else:
        lines.append("render house / import baseline: not measured in this run")
    for (size, theirs), limit in TARGET_COLD.items():
        ours = next((c for name, c in cold.items() if name.startswith("render mesh")
                     and c.get("status") == "ok" and "(before)" not in name
                     and _size_tag(name) == size), None)
        them = cold.get(theirs) if theirs == "import baseline" else next(
            (c for name, c in cold.items() if name.startswith(f"{theirs} --cold")
             and c.get("status") == "ok" and _size_tag(name) == size), None)
        if ours is None or them is None or them.get("status") != "ok":
            lines.append(f"whole process, {size} mesh, ours / {theirs}: not measured in this run")
            continue
        r = ours["wall_s"] / them["wall_s"]
        lines.append(f"whole process `render mesh.ply -o out.png`, {size} mesh / {theirs}: "
                     f"{r:.2f}x (target <= {limit:g}x): {'met' if r <= limit else 'NOT met'}")
    return lines


def _size_tag(name):
    """'1M' or '10k' for a whole-process row's name (by its triangle count)."""
    return "1M" if "999,936" in name else "10k" if "9,988" in name else "?"


def machine_info():
    import numba

    def git(*a):
        p = subprocess.run(["git", *a], cwd=ROOT, capture_output=True, text=True)
        return p.stdout.strip() if p.returncode == 0 else None

    head = git("rev-parse", "--short", "HEAD") or "no commit"
    dirty = git("status", "--porcelain")
    return {"cpus": os.cpu_count(), "platform": platform.platform(),
            "python": platform.python_version(), "numba": numba.__version__,
            "numba_threads": numba.get_num_threads(),
            "loadavg_start": [round(x, 2) for x in os.getloadavg()],
            "git": head + (" (uncommitted changes)" if dirty else "")}


# ------------------------------------------------------------------ main
def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true",
                    help="10k and 1M triangles at 1920x1080, 5 re-renders, 3 cold runs")
    ap.add_argument("--n", default=None, help="comma list of target triangle counts")
    ap.add_argument("--sizes", default=None, help="comma list of WxH")
    ap.add_argument("--repeats", type=int, default=None, help="our warm re-renders (>= 5)")
    ap.add_argument("--min-time", type=float, default=None,
                    help="keep re-rendering until this many seconds are spent (default 1, quick 0.5)")
    ap.add_argument("--cold-runs", type=int, default=None, help="whole-process runs per command")
    ap.add_argument("--frame", default="window", choices=["window", "fit"],
                    help="window: the peers' exact framing (default); fit: our default framing")
    ap.add_argument("--mesh-format", default="ply", choices=["ply", "obj"],
                    help="file format of the mesh for the whole-process runs")
    ap.add_argument("--budget", type=float, default=20.0, help="peers' seconds of re-renders per row")
    ap.add_argument("--rounds", type=int, default=None,
                    help="measure every case this many times, interleaved, and keep each renderer's "
                         "fastest round (default 2, quick 1)")
    ap.add_argument("--quiet-wait", type=float, default=30.0,
                    help="before each case, wait up to this many seconds for a moment when other "
                         "processes use < 10%% of the machine (0: do not wait)")
    ap.add_argument("--skip-peers", action="store_true")
    ap.add_argument("--skip-shading", action="store_true",
                    help="leave out the flat / Gouraud / Phong comparison")
    ap.add_argument("--shading-only", action="store_true",
                    help="only the flat / Gouraud / Phong comparison")
    ap.add_argument("--shading-sizes", default="1920x1080",
                    help="comma list of WxH for the shading comparison")
    ap.add_argument("--before", default=None,
                    help="interpreter of another checkout (e.g. ../main/.venv/bin/python) whose "
                         "flat frame is measured in the same run")
    ap.add_argument("--before-render", default=None,
                    help="the render command of another checkout (e.g. ../main/.venv/bin/render), "
                         "timed in the same whole-process rounds")
    ap.add_argument("--skip-cold", action="store_true")
    ap.add_argument("--skip-warm", action="store_true", help="only the whole-process runs")
    ap.add_argument("--out", default=None, help="JSON output path (default bench/results/<timestamp>.json)")
    ap.add_argument("--skip-load", action="store_true",
                    help="leave out bench/load.py (loading next to trimesh, first frames)")
    a = ap.parse_args()

    if a.quick:
        ns, sizes, repeats, runs, cold_ns = [10000, 1000000], [(1920, 1080)], 5, 3, [1000000]
    else:
        ns, sizes, repeats, runs = [10000, 100000, 1000000], [(512, 512), (1920, 1080)], 7, 5
        cold_ns = [10000, 1000000]
    if a.n:
        ns = [int(x) for x in a.n.split(",")]
        cold_ns = [n for n in cold_ns if n in ns] or ns[-1:]
    if a.sizes:
        sizes = [scenes.parse_res(s) for s in a.sizes.split(",")]
    repeats = max(5, a.repeats or repeats)
    if a.min_time is None:
        a.min_time = 0.5 if a.quick else 1.0
    runs = a.cold_runs or runs
    if a.rounds is None:
        a.rounds = 1 if a.quick else 2

    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    os.makedirs(RESULTS, exist_ok=True)
    res = {"timestamp": stamp, "mode": "quick" if a.quick else "full", "frame": a.frame,
           "repeats": repeats, "min_time": a.min_time, "rounds": a.rounds, "cold_runs": runs,
           "machine": machine_info(), "cases": []}

    have_peers = os.path.exists(PEERS_PY) and not a.skip_peers
    if not have_peers and not a.skip_peers:
        log(f"peers venv {PEERS_VENV} missing: run `bash bench/setup-peers.sh`; peers skipped")
        res["peers_note"] = "peers venv missing"

    meshes = {n: scenes.load("mesh", n) for n in ns}
    ours_scenes = {} if a.skip_warm else {n: our_scene(m) for n, m in meshes.items()}
    rounds = {}      # (n_target, (w, h)) -> list of one case dict per round
    with tempfile.TemporaryDirectory(prefix="vrender-bench-") as work:
        for rnd in range(0 if a.skip_warm else a.rounds):
            for n_target in ([] if a.shading_only else ns):
                mesh, scene = meshes[n_target], ours_scenes[n_target]
                for (w, h) in sizes:
                    tag = f"round {rnd + 1}/{a.rounds}: {len(mesh['faces']):>9,} triangles {w}x{h}"
                    waited, before = wait_for_quiet(a.quiet_wait) if a.quiet_wait > 0 else (0, None)
                    meter = Contention()
                    ours, result = time_ours(scene, w, h, repeats, a.frame, a.min_time)
                    ours["others_cpu"] = meter.others()
                    ours["quiet_wait_s"], ours["others_cpu_before"] = waited, before
                    case = {"n_target": n_target, "ours": ours}
                    line = f"{tag}: ours {ours['render_s']:.4f} s"
                    if have_peers:
                        meter = Contention()
                        case["pyrender"] = run_peer("pyrender", n_target, w, h, a.budget)
                        case["pyrender"]["others_cpu"] = meter.others()
                        png = os.path.join(work, f"naive-{n_target}-{w}x{h}.png")
                        meter = Contention()
                        case["numba"] = run_peer("numba", n_target, w, h, a.budget,
                                                 save_png=png if rnd == 0 else None)
                        case["numba"]["others_cpu"] = meter.others()
                        for peer in ("pyrender", "numba"):
                            r = case[peer]
                            line += f", {peer} " + (f"{r['render_s']:.4f} s" if r["status"] == "ok"
                                                    else r["status"])
                        if rnd == 0 and case["numba"]["status"] == "ok":
                            if a.frame == "window":
                                case["agreement"] = agreement(result, mesh, png, w, h)
                            else:
                                case["agreement"] = {"n": len(mesh["faces"]), "res": f"{w}x{h}",
                                                     "error": "not compared: --frame fit frames differently"}
                    log(line)
                    rounds.setdefault((n_target, (w, h)), []).append(case)
                    del result
        res["cases"] = [best_of_rounds(cases) for cases in rounds.values()]
        if not a.skip_shading and ours_scenes:
            sizes_sh = [scenes.parse_res(x) for x in a.shading_sizes.split(",")]
            res["shading"] = shading_cases(meshes, ours_scenes, sizes_sh, repeats, a,
                                           have_peers)
        del ours_scenes

        if not a.skip_cold:
            ok, why = render_cli_ok()
            commands = [("import baseline", [PROJECT_PY, "-c", "import numpy, numba, trimesh, PIL"])]
            renders = [("", RENDER_CMD)] + ([(" (before)", a.before_render)]
                                            if a.before_render else [])
            if ok:
                for tag, cmd in renders:
                    commands.append((f"render house{tag}",
                                     [cmd, "house", "-o", os.path.join(work, "out.png")]))
                for n_target in cold_ns:
                    mesh = meshes[n_target]
                    w, h = COLD_CASES.get(n_target, sizes[-1])
                    path = mesh_file(mesh, n_target, a.mesh_format)
                    label = f"{len(mesh['faces']):,} ({a.mesh_format}, {w}x{h})"
                    for tag, cmd in renders:
                        commands.append((f"render mesh {label}{tag}",
                                         [cmd, path, "-o", os.path.join(work, "mesh.png"),
                                          "--view", "isometric", "--size", f"{w}x{h}"]))
                    if have_peers:
                        for peer in ("pyrender", "vtk"):
                            commands.append((f"{peer} --cold {label}", peer_cold_cmd(
                                peer, n_target, w, h, os.path.join(work, f"{peer}.png"))))
            else:
                res["cold_note"] = f"the render command is not usable yet ({why}); only the import baseline was run"
                log(res["cold_note"])
            log("whole-process runs ...")
            if a.quiet_wait > 0:
                wait_for_quiet(a.quiet_wait)
            meter = Contention()
            res["cold"] = cold_runs(commands, runs, work)
            res["cold_others_cpu"] = meter.others()

    res["machine"]["loadavg_end"] = [round(x, 2) for x in os.getloadavg()]
    res["machine"]["bench_peak_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    res["targets"] = targets(res) + shading_targets(res.get("shading", []))
    text = report(res)
    if res.get("shading"):
        text += ("\n## Shading: flat, Gouraud, Phong (same mesh and camera; pyrender smooth "
                 "is its smooth-shaded frame)\n\n" + shading_report(res["shading"]) + "\n")
    out = a.out or os.path.join(RESULTS, f"{stamp}.json")
    with open(out, "w") as fh:
        json.dump(res, fh, indent=1, default=float)
    with open(os.path.splitext(out)[0] + ".md", "w") as fh:
        fh.write(text)
    log(f"wrote {out} and {os.path.splitext(out)[0]}.md")
    print(text)
    if not a.skip_load:
        # loading and first frames: their own process and table (bench/load.py)
        subprocess.run([PROJECT_PY, os.path.join(HERE, "load.py"), "--rounds",
                        "3" if a.quick else "5", "--markdown",
                        os.path.splitext(out)[0] + "-load.md"], check=False)


if __name__ == "__main__":
    import vrender

    vrender.tune_process()  # as the render command does
    main()

"""Batches and orbits against one `render` process per picture, wall times in one run.

Part 1, 3 x 15 x 2 = 90 jobs: the house, the Stanford bunny and the Utah teapot
(../shared/models) in the fifteen standard views with the z-buffer and the BSP tree at
320x240, made three ways:

  * make -j2: a Makefile of 120 single `render` calls (what a project does today);
  * render batch -j2: the same jobs from one TOML manifest on two local worker processes;
  * render batch --scheduler: the same on a Dask cluster of two local worker processes
    (`dask scheduler` and `dask worker --nworkers 2 --nthreads 1`, started and ready before
    the clock starts: a cluster outlives the batches it runs).

Part 2: a 60-frame BSP orbit of the bunny (`render orbit ... -o frames/{frame:04d}.png`)
against the same 60 frames as single renders (their view models given as --vrp ... --frame
window), one after the other and as make -j2.

Every way must give the same bytes; the script checks it and stops if not. The numba cache is
warmed first, so no way pays a compilation. Prints a markdown table and writes
bench/results/batch-<timestamp>.json (every time, the machine's load before and after).

    .venv/bin/python bench/batch.py                 # about 5 minutes on a quiet machine
    .venv/bin/python bench/batch.py --skip-dask --frames 20
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
MODELS = ROOT.parent / "shared" / "models"
BIN = Path(sys.executable).parent
RENDER = str(BIN / "render")
SIZE = "320x240"


def scenes() -> dict:
    return {"house": "house",
            "stanford-bunny": str(MODELS / "stanford-bunny" / "stanford-bunny.obj"),
            "teapot": str(MODELS / "utah-teapot" / "teapot.obj")}


def timed(cmd, **kw) -> float:
    t = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   **kw)
    return time.perf_counter() - t


def tree(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*.png"))}


def makefile(folder: Path, rules: list[tuple[str, list[str]]]) -> Path:
    """A Makefile with one rule per output (its command given as arguments)."""
    lines = ["all: " + " ".join(t for t, _ in rules), ""]
    for target, args in rules:
        lines += [f"{target}:", f"\t@mkdir -p $(@D) && {RENDER} "
                  + " ".join(f"'{a}'" for a in args) + " -o $@ --quiet", ""]
    path = folder / "Makefile"
    path.write_text("\n".join(lines))
    return path


def views() -> list[str]:
    sys.path.insert(0, str(ROOT))
    from vrender.renderer.stages.view import STANDARD_VIEWS

    return list(STANDARD_VIEWS)


def part_batch(work: Path, view_names: list, dask: bool) -> dict:
    manifest = (f'scenes = {json.dumps(list(scenes().values()))}\n'
                f'views = {json.dumps(view_names)}\nhsr = ["zbuffer", "bsp"]\n'
                f'size = "{SIZE}"\noutput = "out/{{scene}}/{{view}}-{{hsr}}.png"\n')
    out = {}
    # make -j2
    m = work / "make"
    m.mkdir()
    rules = [(f"out/{label}/{v}-{h}.png", [spec, "--view", v, "--hsr", h, "--size", SIZE])
             for label, spec in scenes().items() for v in view_names
             for h in ("zbuffer", "bsp")]
    makefile(m, rules)
    out["make -j2"] = timed(["make", "-j2", "-s", "-C", str(m)])
    reference = tree(m / "out")
    # render batch -j2
    b = work / "batch"
    b.mkdir()
    (b / "manifest.toml").write_text(manifest)
    out["render batch -j2"] = timed([RENDER, "batch", "manifest.toml", "-j", "2", "-q"],
                                    cwd=b)
    assert tree(b / "out") == reference, "render batch -j2 differs from make"
    if dask:
        d = work / "dask"
        d.mkdir()
        (d / "manifest.toml").write_text(manifest)
        with local_cluster(work) as address:
            out["render batch --scheduler (2 workers)"] = timed(
                [RENDER, "batch", "manifest.toml", "--scheduler", address, "-q"], cwd=d)
        assert tree(d / "out") == reference, "the Dask run differs from make"
    out["jobs"] = len(rules)
    return out


class local_cluster:
    """`dask scheduler` and `dask worker --nworkers 2 --nthreads 1` on 127.0.0.1, ready."""

    def __init__(self, work: Path):
        self.work = work

    def __enter__(self):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        address = f"tcp://127.0.0.1:{port}"
        env = dict(os.environ, NUMBA_NUM_THREADS="1")
        dask = str(BIN / "dask")
        log = open(self.work / "dask.log", "w")
        self.procs = [
            subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                              "--no-dashboard"], stdout=log, stderr=log, env=env,
                             start_new_session=True),
            subprocess.Popen([dask, "worker", address, "--nworkers", "2", "--nthreads", "1",
                              "--host", "127.0.0.1", "--no-dashboard"], stdout=log,
                             stderr=log, env=env, start_new_session=True)]
        from distributed import Client

        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=120)
            # the workers' imports, paid before the clock starts like a cluster's start-up
            client.run(lambda: __import__("vrender.renderer.pipeline"))
        return address

    def __exit__(self, *exc):
        for p in reversed(self.procs):
            os.killpg(p.pid, signal.SIGTERM)
        for p in self.procs:
            p.wait(30)


def part_orbit(work: Path, frames: int) -> dict:
    sys.path.insert(0, str(ROOT))
    from vrender.renderer.jobs.animation import orbit_frames
    from vrender.renderer.load import load_scene
    from vrender.renderer.options import render_options

    bunny = scenes()["stanford-bunny"]
    out = {"frames": frames}
    o = work / "orbit"
    o.mkdir()
    out["render orbit (one process)"] = timed(
        [RENDER, "orbit", bunny, "--frames", str(frames), "--hsr", "bsp", "--size", SIZE,
         "-o", "frames/{frame:04d}.png", "-q"], cwd=o)
    reference = tree(o / "frames")
    options = render_options(view="isometric", size=SIZE, hsr="bsp")
    rules = []
    for k, f in enumerate(orbit_frames(load_scene(bunny), options, frames)):
        vm = f.view_model
        args = [bunny, "--hsr", "bsp", "--size", SIZE, "--frame", "window",
                "--vrp", ",".join(repr(x) for x in vm.vrp),
                "--vpn", ",".join(repr(x) for x in vm.vpn),
                "--vuv", ",".join(repr(x) for x in vm.vuv),
                "--prp", ",".join(repr(x) for x in vm.prp),
                "--window", ",".join(repr(x) for x in vm.window),
                "--front", repr(vm.front), "--back", repr(vm.back),
                "--projection", vm.projection]
        rules.append((f"frames/{k:04d}.png", args))
    s = work / "singles"
    s.mkdir()
    (s / "frames").mkdir()
    t = time.perf_counter()
    for target, args in rules:
        subprocess.run([RENDER] + args + ["-o", str(s / target), "--quiet"], check=True)
    out["single renders, one after the other"] = time.perf_counter() - t
    assert tree(s / "frames") == reference, "the orbit's frames differ from single renders"
    m = work / "singles-make"
    m.mkdir()
    makefile(m, rules)
    out["single renders, make -j2"] = timed(["make", "-j2", "-s", "-C", str(m)])
    assert tree(m / "frames") == reference
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--views", type=int, default=15, help="how many standard views")
    ap.add_argument("--frames", type=int, default=60, help="frames of the orbit")
    ap.add_argument("--skip-dask", action="store_true")
    ap.add_argument("--out", default=None, help="JSON path")
    args = ap.parse_args()
    work = ROOT / "build" / "bench-batch"
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    # the numba cache warm, for every way alike
    for spec in scenes().values():
        for hsr in ("zbuffer", "bsp"):
            subprocess.run([RENDER, spec, "--hsr", hsr, "--size", "32x24", "-o",
                            str(work / "warm.png"), "--quiet"], check=True)
    load = [os.getloadavg()]
    doc = {"machine": {"cores": os.cpu_count()}, "size": SIZE}
    doc["batch"] = part_batch(work, views()[:args.views], not args.skip_dask)
    load.append(os.getloadavg())
    doc["orbit"] = part_orbit(work, args.frames)
    load.append(os.getloadavg())
    doc["load_average_1_5_15"] = load
    stamp = time.strftime("%Y%m%d-%H%M%S")
    path = Path(args.out or HERE / "results" / f"batch-{stamp}.json")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=1))
    b, o = doc["batch"], doc["orbit"]
    base = b["make -j2"]
    print(f"| {b['jobs']} jobs ({SIZE}) | wall s | per job ms | vs make -j2 |")
    print("|---|---|---|---|")
    for k, v in b.items():
        if k != "jobs":
            print(f"| {k} | {v:.1f} | {1000 * v / b['jobs']:.0f} | {base / v:.2f}x |")
    base = o["single renders, make -j2"]
    print(f"\n| bunny BSP orbit, {o['frames']} frames | wall s | per frame ms | "
          "vs make -j2 |")
    print("|---|---|---|---|")
    for k, v in o.items():
        if k != "frames":
            print(f"| {k} | {v:.1f} | {1000 * v / o['frames']:.0f} | {base / v:.2f}x |")
    print(f"\nload average (1, 5, 15 min) before, between, after: {load}")
    print(f"written {path}")


if __name__ == "__main__":
    import vrender

    vrender.tune_process()  # as the render command does
    main()

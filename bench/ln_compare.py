"""Our SVG line drawing against fogleman/ln's of the same mesh and camera, in one run.

    sh bench/ln/build.sh /path/to/ln-checkout bench/ln/ln-render
    .venv/bin/python bench/ln_compare.py --ln bench/ln/ln-render [--cases house,teapot,bunny]

ln (Go) draws a hidden-line SVG by chopping each 3D path into pieces of ``step`` world units
and keeping those from which a ray to the eye meets nothing; ours (``render --eye``) draws
the visible parts of the drawing's edges, found exactly in object space. Both get the same
OBJ (the built-in house written out as one; ours renders the built-in itself), the same
perspective camera (eye, target, up, vertical field of view) at 512x512, and no up-axis
turn (``--up-axis +z``, the file's coordinates as they are). ln draws its Mesh's paths,
every triangle's three edges (``-paths triangles``), and, as a second row, the drawing's edge
set given to it as paths (``-paths features``: boundaries, creases over 45 degrees and the
silhouette from the eye), so that only the hidden-line method differs. ln's step is one
pixel at the target's distance.

Each program runs as a whole process: one untimed run first (our kernels compile at first
use), then the median of ``--rounds``. Both SVGs are rasterised by resvg (``RESVG`` or
build/clients) into ``--out`` to be looked at side by side; the table counts the pixels each
darkens (ours lines-only against ln's) and those where the two differ.

Output: a markdown table on stdout and bench/results/ln-<time>.json.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
RENDER = ROOT / ".venv" / "bin" / "render"

# name: (scene for ours, up vector, direction from the target to the eye)
CASES = {
    "house": ("house", (0, 0, 1), (1.0, -0.8, 0.6)),
    "teapot": (SHARED / "models" / "utah-teapot" / "teapot.obj", (0, 1, 0), (0.8, 0.6, 1.0)),
    "bunny": (SHARED / "models" / "stanford-bunny" / "stanford-bunny.obj", (0, 1, 0),
              (0.3, 0.2, 1.0)),
    "knot-100k": (100_000, (0, 0, 1), (1.0, 1.0, 1.0)),
}
DEFAULT_CASES = ["house", "teapot", "bunny"]
FOV = 40.0
ELEMENT = re.compile(rb"<(path|polyline|polygon|line)\b")
MOVE = re.compile(rb'[ "]M')
NUMBER = re.compile(rb"-?\d+(?:\.\d+)?(?:e-?\d+)?")


def fail(msg: str):
    sys.exit(f"ln_compare: {msg}")


def resvg() -> str:
    for c in (os.environ.get("RESVG"), ROOT / "build" / "clients" / "resvg-venv" / "bin" / "resvg",
              shutil.which("resvg")):
        if c and Path(c).is_file():
            return str(c)
    fail("resvg not found (set RESVG or install build/clients)")


def scene_obj(name: str, spec, out: Path) -> tuple[Path, np.ndarray]:
    """The OBJ both programs read (ours reads the built-in house by name) and its positions."""
    if isinstance(spec, Path):
        pos = np.array([l.split()[1:4] for l in spec.read_text().splitlines()
                        if l.startswith("v ")], np.float64)
        return spec, pos
    from vrender.renderer.load import load_scene
    if isinstance(spec, int):
        sys.path.insert(0, str(SHARED / "bench"))
        import scenes
        verts, faces = scenes.torus_knot(spec)
        pos, start, idx = verts.astype(np.float64), np.arange(0, 3 * len(faces) + 1, 3), faces.ravel()
    else:
        s = load_scene(spec)
        pos, start, idx = s.positions, s.poly_start, s.poly_vert
    lines = [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in pos.tolist()]
    lines += ["f " + " ".join(str(i + 1) for i in idx[a:b]) for a, b in zip(start[:-1], start[1:])]
    path = out / f"{name}.obj"
    path.write_text("\n".join(lines) + "\n")
    return path, pos


def camera(pos: np.ndarray, up, direction, size: int) -> dict:
    """Eye at the bounding sphere's fitting distance along ``direction`` from the box centre."""
    lo, hi = pos.min(0), pos.max(0)
    centre, radius = (lo + hi) / 2, float(np.linalg.norm(hi - lo)) / 2
    d = np.asarray(direction, np.float64) / np.linalg.norm(direction)
    dist = radius / math.sin(math.radians(FOV) / 2) * 1.02
    eye = centre + d * dist
    return {"eye": eye, "target": centre, "up": np.asarray(up, np.float64), "fov": FOV,
            "near": max(dist - 1.5 * radius, dist * 0.01), "far": dist + 1.5 * radius,
            "step": 2 * dist * math.tan(math.radians(FOV) / 2) / size}


def csv(v) -> str:
    return ",".join(f"{x:.6g}" for x in v)


def timed(cmd: list[str], rounds: int) -> tuple[float, str]:
    """Median whole-process seconds after one untimed run, and the last run's stderr."""
    runs, err = [], ""
    for i in range(rounds + 1):
        t = time.perf_counter()
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode:
            fail(f"{cmd[0]} failed: {p.stderr.strip().splitlines()[-1:]}")
        if i:
            runs.append(time.perf_counter() - t)
        err = p.stderr
    return statistics.median(runs), err


def svg_counts(svg: Path) -> dict:
    data = svg.read_bytes()
    return {"bytes": len(data), "elements": len(ELEMENT.findall(data)),
            "subpaths": len(MOVE.findall(data)),
            "numbers": len(NUMBER.findall(data))}


def run_case(name: str, ln: str, out: Path, size: int, rounds: int) -> dict:
    spec, up, direction = CASES[name]
    obj, pos = scene_obj(name, spec, out)
    cam = camera(pos, up, direction, size)
    ours_scene = spec if spec == "house" else str(obj)
    common = [str(RENDER), ours_scene, "--eye", csv(cam["eye"]), "--target", csv(cam["target"]),
              "--up", csv(cam["up"]), "--fov", str(FOV), "--size", f"{size}x{size}",
              "--up-axis", "+z", "-q"]
    row = {"case": name, "camera": {k: (v.tolist() if isinstance(v, np.ndarray) else v)
                                    for k, v in cam.items()}}
    for label, extra in (("filled", []), ("lines_only", ["--lines-only"])):
        svg = out / f"{name}-ours-{label}.svg"
        seconds, _ = timed([*common, *extra, "-o", str(svg)], rounds)
        row[label] = {"seconds": seconds, **svg_counts(svg)}
    for paths in ("triangles", "features"):
        svg = out / f"{name}-ln-{paths}.svg"
        seconds, err = timed([ln, "-obj", str(obj), "-o", str(svg), "-eye", csv(cam["eye"]),
                              "-center", csv(cam["target"]), "-up", csv(cam["up"]),
                              "-fovy", str(FOV), "-near", f"{cam['near']:.6g}",
                              "-far", f"{cam['far']:.6g}", "-size", str(size),
                              "-step", f"{cam['step']:.6g}", "-paths", paths], rounds)
        row[f"ln_{paths}"] = {"seconds": seconds, **json.loads(err.strip().splitlines()[-1]),
                              **svg_counts(svg)}
    tool = resvg()
    for svg in out.glob(f"{name}-*.svg"):
        subprocess.run([tool, "--background", "white", str(svg), str(svg.with_suffix(".png"))],
                       check=True)
    ours_ink = ink(out / f"{name}-ours-lines_only.png")
    for paths in ("triangles", "features"):
        theirs = ink(out / f"{name}-ln-{paths}.png")
        row[f"ln_{paths}"]["pixels"] = {"ours": int(ours_ink.sum()), "ln": int(theirs.sum()),
                                        "differing": int((ours_ink ^ theirs).sum())}
    return row


def ink(png: Path) -> np.ndarray:
    """The pixels a drawing darkens (grey below one half)."""
    from PIL import Image
    return np.asarray(Image.open(png).convert("L")) < 128


def report(rows, size: int) -> str:
    out = [f"SVG at {size}x{size}, the same perspective camera (fov {FOV:g} deg); ours: "
           "`render --eye ...` flat with lines (filled) and `--lines-only`; ln: its Mesh's "
           "triangle edges, and the drawing's edges given as its paths (features); whole "
           "processes, median seconds\n",
           "| scene | triangles | ours filled bytes | ours lines-only bytes | ln bytes | "
           "ln / lines-only | ln polylines | ln points | ours filled s | ours lines-only s | "
           "ln s | dark px ours / ln / differing |",
           "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        for paths in ("triangles", "features"):
            lnr = r[f"ln_{paths}"]
            out.append(f"| {r['case']} (ln {paths}) | {lnr['triangles']:,} | "
                       f"{r['filled']['bytes']:,} | {r['lines_only']['bytes']:,} | "
                       f"{lnr['bytes']:,} | {lnr['bytes'] / r['lines_only']['bytes']:.2f}x | "
                       f"{lnr['polylines']:,} | {lnr['points']:,} | "
                       f"{r['filled']['seconds']:.2f} | {r['lines_only']['seconds']:.2f} | "
                       f"{lnr['seconds']:.2f} | {lnr['pixels']['ours']:,} / "
                       f"{lnr['pixels']['ln']:,} / {lnr['pixels']['differing']:,} |")
    out.append("\nours lines-only: " + "; ".join(
        f"{r['case']} {r['lines_only']['elements']:,} path elements, "
        f"{r['lines_only']['subpaths']:,} subpaths, {r['lines_only']['numbers']:,} numbers"
        for r in rows))
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ln", required=True, metavar="BINARY",
                    help="ln-render built by bench/ln/build.sh")
    ap.add_argument("--cases", default=",".join(DEFAULT_CASES),
                    help=f"comma-separated, of {', '.join(CASES)}")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "ln",
                    help="folder of the SVGs and their PNGs")
    args = ap.parse_args()
    if not (Path(args.ln).is_file() and os.access(args.ln, os.X_OK)):
        fail(f"{args.ln}: no such program (build it: sh bench/ln/build.sh LN_CHECKOUT {args.ln})")
    cases = args.cases.split(",")
    if unknown := [c for c in cases if c not in CASES]:
        fail(f"unknown case {unknown[0]!r} (of {', '.join(CASES)})")
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in cases:
        print(f"{name} ...", file=sys.stderr, flush=True)
        rows.append(run_case(name, args.ln, args.out, args.size, args.rounds))
    text = report(rows, args.size)
    print(text)
    result = ROOT / "bench" / "results" / f"ln-{time.strftime('%Y%m%d-%H%M%S')}.json"
    result.write_text(json.dumps(rows, indent=1))
    print(f"\n{result}", file=sys.stderr)


if __name__ == "__main__":
    main()

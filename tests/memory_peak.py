"""Peak memory of `render` on a large scene at a large size (not a test: a measurement).

    .venv/bin/python tests/memory_peak.py [--triangles 1000000] [--size 4096x4096]
                                          [--hsr zbuffer] [--format obj|stl] [--keep DIR]

Writes a closed torus of about ``--triangles`` triangles to a scene file, renders it with the
real command in a child process and prints the child's peak resident set size (from
getrusage, the figure /usr/bin/time -v reports as "Maximum resident set size"), its wall time
and the file sizes. Run it on an otherwise idle machine; the numbers are the child's alone.
"""
from __future__ import annotations

import argparse
import resource
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

RENDER = Path(sys.executable).with_name("render")


def torus(n_triangles: int, major: float = 3.0, minor: float = 1.0):
    """(V, 3) vertices and (T, 3) outward counter-clockwise triangles of a torus grid."""
    rings = max(3, int(round(np.sqrt(n_triangles))))  # twice as many around as across
    sides = max(3, n_triangles // (2 * rings))
    u = np.linspace(0, 2 * np.pi, rings, endpoint=False)
    v = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    r = major + minor * np.cos(vv)
    points = np.stack([r * np.cos(uu), r * np.sin(uu), minor * np.sin(vv)], axis=-1)
    i, j = np.meshgrid(np.arange(rings), np.arange(sides), indexing="ij")
    a = i * sides + j
    b = ((i + 1) % rings) * sides + j
    c = ((i + 1) % rings) * sides + (j + 1) % sides
    d = i * sides + (j + 1) % sides
    tri = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                          np.stack([a, c, d], -1).reshape(-1, 3)])
    return points.reshape(-1, 3), tri


def write_obj(path: Path, points, tri):
    with open(path, "w") as fh:
        np.savetxt(fh, points, fmt="v %.6f %.6f %.6f")
        np.savetxt(fh, tri + 1, fmt="f %d %d %d")


def write_stl(path: Path, points, tri):
    rec = np.zeros(len(tri), np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    rec["v"] = points[tri]
    with open(path, "wb") as fh:
        fh.write(b"torus".ljust(80, b" ") + struct.pack("<I", len(tri)))
        fh.write(rec.tobytes())


def measure(cmd) -> tuple[int, float, subprocess.CompletedProcess]:
    """Peak RSS in bytes of the child (getrusage of the waited-for children) and seconds."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True)
    seconds = time.perf_counter() - t
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    if peak <= before:
        print("warning: an earlier child had a larger peak; run one measurement per process",
              file=sys.stderr)
    return peak * 1024, seconds, p


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--triangles", type=int, default=1_000_000)
    ap.add_argument("--size", default="4096x4096")
    ap.add_argument("--hsr", default="zbuffer")
    ap.add_argument("--format", choices=("obj", "stl"), default="obj")
    ap.add_argument("--keep", type=Path, help="folder for the scene and picture (kept)")
    args = ap.parse_args()
    folder = args.keep or Path(tempfile.mkdtemp(prefix="memory-peak-"))
    folder.mkdir(parents=True, exist_ok=True)
    points, tri = torus(args.triangles)
    scene = folder / f"torus.{args.format}"
    (write_obj if args.format == "obj" else write_stl)(scene, points, tri)
    out = folder / "torus.png"
    cmd = [str(RENDER), str(scene), "--size", args.size, "--hsr", args.hsr, "-o", str(out)]
    # warm the kernel cache first, so that the figure is a render's, not the compiler's
    subprocess.run([str(RENDER), "house", "--size", "64x48", "--hsr", args.hsr, "-o",
                    str(folder / "warm.png")], check=True, capture_output=True)
    peak, seconds, p = measure(cmd)
    print(f"scene      {scene.name}: {len(tri)} triangles, {len(points)} vertices, "
          f"{scene.stat().st_size / 2 ** 20:.1f} MiB")
    print(f"command    {' '.join(cmd[1:])}")
    print(f"exit       {p.returncode}" + (f": {p.stderr.decode().strip()}" if p.returncode else ""))
    print(f"peak RSS   {peak / 2 ** 20:.0f} MiB")
    print(f"wall time  {seconds:.1f} s")
    if out.exists():
        print(f"picture    {out.stat().st_size / 2 ** 20:.1f} MiB")
    sys.exit(p.returncode)


if __name__ == "__main__":
    main()

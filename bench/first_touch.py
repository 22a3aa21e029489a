#!/usr/bin/env python
"""What memory touched for the first time costs a fresh process on this machine.

    python bench/first_touch.py                 # 128 MiB, 4 rounds, an idle gap of 6 s
    python bench/first_touch.py --mib 256 --rounds 6 --gap 4

A first frame writes into memory no frame of its process wrote before: its buffers, the
scene's normals and planes. Each fresh process here allocates ``--mib`` MiB with numpy
(``np.ones``: the page faults and the writes) and reports the time, in four settings taken
in turns:

- numpy's huge-page advice (its default for arrays of 4 MiB or more), or small pages
  (``NUMPY_MADVISE_HUGEPAGE=0``);
- right after another process touched and freed as much (*recent*), or after ``--gap``
  seconds of idling (*idle*).

A Linux guest with free page reporting (virtio-balloon's ``VIRTIO_BALLOON_F_REPORTING``)
hands the 2 MiB blocks it frees back to its host after ``page_reporting_delay_ms``; the
host then backs each of them again at its next first touch. The script prints what
``/sys/module/page_reporting`` says, and the medians in ms per MiB.
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

TOUCH = ("import sys, time, numpy as np\n"
         "n = int(sys.argv[1]) << 20\n"
         "t = time.perf_counter(); a = np.ones(n, np.uint8); t = time.perf_counter() - t\n"
         "print(t)\n")
REPORTING = "/sys/module/page_reporting/parameters"


def reporting() -> str:
    """What the kernel's free page reporting says, in one line ('' when it has none)."""
    if not os.path.isdir(REPORTING):
        return "no free page reporting in this kernel"
    facts = {}
    for name in ("page_reporting_delay_ms", "page_reporting_order", "reported_kib"):
        try:
            with open(os.path.join(REPORTING, name)) as f:
                facts[name] = f.read().strip()
        except OSError:
            pass
    return "free page reporting: " + ", ".join(f"{k} {v}" for k, v in facts.items())


def touch(mib: int, small: bool) -> float:
    env = dict(os.environ)
    env.pop("NUMPY_MADVISE_HUGEPAGE", None)
    if small:
        env["NUMPY_MADVISE_HUGEPAGE"] = "0"
    out = subprocess.run([sys.executable, "-c", TOUCH, str(mib)], env=env, check=True,
                         capture_output=True, text=True).stdout
    return float(out) * 1e3 / mib


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mib", type=int, default=128)
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--gap", type=float, default=6.0, help="seconds idle before *idle*")
    args = ap.parse_args()
    runs = {(small, idle): [] for small in (False, True) for idle in (False, True)}
    for r in range(args.rounds):
        for small in ((False, True) if r % 2 == 0 else (True, False)):
            touch(args.mib, small)          # memory touched and freed just before
            runs[small, False].append(touch(args.mib, small))
            time.sleep(args.gap)
            runs[small, True].append(touch(args.mib, small))
        print(f"  round {r + 1} of {args.rounds}", file=sys.stderr)
    print(reporting())
    print(f"\n| first touch of {args.mib} MiB in a fresh process, ms/MiB | recent | "
          f"idle {args.gap:g} s |")
    print("|---|---:|---:|")
    for small, label in ((False, "numpy's huge-page advice"), (True, "small pages")):
        cells = [f"{statistics.median(runs[small, idle]):.2f} "
                 f"({min(runs[small, idle]):.2f}-{max(runs[small, idle]):.2f})"
                 for idle in (False, True)]
        print(f"| {label} | {cells[0]} | {cells[1]} |")


if __name__ == "__main__":
    main()

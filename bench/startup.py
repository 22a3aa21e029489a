#!/usr/bin/env python
"""First run and installation: what a new user pays before each command, in one table.

    .venv/bin/python bench/startup.py                  # everything: about 12 minutes on 2 cores
    .venv/bin/python bench/startup.py --skip-install   # the commands and `render warmup`
    .venv/bin/python bench/startup.py --rows house,bsp --skip-warmup --skip-install

Prints one markdown table and the targets of issue 25 under it (progress on stderr); writes
bench/results/startup-<timestamp>.json with every figure and each run's stderr.

Every command is a fresh process in a fresh empty working folder, with a fresh HOME (and
``XDG_CACHE_HOME`` in it) and none of numba's or vrender's variables but the ones named
here. Wall time by ``time.perf_counter`` around it; CPU time is the user and system time of
the process and of every process it waited for (``getrusage(RUSAGE_CHILDREN)`` before and
after: the benchmark runs one child at a time). *compiled* says whether stderr carried the
first-run notice (its text taken from renderer/runtime/firstrun.py, so that it follows the
code) and how many kernel files (``*.nbc``) the run added to the cache it writes. In order:

1. **The import floor**, ``.venv/bin/python -c "import numpy, numba, trimesh, PIL"``: the
   median of 5 runs, measured at the start, after each row and around each other step;
   every time in the table is also given as a multiple of the median of these medians.
2. **``render warmup``** (its two processes; wall and CPU seconds) in an empty
   ``VRENDER_KERNEL_CACHE`` folder, then again with that folder full. That folder is the
   cache *after installation* of step 3, the state the README's first command leaves.
   ``--skip-warmup``: it is instead a copy of the checkout's ``renderer/compiled/``
   completed by an untimed ``render warmup`` (seconds when the copy is full).
3. **The commands of issue 25's point 2**, in ``ROWS``' order (``--rows`` picks some), each
   run twice in a row (*first*, *second*; each run its own working folder: a batch's second
   run redoes its jobs) in two settings, alternating row by row so that the machine's load
   falls on both alike: (a) *empty kernel cache*: a ``VRENDER_KERNEL_CACHE`` folder empty
   before the first row, so that each command pays what it adds to the ones before it, as
   a new user meets them (a subset of the rows therefore pays more per row); (b) *after
   installation*: the cache of step 2. The issue's target: after installation, each first
   run at most 1.5x its second, and nothing compiled.
4. **Installation** (``--skip-install`` leaves out 4 and 5). pip runs offline: the build
   and runtime dependencies of pyproject.toml are first fetched into a temporary wheel
   folder by an untimed ``pip download`` (pip's own cache, else its index), and every pip
   of steps 4 and 5 then sees only that folder (``PIP_NO_INDEX=1``, ``PIP_FIND_LINKS``), the
   same for all. Timed, each by ``bash -c`` with a time stamp on each of its commands
   (``set -x``, ``PS4``), which splits it into its parts:
   - *dependencies alone*: ``python3 -m venv .venv && .venv/bin/pip install DEPS`` (the
     runtime dependencies of pyproject.toml) in an empty folder;
   - *the README's first command*: the first line of README.md's first ``sh`` block, its
     exact text, in a ``git clone`` of the checkout (the committed HEAD, without the
     uncommitted changes, if any, and without ``renderer/compiled/``, which git ignores: its
     ``render warmup`` compiles every kernel as a new user's would).
   The issue's target: the README's first command at most the dependencies' time plus 40x
   the import floor.
5. **A wheel**: ``pip wheel --no-deps -v -w DIR .`` in that clone, timed (its build is to
   load the kernels the clone's warm-up compiled, the same sources; the time of the build's
   own warm-up is read from pip's verbose output, and the wheel's kernel files counted,
   in its ``vrender/renderer/compiled/`` and elsewhere); installed with its dependencies
   into a fresh venv (``python3 -m venv .venv && .venv/bin/pip install WHEEL``), timed; then
   that venv's ``render house -o house.png``, first and second, with a fresh HOME: whether
   anything compiled (the notice, kernel files added to the installed package's
   ``compiled/`` folder, a user cache folder created), and whether the picture is
   docs/house.png byte for byte.
"""
import argparse
import datetime
import glob
import importlib.util
import json
import os
import re
import resource
import shlex
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import tomllib
import traceback
import zipfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
RENDER = os.path.join(ROOT, ".venv", "bin", "render")
PYTHON = os.path.join(ROOT, ".venv", "bin", "python")
RESULTS = os.path.join(HERE, "results")
MODELS = os.path.join(os.path.dirname(ROOT), "shared", "models")
FLOOR_CODE = "import numpy, numba, trimesh, PIL"
FLOOR_RUNS = 5

#: (row, arguments after `render`): issue 25's point 2 in its order; {box} is a small GLB
#: file written by trimesh, {duck} the Khronos Duck (a textured glTF) of ../shared/models
ROWS = [
    ("house", ["house", "-o", "house.png"]),
    ("bsp", ["house", "--hsr", "bsp", "-o", "house.png"]),
    ("depthsort", ["house", "--hsr", "depthsort", "-o", "house.png"]),
    ("svg", ["house", "-o", "house.svg"]),
    ("pdf", ["house", "-o", "house.pdf"]),
    ("swf", ["house", "-o", "house.swf"]),
    ("wrl", ["house", "-o", "house.wrl"]),
    ("x3d", ["house", "-o", "house.x3d"]),
    ("glb", ["{box}", "-o", "box.png"]),
    ("duck", ["{duck}", "-o", "duck.png"]),
    ("textures", ["texturedhouse", "-o", "texturedhouse.png"]),
    ("gouraud", ["house", "--shading", "gouraud", "-o", "house.png"]),
    ("phong", ["house", "--shading", "phong", "-o", "house.png"]),
    ("orbit", ["orbit", "house", "--frames", "4", "-o", "house.gif"]),
    ("batch", ["batch", "batch.toml"]),
]
#: the manifest of the batch row, written into each of its working folders
BATCH = """scenes = ["house"]
views = ["isometric", "cabinet"]
size = "320x240"
output = "out/{scene}/{view}.png"
"""
#: how the table names the inputs of ROWS
SHOWN = {"{box}": "box.glb", "{duck}": "Duck.glb"}
#: the settings of step 3: (key, the table's heading)
SETTINGS = [("empty", "**empty kernel cache**, each command after the ones above it"),
            ("installed", "**after installation**: the cache `render warmup` left")]


def notice_text() -> str:
    """The first-run notice's fixed start, from renderer/runtime/firstrun.py (a module that
    imports nothing heavy, loaded here without vrender)."""
    spec = importlib.util.spec_from_file_location(
        "_firstrun", os.path.join(ROOT, "renderer", "runtime", "firstrun.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.message().split(" (")[0]


NOTICE = notice_text()


def clean_env(home: str, **extra) -> dict:
    """This process's environment without numba's and vrender's variables, HOME ``home``."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_", "VRENDER_"))}
    os.makedirs(home, exist_ok=True)
    env.update(HOME=home, XDG_CACHE_HOME=os.path.join(home, ".cache"), **extra)
    return env


def kernel_files(folder: str) -> int:
    return len(glob.glob(os.path.join(glob.escape(folder), "**", "*.nbc"), recursive=True))


def run(argv: list, env: dict, cwd: str, cache: str | None = None) -> dict:
    """One process: wall and CPU seconds, exit status, stderr, the notices it said, and the
    kernel files it added to ``cache``."""
    files = kernel_files(cache) if cache else None
    load = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t, epoch = time.perf_counter(), time.time()
    p = subprocess.run(argv, env=env, cwd=cwd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    r = {"argv": argv, "wall_s": wall, "cpu_s": cpu, "rc": p.returncode, "loadavg": load,
         "start_epoch": epoch, "end_epoch": epoch + wall,
         "notices": p.stderr.count(NOTICE),
         # `render warmup`'s own figure, also from inside a build that pip runs verbosely
         "warmup_done_s": [float(x) for x in re.findall(r"render: warmup: done in ([\d.]+) s",
                                                        p.stderr + p.stdout)],
         "stderr": p.stderr[-20000:],
         "stdout_tail": p.stdout[-2000:]}
    if cache:
        r["kernel_files_added"] = kernel_files(cache) - files
    return r


def shell(text: str, env: dict, cwd: str, cache: str | None = None) -> dict:
    """``run`` of ``bash -c text``, each of its commands time-stamped (root's bash takes no
    PS4 from the environment: it is set in the script, before ``text``), split into parts."""
    r = run(["bash", "-c", "PS4='+ ${EPOCHREALTIME} '; set -x\n" + text], env, cwd, cache)
    marks = [(float(m.group(1)), m.group(2)) for m in
             re.finditer(r"^\++ (\d+\.\d+) (.*)$", r["stderr"], re.M)]
    ends = [t for t, _ in marks[1:]] + [r["end_epoch"]]
    r["text"] = text
    r["parts"] = [{"command": c, "wall_s": end - t} for (t, c), end in zip(marks, ends)]
    return r


def say(label: str, r: dict) -> None:
    line = f"{label}: {r['wall_s']:.1f} s, CPU {r['cpu_s']:.1f} s, exit {r['rc']}"
    if r["notices"]:
        line += ", compile notice"
    if r.get("kernel_files_added"):
        line += f", {r['kernel_files_added']} kernel files added"
    if r["rc"] != 0:
        line += ": " + (r["stderr"].strip().splitlines() or [""])[-1]
    print(line, file=sys.stderr, flush=True)


class Floors:
    """The import floor, measured between the steps."""

    def __init__(self, work: str):
        self.env = clean_env(os.path.join(work, "home-floor"))
        self.cwd = work
        self.taken = []

    def measure(self, after: str) -> float:
        runs = [run([PYTHON, "-c", FLOOR_CODE], self.env, self.cwd)["wall_s"]
                for _ in range(FLOOR_RUNS)]
        self.taken.append({"after": after, "runs": runs, "median_s": statistics.median(runs)})
        return self.taken[-1]["median_s"]

    @property
    def median(self) -> float:
        return statistics.median(f["median_s"] for f in self.taken)


class Folders:
    """Fresh working folders under the benchmark's temporary one, numbered in order."""

    def __init__(self, work: str):
        self.work, self.n = work, 0

    def __call__(self, label: str) -> str:
        self.n += 1
        name = re.sub(r"[^\w.-]+", "-", label)
        path = os.path.join(self.work, "runs", f"{self.n:03d}-{name}")
        os.makedirs(path)
        return path


def shown(args: list) -> str:
    return "`render " + " ".join(SHOWN.get(a, a) for a in args) + "`"


def write_inputs(work: str) -> dict:
    box = os.path.join(work, "box.glb")
    subprocess.run([PYTHON, "-c", "import sys, trimesh; trimesh.creation.box()"
                    ".export(sys.argv[1])", box], check=True)
    return {"{box}": box, "{duck}": os.path.join(MODELS, "khronos-duck", "Duck.glb")}


def warmups(res, work, folder, floors, cache, skip):
    """Step 2, or (``skip``) the installed cache made from the checkout's."""
    env = clean_env(os.path.join(work, "home-warmup"), VRENDER_KERNEL_CACHE=cache)
    if skip:
        checkout = os.path.join(ROOT, "renderer", "compiled")
        if os.path.isdir(checkout):
            shutil.copytree(checkout, cache, ignore=shutil.ignore_patterns("*.tmp"))
        else:
            print(f"{checkout} is missing: the untimed warm-up compiles every kernel",
                  file=sys.stderr)
        r = run([RENDER, "warmup"], env, folder("warmup-prepare"), cache)
        say("installed cache: the checkout's, completed by an untimed warm-up", r)
        res["warmup"] = {"prepared_from_checkout": r}
        return
    os.makedirs(cache)
    res["warmup"] = {}
    for key in ("empty", "full"):
        r = run([RENDER, "warmup"], env, folder(f"warmup-{key}"), cache)
        res["warmup"][key] = r
        say(f"render warmup, {key} cache", r)
        floors.measure(f"warmup, {key} cache")
    listing = subprocess.run([RENDER, "warmup", "--list", "--json"], env=env,
                             capture_output=True, text=True)
    if listing.returncode == 0:
        res["kernels"] = json.loads(listing.stdout)


def commands(res, work, folder, floors, rows, caches):
    inputs = write_inputs(work)
    home = os.path.join(work, "home-rows")
    envs = {s: clean_env(home, VRENDER_KERNEL_CACHE=caches[s]) for s, _ in SETTINGS}
    os.makedirs(caches["empty"])
    for row, args in rows:
        if not os.path.exists(inputs.get("{duck}")) and "{duck}" in args:
            print(f"{row}: {inputs['{duck}']} is missing, row left out", file=sys.stderr)
            continue
        argv = [RENDER] + [inputs.get(a, a) for a in args]
        entry = {"row": row, "command": shown(args)}
        for setting, _ in SETTINGS:
            for which in ("first", "second"):
                cwd = folder(f"{row}-{setting}-{which}")
                if row == "batch":
                    with open(os.path.join(cwd, "batch.toml"), "w") as f:
                        f.write(BATCH)
                r = run(argv, envs[setting], cwd, caches[setting])
                entry.setdefault(setting, {})[which] = r
                say(f"{row}, {setting} cache, {which} run", r)
        res["rows"].append(entry)
        floors.measure(row)
    res["rows_home_cache_created"] = os.path.exists(os.path.join(home, ".cache"))


def readme_command() -> str:
    """The first line of README.md's first ``sh`` block."""
    with open(os.path.join(ROOT, "README.md")) as f:
        m = re.search(r"^```sh\n(.*?)\n", f.read(), re.M)
    return m.group(1)


def installs(res, work, folder, floors):
    """Steps 4 and 5."""
    with open(os.path.join(ROOT, "pyproject.toml"), "rb") as f:
        project = tomllib.load(f)
    deps = project["project"]["dependencies"]
    build = project["build-system"]["requires"]
    wheelhouse = os.path.join(work, "wheelhouse")
    r = run([PYTHON, "-m", "pip", "download", "-q", "-d", wheelhouse] + build + deps,
            dict(os.environ), work)
    say("pip download of the dependencies (untimed)", r)
    res["install"] = {"download": r, "dependencies": deps, "build_requires": build}
    if r["rc"] != 0:
        return
    pip_cache = subprocess.run([PYTHON, "-m", "pip", "cache", "dir"], capture_output=True,
                               text=True).stdout.strip()

    def offline(home):
        return clean_env(os.path.join(work, home), PIP_NO_INDEX="1", PIP_FIND_LINKS=wheelhouse,
                         PIP_CACHE_DIR=pip_cache, PIP_DISABLE_PIP_VERSION_CHECK="1")

    text = "python3 -m venv .venv && .venv/bin/pip install " + " ".join(map(shlex.quote, deps))
    r = shell(text, offline("home-deps"), folder("dependencies"))
    res["install"]["deps"] = r
    say("dependencies alone, fresh venv", r)
    floors.measure("dependencies")

    clone = os.path.join(work, "clone")
    subprocess.run(["git", "clone", "-q", ROOT, clone], check=True)
    res["install"]["clone_head"] = subprocess.run(["git", "-C", clone, "rev-parse", "HEAD"],
                                                  capture_output=True, text=True).stdout.strip()
    compiled = os.path.join(clone, "renderer", "compiled")
    r = shell(readme_command(), offline("home-readme"), clone, compiled)
    res["install"]["readme"] = r
    say("the README's first command, fresh clone", r)
    floors.measure("README's first command")
    if r["rc"] != 0:
        return

    wheels = os.path.join(work, "wheels")
    # verbose: the build's output, its warm-up's time with it, is kept
    r = shell(f".venv/bin/pip wheel --no-deps -v -w {shlex.quote(wheels)} .",
              offline("home-wheel-build"), clone)
    res["wheel"] = {"build": r}
    say("pip wheel .", r)
    found = glob.glob(os.path.join(wheels, "vrender-*.whl"))
    if r["rc"] != 0 or not found:
        return
    whl = found[0]
    names = zipfile.ZipFile(whl).namelist()
    res["wheel"].update(file=os.path.basename(whl), bytes=os.path.getsize(whl),
                        kernel_files=sum(n.endswith(".nbc") for n in names),
                        kernel_files_in_package=sum(
                            n.endswith(".nbc") and n.startswith("vrender/renderer/compiled/")
                            for n in names))
    venv = folder("wheel-venv")
    r = shell("python3 -m venv .venv && .venv/bin/pip install " + shlex.quote(whl),
              offline("home-wheel-install"), venv)
    res["wheel"]["install"] = r
    say("the wheel installed into a fresh venv", r)
    floors.measure("wheel build and installation")
    if r["rc"] != 0:
        return
    (site,) = glob.glob(os.path.join(venv, ".venv", "lib", "python3*", "site-packages"))
    installed = os.path.join(site, "vrender", "renderer", "compiled")
    home = os.path.join(work, "home-wheel-render")
    env = clean_env(home)
    for which in ("first", "second"):
        cwd = folder(f"wheel-house-{which}")
        r = run([os.path.join(venv, ".venv", "bin", "render"), "house", "-o", "house.png"],
                env, cwd, installed)
        try:
            with open(os.path.join(cwd, "house.png"), "rb") as a, \
                    open(os.path.join(ROOT, "docs", "house.png"), "rb") as b:
                r["same_bytes_as_docs_house_png"] = a.read() == b.read()
        except OSError:
            r["same_bytes_as_docs_house_png"] = False
        res["wheel"][f"render_{which}"] = r
        say(f"the wheel's render house, {which} run", r)
    res["wheel"]["home_cache_created"] = os.path.exists(os.path.join(home, ".cache"))
    floors.measure("wheel's renders")


# ---- the table -----------------------------------------------------------------------------

def secs(r) -> str:
    if r is None:
        return "-"
    return f"{r['wall_s']:.1f}" + ("" if r["rc"] == 0 else f" (exit {r['rc']})")


def times(r, floor) -> str:
    if r is None:
        return "-"
    x = r["wall_s"] / floor
    return f"{x:.1f}x" if x < 10 else f"{x:.0f}x"


def compiled(r) -> str:
    if r is None:
        return "-"
    said = {0: "", 1: "notice"}.get(r["notices"], f"{r['notices']} notices")
    added = r.get("kernel_files_added")
    files = f"{added} files" if added else ""
    return ", ".join(x for x in (said, files) if x) or "no"


def line(what, first=None, second=None, floor=1.0, note=None) -> str:
    ratio = "-"
    if first is not None and second is not None:
        x = first["wall_s"] / second["wall_s"]
        ratio = f"{x:.2f}" if x < 10 else f"{x:.0f}"
    cpu = "-" if first is None else f"{first['cpu_s']:.1f}"
    done = note if note is not None else \
        (compiled(first) + ("" if second is None else " / " + compiled(second)))
    return (f"| {what} | {secs(first)} | {times(first, floor)} | {secs(second)} | "
            f"{times(second, floor)} | {ratio} | {cpu} | {done} |")


def report(res) -> list:
    floor = res["floor_s"]
    fl = [f["median_s"] for f in res["floor"]]
    out = [f"Import floor `python -c \"{FLOOR_CODE}\"`: {floor:.2f} s (the median of "
           f"{len(fl)} medians of {FLOOR_RUNS}, {min(fl):.2f}-{max(fl):.2f}); load average "
           f"{res['loadavg_start'][0]:.1f} at the start, {res['loadavg_end'][0]:.1f} at the "
           f"end; checkout {res['head'][:10]}{' (uncommitted changes)' if res['dirty'] else ''}"
           f". Times in seconds and as multiples of the floor; *first / second* the ratio of "
           f"the two runs; *CPU* the first run's; *compiled*: the first-run notice, kernel "
           f"files added (first run / second run).", "",
           "| what | first s | first / floor | second s | second / floor | first / second "
           "| CPU s | compiled |",
           "|---|---:|---:|---:|---:|---:|---:|---|"]
    blank = " |" * 8
    for setting, heading in SETTINGS:
        if res["rows"]:
            out.append(f"| {heading}{blank}")
        for e in res["rows"]:
            by = e.get(setting, {})
            out.append(line(e["command"], by.get("first"), by.get("second"), floor))
    w = res.get("warmup", {})
    if "empty" in w:
        out.append(f"| **`render warmup`** (two processes){blank}")
        out.append(line("empty cache", w["empty"], None, floor))
        out.append(line("then with the cache full", w["full"], None, floor))
    inst = res.get("install", {})
    if "deps" in inst:
        out.append(f"| **installation**, offline from pip's downloads{blank}")
        out.append(line("the dependencies alone, a fresh venv: `python3 -m venv .venv && "
                        ".venv/bin/pip install` pyproject.toml's dependencies",
                        inst["deps"], None, floor, note="-"))
    if "readme" in inst:
        r = inst["readme"]
        out.append(line(f"the README's first command in a fresh clone: `{r['text']}`", r,
                        None, floor))
    wh = res.get("wheel", {})
    if "build" in wh:
        b = wh["build"]
        note = (f"its warm-up {b['warmup_done_s'][-1]:.1f} s; " if b["warmup_done_s"] else "") \
            + f"{wh.get('kernel_files_in_package', 0)} kernel files in its compiled/"
        if wh.get("kernel_files", 0) > wh.get("kernel_files_in_package", 0):
            note += f", {wh['kernel_files'] - wh['kernel_files_in_package']} elsewhere"
        out.append(line("`pip wheel --no-deps -v -w DIR .` in the clone", b, None, floor,
                        note=note))
    if "install" in wh:
        out.append(line("the wheel installed into a fresh venv: `python3 -m venv .venv && "
                        ".venv/bin/pip install vrender-*.whl`", wh["install"], None, floor,
                        note="-"))
    if "render_first" in wh:
        out.append(line("the wheel's `render house -o house.png`, a fresh HOME",
                        wh["render_first"], wh["render_second"], floor))
    return out


def targets(res) -> list:
    floor = res["floor_s"]
    out = []
    inst = [e for e in res["rows"] if "installed" in e]
    if inst:
        ratio = {e["row"]: e["installed"]["first"]["wall_s"] / e["installed"]["second"]["wall_s"]
                 for e in inst}
        bad = [f"{row} {x:.2f}x" for row, x in ratio.items() if x > 1.5]
        comp = [e["row"] for e in inst if compiled(e["installed"]["first"]) != "no"]
        out.append(f"- After installation, each first run at most 1.5x its second: "
                   f"{len(inst) - len(bad)} of {len(inst)} rows"
                   + ("" if not bad else " (not: " + ", ".join(bad) + ")")
                   + "; compiled: " + (", ".join(comp) or "none") + ".")
        failed = [f"{e['row']} ({s})" for e in res["rows"] for s, _ in SETTINGS
                  for r in e[s].values() if r["rc"] != 0]
        if failed:
            out.append("- Failed: " + ", ".join(sorted(set(failed))) + " (stderr in the JSON).")
    w = res.get("warmup", {})
    if "empty" in w:
        x = w["empty"]["wall_s"] / floor
        out.append(f"- `render warmup` with an empty cache at most 30x the floor "
                   f"({30 * floor:.1f} s): {w['empty']['wall_s']:.1f} s, {x:.0f}x, CPU "
                   f"{w['empty']['cpu_s']:.1f} s: {'met' if x <= 30 else 'not met'}.")
    inst = res.get("install", {})
    if "readme" in inst and "deps" in inst:
        r, d = inst["readme"], inst["deps"]
        limit = d["wall_s"] + 40 * floor
        parts = ", ".join(f"`{p['command']}` {p['wall_s']:.1f} s" for p in r["parts"])
        out.append(f"- The README's first command at most the dependencies' "
                   f"{d['wall_s']:.1f} s + 40x the floor = {limit:.1f} s: "
                   f"{r['wall_s']:.1f} s: {'met' if r['wall_s'] <= limit else 'not met'} "
                   f"({parts}; {r.get('kernel_files_added', 0)} kernel files compiled).")
    wh = res.get("wheel", {})
    if "render_first" in wh:
        a, b = wh["render_first"], wh["render_second"]
        nothing = compiled(a) == "no" and not wh["home_cache_created"]
        out.append(f"- The wheel ({wh['bytes'] / 1e6:.0f} MB, {wh['kernel_files_in_package']} "
                   f"kernel files in its compiled/) in a fresh venv, fresh HOME: its first "
                   f"`render house` compiled "
                   f"{'nothing' if nothing else 'something: ' + compiled(a)}"
                   f"{'' if not wh['home_cache_created'] else ', a user cache folder made'}; "
                   f"the picture is docs/house.png byte for byte: "
                   f"{'yes' if a.get('same_bytes_as_docs_house_png') else 'no'}.")
    if res.get("rows_home_cache_created"):
        out.append("- The commands' HOME got a cache folder (`$XDG_CACHE_HOME`): something "
                   "wrote beside the kernel cache named.")
    if "kernels" in res:
        ks = res["kernels"]
        own = [k for k in ks if k["kind"] != "inline"]
        out.append(f"- {len(ks)} jitted functions: {len(own)} compiled on their own "
                   f"({sum(k['kind'] == 'parallel' for k in ks)} parallel=True, "
                   f"{sum(k['kind'] == 'items' for k in ks)} without reference counts), "
                   f"{len(ks) - len(own)} inlined; {sum(k['cached'] or 0 for k in own)} "
                   f"signatures in the cache after the warm-up.")
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rows", default=None,
                    help="comma list of rows (default: all): " + ",".join(r for r, _ in ROWS))
    ap.add_argument("--skip-warmup", action="store_true",
                    help="no timed `render warmup`: the installed cache is the checkout's")
    ap.add_argument("--skip-install", action="store_true",
                    help="leave out the README's first command, the dependencies and the wheel")
    ap.add_argument("--out", default=None, help="the JSON file (default: bench/results/...)")
    a = ap.parse_args()
    names = [r for r, _ in ROWS]
    picked = names if a.rows is None else [r for r in a.rows.split(",") if r]
    unknown = [r for r in picked if r not in names]
    if unknown:
        ap.error(f"unknown rows {', '.join(unknown)}; the rows: {', '.join(names)}")
    rows = [r for r in ROWS if r[0] in picked]
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    git = ["git", "-C", ROOT]
    res = {"timestamp": stamp, "loadavg_start": os.getloadavg(), "notice": NOTICE,
           "head": subprocess.run(git + ["rev-parse", "HEAD"], capture_output=True,
                                  text=True).stdout.strip(),
           "dirty": bool(subprocess.run(git + ["status", "--porcelain", "-uno"],
                                        capture_output=True, text=True).stdout.strip()),
           "rows": [], "options": vars(a)}
    if res["dirty"] and not a.skip_install:
        print("uncommitted changes: the fresh clone has the committed HEAD only",
              file=sys.stderr)
    work = tempfile.mkdtemp(prefix="vrender-startup-")
    caches = {"empty": os.path.join(work, "cache-empty"),
              "installed": os.path.join(work, "cache-installed")}
    floors = Floors(work)
    folder = Folders(work)
    try:
        floors.measure("start")
        warmups(res, work, folder, floors, caches["installed"], a.skip_warmup)
        commands(res, work, folder, floors, rows, caches)
        if not a.skip_install:
            installs(res, work, folder, floors)
    except Exception:           # what was measured is still reported, then the error
        res["error"] = traceback.format_exc()
    finally:
        res["floor"] = floors.taken
        shutil.rmtree(work, ignore_errors=True)
    res["loadavg_end"] = os.getloadavg()
    res["floor_s"] = floors.median
    os.makedirs(RESULTS, exist_ok=True)
    out = a.out or os.path.join(RESULTS, f"startup-{stamp}.json")
    lines = report(res)
    notes = targets(res)
    res["table"] = "\n".join(lines + [""] + notes)
    with open(out, "w") as fh:
        json.dump(res, fh, indent=1)
    print(res["table"])
    print(f"\nwrote {out}", file=sys.stderr)
    if "error" in res:
        print(res["error"], file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()

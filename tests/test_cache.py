"""Cold start: compiled kernels are cached, also when the package folder is read-only and
when several renders start at once (SPEC §10, `make -j`)."""
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# the installed layout: the checkout's folders under the one namespace (pyproject.toml)
LAYOUT = {"cli": "vrender/cli", "renderer": "vrender/renderer", "scenes": "vrender/scenes"}


def install_copy(dest: Path) -> Path:
    """Lay the package out as a wheel would, without any compiled-kernel cache."""
    for src, rel in LAYOUT.items():
        shutil.copytree(ROOT / src, dest / rel,
                        ignore=shutil.ignore_patterns("__pycache__", "compiled", "*.nbi",
                                                      "*.nbc"))
    return dest


def render_cmd(site: Path, *args):
    code = ("import sys; sys.path.insert(0, sys.argv[1]); from vrender.cli.main import main; "
            "sys.exit(main(sys.argv[2:]))")
    return [sys.executable, "-c", code, str(site), *args]


def read_only(cmd, site: Path):
    """Run cmd with ``site`` read-only: permissions for an ordinary user; root, who may
    write anywhere, gets a read-only bind mount in a private mount namespace."""
    if os.geteuid() != 0:
        for dirpath, _, _ in os.walk(site):
            os.chmod(dirpath, 0o555)
        return cmd
    script = 'mount --bind "$0" "$0" && mount -o remount,bind,ro "$0" && exec "$@"'
    return ["unshare", "-m", "sh", "-c", script, str(site), *cmd]


@pytest.mark.slow
def test_read_only_install_falls_back_to_a_user_cache(tmp_path):
    site = install_copy(tmp_path / "site")
    home = tmp_path / "home"
    work = tmp_path / "work"
    home.mkdir()
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(HOME=str(home), XDG_CACHE_HOME=str(home / ".cache"))
    times = []
    for name in ("first.png", "second.png"):
        cmd = read_only(render_cmd(site, "house", "-o", str(work / name), "--size", "64x48"),
                        site)
        t = time.perf_counter()
        p = subprocess.run(cmd, env=env, cwd=work, capture_output=True, timeout=900)
        times.append(time.perf_counter() - t)
        assert p.returncode == 0, p.stderr.decode()
    assert not list(site.rglob("*.nbc")), "the read-only package folder was written to"
    cached = list((home / ".cache").rglob("*.nbc"))
    assert cached, "no kernel cache was written under the user's cache folder"
    assert (work / "first.png").read_bytes() == (work / "second.png").read_bytes()
    # the second start loads instead of compiling
    assert times[1] < times[0] / 2, times


@pytest.mark.slow
def test_renders_started_together_on_a_cold_cache_all_succeed_alike(tmp_path):
    site = install_copy(tmp_path / "site")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    n = 4
    procs = [subprocess.Popen(render_cmd(site, "house", "--view", "trimetric", "-o",
                                         str(tmp_path / f"out{i}.png"), "--size", "96x72"),
                              env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
             for i in range(n)]
    for p in procs:
        _, err = p.communicate(timeout=900)
        assert p.returncode == 0, err.decode()
    alone = subprocess.run(render_cmd(site, "house", "--view", "trimetric", "-o",
                                      str(tmp_path / "alone.png"), "--size", "96x72"),
                           env=env, capture_output=True, timeout=900)
    assert alone.returncode == 0
    reference = (tmp_path / "alone.png").read_bytes()
    assert all((tmp_path / f"out{i}.png").read_bytes() == reference for i in range(n))


# sixteen distinct renders: every standard view of the house, and the jewel
MAKE_JOBS = [("house", view) for view in (
    "onepoint", "twopoints", "threepoints", "orthox", "orthoy", "orthoz", "isometric",
    "dimetric", "trimetric", "centralCavalier", "leftCavalier", "rightCavalier", "cabinet",
    "xCavalier", "yCavalier")] + [("jewel", "isometric")]


def write_makefile(folder: Path, outputs: str) -> Path:
    """A Makefile with one rule per render, as a user's build would have."""
    render = Path(sys.executable).with_name("render")
    lines = [f"RENDER := {render}", f"OUT := {outputs}", "",
             "all: " + " ".join(f"$(OUT)/{s}-{v}.png" for s, v in MAKE_JOBS), ""]
    for scene, view in MAKE_JOBS:
        lines += [f"$(OUT)/{scene}-{view}.png:",
                  f"\t$(RENDER) {scene} --view {view} --size 120x90 -o $@", ""]
    path = folder / "Makefile"
    path.write_text("\n".join(lines))
    return path


#: the one line a render may say on stderr: the first-run notice, when it compiles
COMPILING = "render: compiling the renderer's kernels for this machine"


def make(folder: Path, jobs: int, outputs: str, env: dict, wrap=lambda cmd: cmd,
         compiles=False):
    """Run the Makefile; every render silent, or (``compiles``) saying at most the first-run
    notice, once."""
    (folder / outputs).mkdir()
    cmd = wrap(["make", "-s", f"-j{jobs}", "-f", str(write_makefile(folder, outputs)),
                "-C", str(folder)])
    p = subprocess.run(cmd, env=env, capture_output=True, timeout=1800)
    assert p.returncode == 0, p.stderr.decode()
    said = p.stderr.decode().strip().splitlines()
    if compiles:
        assert all(line.startswith(COMPILING) for line in said), p.stderr.decode()
        assert len(said) <= len(MAKE_JOBS)
    else:
        assert said == [], "a render said something on stderr"
    return {f.name: f.read_bytes() for f in sorted((folder / outputs).iterdir())}


@pytest.mark.slow
def test_make_j16_on_a_cold_cache_gives_the_bytes_of_renders_one_by_one(tmp_path):
    """16 renders started together by `make -j16`, each compiling the kernels into one
    empty cache folder, all succeed and match the same renders run one at a time; then
    the cache, made read-only, still serves 16 renders at once."""
    if shutil.which("make") is None:
        pytest.skip("make is not installed")
    cache = tmp_path / "cache"
    cache.mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_", "MAKE"))}
    env["NUMBA_CACHE_DIR"] = str(cache)
    together = make(tmp_path, 16, "together", env, compiles=True)
    assert len(together) == 16
    assert list(cache.rglob("*.nbc")), "the kernels were not cached"
    alone = make(tmp_path, 1, "alone", env)
    assert together == alone
    frozen = make(tmp_path, 16, "frozen", env, wrap=lambda cmd: read_only(cmd, cache))
    assert frozen == alone

"""The kernels' cache travels: it is keyed by the sources' content, numba's and llvmlite's
versions and a named baseline CPU, never by file times or paths; a damaged file in it is
compiled again, never loaded and never a crash (renderer/runtime/cache.py)."""
import os
import pickle
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from vrender.renderer.runtime import cache, jit, patches  # noqa: F401 (jit chooses the target)

from kernel_code import compiled
from test_cache import LAYOUT, render_cmd

ROOT = Path(__file__).resolve().parents[1]
COMPILING = "render: compiling the renderer's kernels"


def site_with_cache(dest: Path) -> Path:
    """The package laid out as installed, with the checkout's compiled kernels."""
    for src, rel in LAYOUT.items():
        shutil.copytree(ROOT / src, dest / rel, ignore=shutil.ignore_patterns("__pycache__"))
    return dest


def without_our_settings() -> dict:
    """This process's environment without numba's and vrender's variables."""
    return {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_", "VRENDER_"))}


def clean_env(home: Path) -> dict:
    env = without_our_settings()
    env.update(HOME=str(home), XDG_CACHE_HOME=str(home / ".cache"))
    home.mkdir(exist_ok=True)
    return env


def fresh_python(code: str) -> list[str]:
    """The lines ``code`` prints in a fresh interpreter without our settings."""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=300, env=without_our_settings())
    assert p.returncode == 0, p.stderr
    return p.stdout.strip().splitlines()


def render_house(site: Path, out: Path, env: dict):
    p = subprocess.run(render_cmd(site, "house", "--size", "96x72", "-o", str(out)),
                       env=env, capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr
    return p.stderr


def files_the_house_loads(site: Path, env: dict) -> list:
    """The kernels' data files a render of the house reads, in the order it reads them."""
    code = ("import sys; sys.path.insert(0, sys.argv[1])\n"
            "from vrender.renderer.runtime import cache\n"
            "read = cache.read_whole\n"
            "def logged(path):\n"
            "    data = read(path)\n"
            "    if data is not None and path.endswith('.nbc'): print(path)\n"
            "    return data\n"
            "cache.read_whole = logged\n"
            "from vrender.cli.main import main\n"
            "main(['house', '--size', '96x72', '-o', sys.argv[2]])\n")
    p = subprocess.run([sys.executable, "-c", code, str(site), str(site / "probe.png")],
                       env=env, capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr
    return [Path(line) for line in p.stdout.split()]


def kernel_files(site: Path) -> list:
    return sorted((site / "vrender/renderer/compiled").rglob("*.nbc"))


def test_the_names_the_cache_relies_on_are_in_this_numba():
    assert [n for n in cache.NEEDS if not patches._resolves(n)] == []


def test_the_names_the_kernels_decorators_rely_on_are_in_this_numba():
    assert [n for n in jit.NEEDS if not patches._resolves(n)] == []


def test_the_names_the_blocks_thread_count_relies_on_are_in_this_numba():
    from vrender.renderer.runtime import blocks

    assert [n for n in blocks.NEEDS if not patches._resolves(n)] == []


def _called_with_constants(replaced: bool) -> int:
    """How many signatures a helper called with three different constants compiles."""
    import numba
    import numpy as np

    helper = numba.njit(lambda out, pos, value, nbits: pos + value + nbits + len(out))
    if replaced:
        jit._typed_without_literals(helper)

    @numba.njit
    def caller(out):
        return helper(out, 0, 1, 2) + helper(out, 3, 4, 5) + helper(out, len(out), 6, 7)

    assert caller(np.zeros(3)) == (0 + 1 + 2 + 3) + (3 + 4 + 5 + 3) + (3 + 6 + 7 + 3)
    return len(helper.signatures)


def test_a_kernel_called_with_constants_is_compiled_once():
    """numba compiles a helper once per constant it is called with; the kernels'
    decorators make that one signature. Should numba stop doing so, the first assertion
    fails and the replacement can go."""
    assert _called_with_constants(replaced=False) > 1
    assert _called_with_constants(replaced=True) == 1


def _slice_error(replaced: bool) -> tuple[str, list]:
    """The message of a slice assigned an array of another shape, and the functions numba
    compiled for the kernel that does it."""
    import numba
    import numpy as np
    def assign(a, b):
        a[1:] = b

    kernel = numba.njit(assign)
    if replaced:
        jit._slice_errors_unformatted(kernel)
    with compiled() as names:
        with pytest.raises(ValueError) as raised:
            kernel(np.zeros((3, 2, 2)), np.ones((4, 2, 2)))
    return str(raised.value), names


def test_a_kernel_s_slice_error_compiles_no_message_formatting():
    """numba formats the shapes into the message with string functions it compiles in every
    process (seconds); the kernels' decorators raise its plain message. Should numba stop
    formatting, the last assertion fails and the replacement can go."""
    message, compiled = _slice_error(replaced=True)
    assert message == jit.SLICE_SHAPES_DIFFER
    assert compiled == ["_slice_error.<locals>.assign"]
    assert all(k._compiler.compile.__name__ == "compile_unformatted" for k in jit.KERNELS)
    message, _ = _slice_error(replaced=False)
    assert message == "cannot assign slice of shape (2, 2, 2) from input of shape (4, 2, 2)"


def test_kernels_are_compiled_for_the_named_baseline_on_this_machine():
    """This machine (an x86-64 with AVX2, FMA, BMI2) compiles for x86-64-v3, and the
    code generator's target, which keys every kernel, says so."""
    from numba.core import registry

    if cache.HOST_REASON:
        pytest.skip(f"kernels compiled for this machine's CPU: {cache.HOST_REASON}")
    assert cache.target() == "x86-64-v3"
    assert registry.cpu_target.target_context.codegen().magic_tuple()[1] == "x86-64-v3"
    assert "x86-64-v3" in cache.tag() and "numba" in cache.tag() and "llvmlite" in cache.tag()


def test_a_cpu_without_the_baseline_s_features_compiles_for_itself_and_says_so():
    code = ("from vrender.renderer.runtime import cache\n"
            "cache._host_features = lambda: frozenset({'sse2', 'avx'})\n"
            "from vrender.renderer.runtime import jit, firstrun\n"
            "import llvmlite.binding as ll\n"
            "print(jit.TARGET == ll.get_host_cpu_name(), cache.HOST_REASON)\n"
            "print(firstrun.message())\n")
    first, notice = fresh_python(code)
    assert first.startswith("True this CPU lacks avx2")
    assert "for this CPU only, not x86-64-v3: this CPU lacks avx2" in notice


def test_a_source_s_key_is_its_content_and_its_imports_not_its_time(tmp_path):
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "a.py").write_text("from .c import y\nfrom .b import x\n"
                                           "from . import (  # a comment\n    d,\n)\n")
    (tmp_path / "pkg" / "b.py").write_text("x = 1\n")
    (tmp_path / "pkg" / "c.py").write_text("y = 1\n")
    (tmp_path / "pkg" / "d.py").write_text("z = 1\n")
    a = str(tmp_path / "pkg" / "a.py")
    first = cache.source_digest(a)
    os.utime(a, (time.time() + 100, time.time() + 100))
    cache.source_digest.cache_clear()
    cache._file_facts.cache_clear()
    assert cache.source_digest(a) == first
    for name in ("b", "c", "d"):           # what a imports changed, each in turn
        (tmp_path / "pkg" / f"{name}.py").write_text("changed = 2\n")
        cache.source_digest.cache_clear()
        cache._file_facts.cache_clear()
        assert cache.source_digest(a) != first, name
        first = cache.source_digest(a)
    # a kernel module's digest covers the runtime that compiles and caches it
    raster = os.path.join(os.path.dirname(cache.__file__), "..", "stages", "raster.py")
    assert {"jit.py", "cache.py", "blocks.py", "firstrun.py"} <= {
        os.path.basename(p) for p in cache.source_files(raster)}
    moved = tmp_path / "elsewhere"
    shutil.copytree(tmp_path / "pkg", moved)
    cache.source_digest.cache_clear()
    cache._file_facts.cache_clear()
    assert cache.source_digest(str(moved / "a.py")) == cache.source_digest(a)


@pytest.mark.slow
def test_the_cache_survives_being_copied_elsewhere_and_the_sources_touched(tmp_path):
    """A package with its compiled kernels, copied to another folder under another HOME,
    its sources touched (same content), renders the house without compiling, to the same
    bytes."""
    first = site_with_cache(tmp_path / "first")
    render_house(first, tmp_path / "first.png", clean_env(tmp_path / "home1"))
    assert kernel_files(first)
    moved = tmp_path / "moved" / "deeper"
    shutil.copytree(first, moved)
    later = time.time() + 3600
    for py in moved.rglob("*.py"):
        os.utime(py, (later, later))
    said = render_house(moved, tmp_path / "moved.png", clean_env(tmp_path / "home2"))
    assert said == "", said
    assert (tmp_path / "moved.png").read_bytes() == (tmp_path / "first.png").read_bytes()
    assert not (tmp_path / "home2" / ".cache").exists()


def _damage(files: list) -> list:
    """Four kinds of damage, one file each: cut short, a flipped byte, a payload (with its
    digest) that another numba pickled and this one cannot read, and another key's code."""
    cut, flipped, foreign, swapped = files[:4]
    data = cut.read_bytes()
    cut.write_bytes(data[:len(data) // 2])
    data = bytearray(flipped.read_bytes())
    data[len(data) // 2] ^= 0xFF
    flipped.write_bytes(bytes(data))
    cache.write_whole(str(foreign), b"\x80\x05not a pickle numba wrote")
    stored, payload = pickle.loads(cache.read_whole(str(swapped)))
    cache.write_whole(str(swapped), pickle.dumps(("another key", payload)))
    return [cut, flipped, foreign, swapped]


@pytest.mark.slow
def test_a_damaged_cache_is_compiled_again_to_the_same_bytes(tmp_path):
    site = site_with_cache(tmp_path / "site")
    env = clean_env(tmp_path / "home")
    render_house(site, tmp_path / "before.png", env)
    files = files_the_house_loads(site, env)
    assert len(files) >= 4
    nrt = next((site / "vrender/renderer/compiled").rglob("nrt-*.bin"))
    nrt.write_bytes(nrt.read_bytes()[:100])
    damaged = _damage(files)
    said = render_house(site, tmp_path / "after.png", env)
    assert said.count(COMPILING) == 1, said
    assert (tmp_path / "after.png").read_bytes() == (tmp_path / "before.png").read_bytes()
    # compiled again and kept: the next run loads every one of them
    assert all(cache.read_whole(str(f)) is not None for f in damaged + [nrt])
    assert render_house(site, tmp_path / "again.png", env) == ""


@pytest.mark.slow
def test_a_cache_of_another_numba_is_not_read(tmp_path):
    """The folder of each numba and llvmlite version is its own: kernels filed under
    another numba's version are never loaded, whatever they hold."""
    site = site_with_cache(tmp_path / "site")
    env = clean_env(tmp_path / "home")
    render_house(site, tmp_path / "before.png", env)
    compiled = site / "vrender/renderer/compiled"
    (ours,) = [d for d in compiled.iterdir() if d.name == cache.tag()]
    other = compiled / ours.name.replace(f"numba{__import__('numba').__version__}",
                                         "numba0.67.0")
    ours.rename(other)
    for f in other.rglob("*.nbc"):        # garbage in the other numba's folder
        cache.write_whole(str(f), b"garbage")
    said = render_house(site, tmp_path / "after.png", env)
    assert said.count(COMPILING) == 1, said
    assert (tmp_path / "after.png").read_bytes() == (tmp_path / "before.png").read_bytes()


@pytest.mark.slow
def test_a_wheel_carries_its_kernels_into_a_fresh_environment(tmp_path):
    """`pip wheel .` builds a wheel holding the compiled kernels (in pip's isolated build
    environment, which resolves the numba and llvmlite pinned in pyproject.toml; the
    checkout's kernels for the same sources are loaded there, none compiled again);
    installed into a fresh venv with a fresh HOME, its first `render house` compiles
    nothing and draws the README's picture."""
    # the checkout's kernels complete for its sources (quick when they are)
    warm = subprocess.run([sys.executable, "-m", "vrender.cli.main", "warmup"],
                          capture_output=True, text=True, timeout=1800, cwd=tmp_path,
                          env=without_our_settings())
    assert warm.returncode == 0, warm.stderr
    checkout = {p.relative_to(ROOT / "renderer").as_posix()
                for p in (ROOT / "renderer" / "compiled" / cache.tag()).rglob("*.nbc")}
    wheels = tmp_path / "wheels"
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                            str(wheels), str(ROOT)],
                           capture_output=True, text=True, timeout=1800,
                           env=without_our_settings())
    assert build.returncode == 0, build.stderr
    (wheel,) = wheels.glob("vrender-*.whl")
    import zipfile

    names = zipfile.ZipFile(wheel).namelist()
    kernels = {n.removeprefix("vrender/renderer/") for n in names if n.endswith(".nbc")}
    assert kernels and all(n.startswith("vrender/renderer/compiled/" + cache.tag() + "/")
                           for n in names if n.endswith((".nbc", ".bin")))
    # the build loaded the checkout's kernels: it compiled none of its own
    assert kernels <= checkout, sorted(kernels - checkout)[:5]
    assert {n.split("/")[0] for n in names} == {"vrender", wheel.name.split("-")[0] + "-"
                                                + wheel.name.split("-")[1] + ".dist-info"}
    assert not any("__pycache__" in n for n in names)
    venv = tmp_path / "fresh venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    # the dependencies are this venv's (a path in a .pth file: no editable finder of it is
    # run there), vrender is the wheel's alone
    deps = next(Path(p) for p in sys.path if p.endswith("site-packages"))
    site = next((venv / "lib").glob("python3*/site-packages"))
    (site / "deps.pth").write_text(str(deps) + "\n")
    python = venv / "bin" / "python"
    install = subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install",
                              "--no-deps", "-q", str(wheel)], capture_output=True, text=True,
                             timeout=600)
    assert install.returncode == 0, install.stderr
    env = clean_env(tmp_path / "home")
    work = tmp_path / "work"
    work.mkdir()
    where = subprocess.run([str(python), "-c", "import vrender; print(vrender.__file__)"],
                           env=env, capture_output=True, text=True, cwd=work)
    assert where.stdout.startswith(str(site)), where.stdout + where.stderr
    first = subprocess.run([str(venv / "bin" / "render"), "house", "-o", "house.png"],
                           env=env, capture_output=True, text=True, cwd=work, timeout=600)
    assert first.returncode == 0, first.stderr
    assert first.stderr == "", first.stderr
    assert (work / "house.png").read_bytes() == (ROOT / "docs" / "house.png").read_bytes()
    assert not (tmp_path / "home" / ".cache").exists()


def test_the_target_survives_numba_reading_its_environment_again():
    """A script that sets a NUMBA_ variable after importing vrender makes numba process its
    environment again before its next compilation; the kernels' target stays."""
    code = ("import os\n"
            "from vrender.renderer.runtime import jit, cache\n"
            "from numba.core import config\n"
            "os.environ['NUMBA_OPT'] = '3'\n"
            "config.reload_config()\n"
            "print(cache.target())\n")
    assert fresh_python(code) == [jit.TARGET if cache.HOST_REASON else "x86-64-v3"]

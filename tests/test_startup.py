"""Start-up: commands that draw nothing load no numba, a render imports only the stages it
runs, the first compilation is announced once, and `render warmup` lists every kernel."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from vrender.cli.main import main
from vrender.renderer.runtime import firstrun, jit

RENDER = Path(sys.executable).with_name("render")

#: the modules of the object-space backends, the vector outputs and the 3D exporters, and
#: the libraries a PNG of a built-in scene does not need (PNG is written by export/png.py)
NOT_FOR_A_PNG = ("vrender.renderer.hsr.bsp", "vrender.renderer.hsr.depthsort",
                 "vrender.renderer.hsr.fragments", "vrender.renderer.export.svg",
                 "vrender.renderer.export.pdf", "vrender.renderer.export.swf",
                 "vrender.renderer.export.vrml", "vrender.renderer.export.x3d",
                 "vrender.renderer.export.animated", "trimesh", "PIL")


def modules_after(tmp_path, *argv):
    """The modules a fresh interpreter has imported once `render ARGV` has run, and its exit
    status."""
    out = tmp_path / "modules.json"
    code = ("import json, sys\n"
            "from vrender.cli.main import main\n"
            f"code = main({list(argv)!r})\n"
            f"json.dump([code, sorted(sys.modules)], open({str(out)!r}, 'w'))\n")
    subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                   check=True)
    status, modules = json.loads(out.read_text())
    return status, set(modules)


@pytest.mark.parametrize("argv", [
    ["--help"], ["--version"], ["views"], ["views", "--json"], ["info", "--help"],
    ["warmup", "--help"], ["house", "--bogus", "-o", "x.png"],
    ["house", "-o", "x.png", "--size", "0x0"], ["house", "-o", "x.png", "--view", "nowhere"],
    ["house", "-o", "x.unknown"],
], ids=lambda a: " ".join(a))
def test_commands_that_draw_nothing_load_no_numba(tmp_path, argv):
    status, modules = modules_after(tmp_path, *argv)
    assert status in (0, 2)
    assert "numba" not in modules and "vrender.renderer.runtime.jit" not in modules
    assert not any(m.startswith("llvmlite") for m in modules)


def test_a_png_z_buffer_render_imports_no_other_backend_or_exporter(tmp_path):
    status, modules = modules_after(tmp_path, "house", "-o", "house.png")
    assert status == 0 and (tmp_path / "house.png").stat().st_size > 0
    assert "vrender.renderer.stages.raster" in modules and "vrender.renderer.export.png" in modules
    assert sorted(m for m in NOT_FOR_A_PNG if m in modules) == []


def test_an_svg_render_imports_its_backend_and_exporter_only(tmp_path):
    status, modules = modules_after(tmp_path, "house", "-o", "house.svg")
    assert status == 0
    assert {"vrender.renderer.hsr.depthsort", "vrender.renderer.export.svg"} <= modules
    assert "vrender.renderer.hsr.bsp" not in modules
    assert "vrender.renderer.export.pdf" not in modules


def test_the_first_compilation_in_a_process_is_announced_once(tmp_path, monkeypatch):
    import numba

    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))   # nothing cached yet
    heard = []
    firstrun.notify(heard.append)
    try:
        @jit.kernel
        def twice(x):
            return 2 * x

        @jit.kernel
        def thrice(x):
            return 3 * x

        assert twice(2) == 4 and twice(2.5) == 5.0 and thrice(1) == 3
    finally:
        firstrun.notify(None)
    assert heard == ["test_the_first_compilation_in_a_process_is_announced_once.<locals>.twice"]


def test_nothing_is_announced_without_a_listener_or_for_numba_s_own_functions():
    import numba

    heard = []
    firstrun.notify(None)

    @jit.kernel
    def unheard(x):
        return x + 1

    assert unheard(1) == 2
    firstrun.notify(heard.append)
    try:
        @numba.njit
        def not_ours(x):
            return x - 1

        assert not_ours(1) == 0 and unheard(2) == 3
    finally:
        firstrun.notify(None)
    assert heard == []


def test_the_notice_names_the_measured_first_run_and_the_warmup():
    for backend, seconds in firstrun.FIRST_RUN_SECONDS.items():
        text = firstrun.message(backend)
        assert f"about {seconds} s, once" in text and "render warmup" in text


def test_a_render_whose_kernels_are_cached_says_nothing(tmp_path):
    out = tmp_path / "house.png"
    subprocess.run([str(RENDER), "house", "-o", str(out)], check=True, capture_output=True)
    p = subprocess.run([str(RENDER), "house", "-o", str(out)], capture_output=True, text=True)
    assert p.returncode == 0 and p.stderr == ""


def test_warmup_list_shows_every_kernel_with_its_kind(capfd):
    assert main(["warmup", "--list", "--json"]) == 0
    table = json.loads(capfd.readouterr().out)
    assert len(table) == len(jit.KERNELS) and len(table) > 50
    names = {f"{k['module']}.{k['name']}" for k in table}
    assert "renderer.stages.raster._raster" in names
    assert {"renderer.hsr.bsp", "renderer.hsr.depthsort", "renderer.shading.texture",
            "renderer.load.polygons"} <= {k["module"] for k in table}
    assert {k["kind"] for k in table} == {"serial", "items", "inline"}
    for k in table:
        assert k["cached"] is None or k["cached"] >= 0


def test_warmup_list_counts_in_words(capfd):
    assert main(["warmup", "--list"]) == 0
    last = capfd.readouterr().out.strip().splitlines()[-1]
    assert last.startswith(f"{len(jit.KERNELS)} kernels: ") and "inlined" in last


@pytest.mark.parametrize("name", ["house.wrl", "house.x3d"])
def test_a_scene_output_which_has_no_backend_renders(tmp_path, name):
    assert main(["house", "-o", str(tmp_path / name)]) == 0
    assert (tmp_path / name).stat().st_size > 0


def test_the_render_process_ends_with_its_status_and_its_whole_output(tmp_path):
    """The command skips the interpreter's teardown at its end: what it wrote to a pipe is
    complete, and a failure still exits 1 with its one line."""
    from PIL import Image
    import io

    p = subprocess.run([str(RENDER), "house", "--size", "64x48", "--format", "png", "-o", "-"],
                       capture_output=True, timeout=300)
    assert p.returncode == 0, p.stderr
    subprocess.run([str(RENDER), "house", "--size", "64x48", "-o", str(tmp_path / "h.png")],
                   check=True, capture_output=True, timeout=300)
    assert p.stdout == (tmp_path / "h.png").read_bytes()
    assert Image.open(io.BytesIO(p.stdout)).size == (64, 48)
    bad = subprocess.run([str(RENDER), "no-such-scene", "-o", str(tmp_path / "x.png")],
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 1 and len(bad.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x.png").exists()


def test_warmup_writes_the_bytecode_of_every_module():
    import importlib.util
    import os
    import pkgutil

    import vrender.renderer
    from vrender.renderer.jobs.warmup import byte_compile

    assert byte_compile() == []
    for info in pkgutil.walk_packages(vrender.renderer.__path__, "vrender.renderer."):
        source = importlib.util.find_spec(info.name).origin
        assert os.path.exists(importlib.util.cache_from_source(source)), info.name


def test_warmup_runs_every_exercise_once_with_the_ones_sharing_kernels_together():
    """The pool's tasks hold every exercise once; each group of ``TOGETHER`` (exercises
    that compile kernels in common) is one task, in its order, and the first task, which
    starts beside the shared kernels' exercise, is the SVG export's."""
    from vrender.renderer.jobs import warmup

    labels = [ex.label for ex in warmup.EXERCISES]
    grouped = [label for group in warmup.TOGETHER for label in group]
    assert set(grouped) <= set(labels) and len(grouped) == len(set(grouped))
    shares = warmup.tasks()
    assert sorted(ex.label for share in shares for ex in share) == sorted(labels)
    for group in warmup.TOGETHER:
        assert [[ex.label for ex in share] for share in shares].count(list(group)) == 1
    assert shares[0][0].label == "house, SVG fragments"
    assert warmup.COMMON.label not in labels


def test_the_jit_engine_says_which_symbols_are_defined_as_numba_does():
    """Symbols of loaded code are looked up in the engine when asked (renderer/runtime/jit.py):
    every symbol a kernel's module defines is found (but its own constants, which nobody
    asks for by name), one it only declares or that nothing defines is not."""
    import llvmlite.binding as ll
    import numpy as np

    from vrender.renderer.kernels import geometry

    geometry.point_box(np.zeros((4, 3)))
    library = next(iter(geometry._point_ranges.overloads.values())).library
    assert getattr(library, "_bitcode_to_link", None) is not None, "parsed at its load"
    module = library._get_module_for_linking()
    assert library._get_module_for_linking() is module
    engine = library._codegen._engine
    own = {ll.Linkage.private, ll.Linkage.internal}
    defined = {f.name for f in module.functions if not f.is_declaration} | {
        g.name for g in module.global_variables if not g.is_declaration and g.linkage not in own}
    declared = {f.name for f in module.functions if f.is_declaration} - defined
    assert defined and all(engine.is_symbol_defined(name) for name in defined)
    assert not any(engine.is_symbol_defined(name) for name in declared
                   if not name.startswith("NRT_") and not name.startswith("numba_"))
    assert not engine.is_symbol_defined("no_such_symbol_in_any_module")


#: `render house` with the runtime's machine code kept at argv[1]; with argv[2] "must-load",
#: compiling the runtime fails the process, so that only a load from the file can succeed
RUNTIME_FROM = """
import sys
from vrender.renderer.runtime import patches as jit
jit._runtime_paths = lambda codegen: ([sys.argv[1]], sys.argv[1])
if sys.argv[2] == "must-load":
    def refuse(ctx):
        raise SystemExit("the runtime was compiled, not loaded")
    jit._compile_runtime = refuse
from vrender.cli.main import main
sys.exit(main(["house", "--size", "64x48", "-o", sys.argv[3]]))
"""


def render_with_runtime(tmp_path, kept, mode, name):
    p = subprocess.run([sys.executable, "-c", RUNTIME_FROM, str(kept), mode,
                        str(tmp_path / name)], capture_output=True, text=True, timeout=300)
    return p.returncode, p.stderr, tmp_path / name


def test_numba_s_runtime_is_compiled_once_then_loaded_with_the_same_picture(tmp_path):
    """numba's runtime functions are kept as machine code beside the kernels: the first
    process compiles and keeps them whole, a later one loads them and draws the same bytes."""
    kept = tmp_path / "cache" / "nrt.bin"
    kept.parent.mkdir()
    status, err, first = render_with_runtime(tmp_path, kept, "may-compile", "first.png")
    assert status == 0, err
    assert kept.stat().st_size > 1000 and not list(kept.parent.glob("*.tmp"))
    status, err, second = render_with_runtime(tmp_path, kept, "must-load", "second.png")
    assert status == 0, err
    reference = tmp_path / "reference.png"
    assert main(["house", "--size", "64x48", "-o", str(reference)]) == 0
    assert first.read_bytes() == second.read_bytes() == reference.read_bytes()


@pytest.mark.parametrize("damage", ["flipped byte", "cut short", "empty", "not ours"])
def test_a_damaged_runtime_file_is_compiled_again_and_replaced(tmp_path, damage):
    kept = tmp_path / "nrt.bin"
    status, err, good = render_with_runtime(tmp_path, kept, "may-compile", "good.png")
    assert status == 0, err
    data = kept.read_bytes()
    kept.write_bytes({"flipped byte": data[:-7] + bytes([data[-7] ^ 0x40]) + data[-6:],
                      "cut short": data[:len(data) // 2],
                      "empty": b"",
                      "not ours": b"\x00" * 32 + b"not a pickle"}[damage])
    assert render_with_runtime(tmp_path, kept, "must-load", "refused.png")[0] != 0
    status, err, again = render_with_runtime(tmp_path, kept, "may-compile", "again.png")
    assert status == 0, err
    assert again.read_bytes() == good.read_bytes()
    status, err, loaded = render_with_runtime(tmp_path, kept, "must-load", "loaded.png")
    assert status == 0, err
    assert loaded.read_bytes() == good.read_bytes()


def test_a_runtime_file_that_cannot_be_written_leaves_the_render_as_it_is(tmp_path):
    kept = tmp_path / "no-such-folder" / "nrt.bin"
    status, err, picture = render_with_runtime(tmp_path, kept, "may-compile", "p.png")
    assert status == 0, err
    assert not kept.parent.exists()
    reference = tmp_path / "reference.png"
    assert main(["house", "--size", "64x48", "-o", str(reference)]) == 0
    assert picture.read_bytes() == reference.read_bytes()


def test_cached_kernels_load_without_importing_numba_s_array_implementations(tmp_path):
    """The environments of numba's own functions in cached code are rebuilt without their
    modules (renderer/runtime/jit.py): a whole render imports neither, and draws the same picture as
    when numba rebuilds them by importing."""
    status, modules = modules_after(tmp_path, "house", "--size", "64x48", "-o", "new.png")
    assert status == 0
    assert not {"numba.np.arraymath", "numba.np.arrayobj"} & modules
    code = ("import sys\n"
            "from numba.core import environment\n"
            "rebuild = environment._rebuild_env\n"
            "import vrender; vrender.tune_process()\n"
            "import vrender.renderer.runtime.jit\n"
            "environment._rebuild_env = rebuild\n"
            "from vrender.cli.main import main\n"
            "sys.exit(main(['house', '--size', '64x48', '-o', 'old.png']))\n")
    subprocess.run([sys.executable, "-c", code], cwd=tmp_path, check=True, timeout=300,
                   capture_output=True)
    assert (tmp_path / "new.png").read_bytes() == (tmp_path / "old.png").read_bytes()


def test_other_environments_are_rebuilt_as_numba_rebuilds_them():
    """Only an environment of a numba module not imported yet, with no constants, is rebuilt
    without its module; one of our modules, or one with constants, gets the module's
    globals."""
    import pickle

    from numba.core import environment

    from vrender.renderer.kernels import geometry

    ours = environment._rebuild_env("vrender.renderer.kernels.geometry", [], "test-env-ours")
    assert ours.globals is geometry.__dict__
    held = environment._rebuild_env("numba.tests.no_such_module_x", [], "test-env-numba")
    assert held.globals == {"__name__": "numba.tests.no_such_module_x"}
    assert held.can_cache() and pickle.loads(pickle.dumps(held)) is held
    # pickled as numba pickles it: a reference to numba's function by its name
    assert b"numba.core.environment" in pickle.dumps(held, protocol=0)
    with pytest.raises(ImportError):
        environment._rebuild_env("numba.tests.no_such_module_y", [1.5], "test-env-consts")


ARRAY_TYPES = r"""
import json, sys
import numpy as np
import vrender; vrender.tune_process()
import vrender.renderer.runtime.jit
from numba.core import errors
from numba.core.typing import typeof

base = np.arange(2 * 3 * 4 * 5, dtype=np.float64).reshape(2, 3, 4, 5)
arrays = [np.zeros(0), np.zeros(7, np.uint8), np.ones((3, 4), np.int32), np.ones((3, 4)).T,
          base, base[:, ::2], base[..., 1], np.asfortranarray(base),
          np.zeros(5, np.complex128), np.zeros(3, np.bool_), np.zeros((), np.int64),
          np.zeros(4, [("x", np.float32), ("y", np.int16)])]
frozen = [a.copy(order="K") for a in arrays]
for a in frozen:
    a.flags.writeable = False
arrays += frozen
def types_of():
    return [str(typeof.typeof(a, typeof.Purpose.argument)) for a in arrays]
try:
    typeof.typeof(np.zeros(2, "V4"), typeof.Purpose.argument)
    unsupported = None
except errors.NumbaValueError as e:
    unsupported = str(e)
ours = types_of()
had_ma = "numpy.ma" in sys.modules
import numpy.ma
numba_s = [str(typeof._typeof_ndarray(a, typeof.Purpose.argument)) for a in arrays]
try:
    typeof.typeof(np.ma.masked_array([1.0, 2.0]), typeof.Purpose.argument)
    masked = None
except errors.NumbaTypeError as e:
    masked = str(e)
print(json.dumps([had_ma, ours, numba_s, types_of(), unsupported, masked]))
"""


def test_arrays_are_typed_as_numba_types_them_without_importing_numpy_ma():
    """numba's type of an array asks whether it is a masked array, which imports numpy.ma
    for every command (renderer/runtime/patches.py). Before numpy.ma is imported, every
    array gets the type numba gives it: dtype, dimensions, layout and read-only flag, and
    an unsupported dtype the same error; after, masked arrays are refused as numba refuses
    them."""
    p = subprocess.run([sys.executable, "-c", ARRAY_TYPES], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    had_ma, ours, numba_s, after, unsupported, masked = json.loads(p.stdout)
    assert not had_ma
    assert ours == numba_s == after
    assert {"readonly array(float64, 4d, F)", "array(float64, 4d, A)",
            "array(float64, 2d, F)"} <= set(ours)
    assert unsupported and "Unsupported array dtype" in unsupported
    assert masked and "MaskedArray" in masked


def test_a_render_does_not_import_numpy_ma(tmp_path):
    status, modules = modules_after(tmp_path, "house", "--size", "64x48", "-o", "h.png")
    assert status == 0
    assert "numpy.ma" not in modules


LINKED = """
import numpy as np
import vrender
from vrender.renderer.runtime.jit import kernel

vrender.tune_process()  # the loading replacements, as the render command has them

@kernel
def step(x):
    return 3 * x + 1
"""


def test_a_kernel_compiled_after_cached_code_loads_links_against_it(tmp_path):
    """Cached code is loaded without its bitcode parsed (renderer/runtime/patches.py); a compilation
    that calls it afterwards in the same process parses and links it, and runs right."""
    (tmp_path / "linked_steps.py").write_text(LINKED)
    use = ("import sys, numba\n"
           "sys.path.insert(0, sys.argv[1])\n"
           "from linked_steps import step\n"
           "assert step(2) == 7\n"
           "library = next(iter(step.overloads.values())).library\n"
           "print(getattr(library, '_bitcode_to_link', None) is not None)\n"
           "@numba.njit\n"
           "def twice(x):\n"
           "    return step(step(x))\n"
           "assert twice(2) == 22, twice(2)\n"
           "print(library._shared_module is not None)\n")
    env = dict(__import__("os").environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    runs = [subprocess.run([sys.executable, "-c", use, str(tmp_path)], env=env,
                           capture_output=True, text=True, timeout=300) for _ in range(2)]
    assert all(p.returncode == 0 for p in runs), [p.stderr for p in runs]
    # compiled the first time (nothing to load), loaded unparsed the second, then linked
    assert runs[0].stdout.split() == ["False", "True"]
    assert runs[1].stdout.split() == ["True", "True"]


def test_numba_s_llvm_lock_events_are_back_once_cached_code_has_loaded(tmp_path):
    """Cached code loads without numba's event around each call into LLVM; the events are
    back afterwards, for the timings numba reports of a compilation."""
    import numba
    from llvmlite.binding import ffi
    from numba.core import event

    held = list(ffi.lib._lock._cblist)
    assert held, "numba registers its lock callbacks on import"
    assert main(["house", "--size", "64x48", "-o", str(tmp_path / "h.png")]) == 0
    assert ffi.lib._lock._cblist == held

    @numba.njit
    def fresh(x):
        return x + 1

    with event.install_recorder("numba:llvm_lock") as recorder:
        assert fresh(1) == 2
    assert recorder.buffer

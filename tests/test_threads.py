"""The picture does not depend on the number of threads: the same renders in two fresh
processes, one with NUMBA_NUM_THREADS=1 and one with 2, give the same bytes.

Every parallel kernel of a z-buffer frame is on the way (view, cull's chunked compaction,
the raster's row blocks, the flat picture's seen faces, Gouraud and Phong resolves), on a
closed mesh with culling and on a deep soup of overlapping, interpenetrating and exactly
coincident triangles (where the drawing order decides depth ties); and the visible
fragments of a vector picture.
"""
import json
import os
import subprocess
import sys

import pytest

SCRIPT = r"""
import hashlib, json, sys
import numpy as np
import vrender
from vrender.renderer.model.scene import make_scene

out = {}
house = vrender.load("house")
for shading in ("flat", "gouraud", "phong"):
    pic = vrender.render(house, shading=shading, size=(320, 240))
    out["house-" + shading] = hashlib.sha256(np.ascontiguousarray(pic).tobytes()).hexdigest()

rng = np.random.default_rng(13)
n = 3000
centres = rng.uniform(-1, 1, (n, 1, 3))
corners = (centres + 0.4 * rng.normal(size=(n, 3, 3))).reshape(-1, 3)
# the last 500 triangles repeat earlier ones exactly: depth ties at every pixel they cover
corners = np.concatenate([corners, corners[:1500]])
colours = rng.uniform(0.2, 1.0, (len(corners), 3))
m = len(corners) // 3
soup = make_scene("soup", corners, np.arange(0, 3 * m + 1, 3), np.arange(3 * m),
                  vertex_colors=colours)
for shading in ("flat", "gouraud"):
    pic = vrender.render(soup, shading=shading, size=(400, 300), cull=False, edges=False)
    out["soup-" + shading] = hashlib.sha256(np.ascontiguousarray(pic).tobytes()).hexdigest()
# visible fragments of a self-occluding torus: the polygons' rests are cut by runs of
# polygons on the threads
from vrender.renderer import pipeline
from vrender.renderer.options import render_options
torus = vrender.load("torus")
for view in ("isometric", "cabinet"):
    data, _ = pipeline.export(torus, render_options(format="svg", view=view, size=(320, 240)))
    out["torus-svg-" + view] = hashlib.sha256(data).hexdigest()
print(json.dumps(out))
"""


def _digests(threads: int) -> dict:
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    p = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True,
                       env=env, timeout=600)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def digests():
    return {k: _digests(k) for k in (1, 2)}


def test_one_and_two_threads_give_the_same_pictures(digests):
    assert digests[1] == digests[2]


def test_every_render_of_the_comparison_ran(digests):
    assert sorted(digests[1]) == ["house-flat", "house-gouraud", "house-phong", "soup-flat",
                                  "soup-gouraud", "torus-svg-cabinet", "torus-svg-isometric"]


def test_the_threads_option_sets_the_count_for_the_render_only_and_changes_no_byte():
    """``--threads`` (the API's ``threads=``) replaces NUMBA_NUM_THREADS for one render: the
    kernels run on that many threads, the caller's count is back afterwards, and the
    picture is the same as with every thread."""
    import numba
    import numpy as np

    import vrender
    from vrender.renderer import pipeline
    from vrender.renderer.options import render_options

    seen = []
    hook = lambda flow, stage: seen.append(numba.get_num_threads())  # noqa: E731
    pipeline.STAGE_HOOKS.append(hook)
    try:
        before = numba.get_num_threads()
        house = vrender.load("house")
        one = vrender.render(house, shading="gouraud", size=(320, 240), threads=1)
        assert set(seen) == {1}
        assert numba.get_num_threads() == before
        every = vrender.render(house, shading="gouraud", size=(320, 240))
        assert np.array_equal(one, every)
        data, _ = pipeline.export(vrender.load("torus"),
                                  render_options(format="svg", size=(320, 240), threads=1))
        again, _ = pipeline.export(vrender.load("torus"),
                                   render_options(format="svg", size=(320, 240)))
        assert data == again
    finally:
        pipeline.STAGE_HOOKS.remove(hook)


def test_a_batch_output_is_not_made_from_its_thread_count():
    from vrender.renderer.jobs.state import job_key
    from vrender.renderer.options import render_options

    assert job_key("house", render_options(threads=1)) == job_key("house", render_options())
    assert job_key("house", render_options(ssaa=2)) != job_key("house", render_options())


def test_blocks_of_items_are_unsigned_cover_the_items_and_do_not_depend_on_threads():
    """``over_items`` hands each block its bounds as np.uintp (a kernel's loop index is then
    unsigned), the blocks cover 0..n in order, and they are the same on any thread count."""
    import numpy as np

    from vrender.renderer.runtime.blocks import over_items
    from vrender.renderer.runtime.jit import thread_count

    def seen(lo, hi):
        assert type(lo) is np.uintp and type(hi) is np.uintp
        return int(lo), int(hi)

    for n in (0, 1, 4095, 4096, 100_000, 10_000_000):
        with thread_count(1):
            one = over_items(seen, n)
        every = over_items(seen, n)
        assert one == every
        assert one[0][0] == 0 and one[-1][1] == n
        assert all(a[1] == b[0] for a, b in zip(one, one[1:]))


def test_each_block_of_items_gets_working_memory_of_its_own():
    """``over_items(..., scratch=)`` makes the working memory for each block and passes it
    before the bounds: no two blocks (on any thread) share it."""
    import numpy as np

    from vrender.renderer.runtime.blocks import over_items

    made = []

    def scratch():
        made.append(np.zeros(2))
        return (made[-1],)

    def block(acc, lo, hi):
        acc[0] += 1
        acc[1] = hi - lo
        return id(acc), int(lo), int(hi)

    ran = over_items(block, 100_000, scratch=scratch)
    assert len(made) == len(ran) > 1
    assert len({r[0] for r in ran}) == len(ran)
    assert all(a[0] == 1 for a in made) and sum(a[1] for a in made) == 100_000


def test_no_kernel_is_compiled_with_numba_s_parallel_loops():
    """Every loop runs over the render's blocks: numba's ``parallel=True`` costs three to
    four times a serial kernel's compile (renderer/runtime/jit.py)."""
    from vrender.renderer.jobs.warmup import kernel_modules
    from vrender.renderer.runtime import jit

    kernel_modules()
    assert len(jit.KERNELS) > 100
    assert [k.py_func.__qualname__ for k in jit.KERNELS if k.targetoptions.get("parallel")] == []


def test_a_render_starts_none_of_numba_s_own_threads(tmp_path):
    """No kernel has numba's parallel loops, so a render (its blocks on two threads) reads
    the thread count without starting numba's threading layer; ``--threads`` still sets it."""
    script = ("import sys\n"
              "from vrender.cli.main import main\n"
              "code = main(['house', '--size', '64x48', '-o', sys.argv[1]])\n"
              "from numba.np.ufunc import parallel\n"
              "print(code, parallel._is_initialized)\n")
    p = subprocess.run([sys.executable, "-c", script, str(tmp_path / "h.png")],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["0", "False"]


def test_kernels_over_items_count_no_references():
    """An ``items_kernel`` is compiled without numba's reference counting (its ``_nrt``
    option, which numba would refuse loudly were it gone). Culling's decisions compiled as a
    ``kernel`` count references at every polygon, for the arrays its inline steps take (the
    cost ``items_kernel`` exists to avoid: when this numba no longer does, the kind can go);
    as the ``items_kernel`` it is, none."""
    import numba
    import numpy as np

    from vrender.renderer.kernels import geometry
    from vrender.renderer.stages import cull

    def compiled(kind_of):
        options = {k: v for k, v in kind_of.targetoptions.items()
                   if k not in ("nopython", "boundscheck")}
        f = numba.njit(**options)(cull._decide.py_func)
        F = 5
        keep, counts = np.empty(F, np.uint8), np.empty((1, 3), np.int64)
        xyzw = np.random.default_rng(1).normal(size=(3 * F, 4))
        f(xyzw, np.arange(0, 3 * F + 1, 3), np.arange(3 * F), True, np.zeros(0, np.bool_),
          np.zeros(0, np.int64), keep, counts, np.uintp(0), np.uintp(1))
        assert counts[0, 0] + (keep == 0).sum() == F
        return f.inspect_llvm(f.signatures[0])

    assert "NRT_incref" in compiled(geometry._runs), "a kernel's loop counts no references"
    assert "NRT_incref" not in compiled(cull._decide)

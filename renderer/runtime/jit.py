"""The one place numba's flags are chosen: ``kernel``, ``items_kernel`` and
``inline_kernel``.

A kernel over the rows of a picture, over parts that divide the work themselves (the
raster's row owners) or over blocks of faces, vertices or points is serial and ``nogil`` and
runs over the render's own threads (``blocks.py``): a fraction of the compile time numba's
``parallel=True`` costs for the same loop, at the same speed, so no kernel here is compiled
with it (bench/README.md "No parallel=True kernel left"). A block of items comes with
unsigned bounds (``blocks.over_items``): with a signed index numba wraps a negative one
around at each access, and LLVM does not vectorise the loop (bench/README.md "Compiled
kernels that travel, and serial kernels over blocks"), and such a kernel that allocates
nothing is an ``items_kernel``, without reference counting (below).

Every kernel is cached, so that a second run does not pay the JIT: ``cache.py`` keeps the
compiled code under a key of its source's content, numba's version and a named baseline CPU,
so that it travels (numba's own ``cache=True`` is keyed by the file's path and this machine's
CPU). ``fastmath`` stays off: pictures must be reproducible
to the bit, and depth tests must see IEEE comparisons.

Every kernel made here is listed in ``KERNELS`` (``render warmup --list`` shows them), and a
compilation of one of them (a kernel the cache did not hold) is reported to
``renderer/runtime/firstrun.py``, which says so once on the command line.

Importing this module changes nothing for other code in the process: the loading shortcuts
here apply to vrender's own dispatchers only, and the process-wide ones (``patches.py``)
wait for ``vrender.tune_process()``.
"""
import contextlib

import numba
from numba.core import cgutils, event, types
from numba.core.typing import signature
from numba.extending import intrinsic

from . import firstrun
from .cache import KernelCache, choose_target

#: the CPU the kernels are compiled for (cache.py: a named baseline, or this machine's)
TARGET = choose_target()

#: every dispatcher made by the decorators below, in the order their modules were imported
KERNELS: list = []


#: the numba names the per-kernel replacements below rely on (a test fails when one is gone;
#: the loading and caching ones are ``patches.PATCHES`` and ``cache.NEEDS``)
NEEDS = ("numba.core.dispatcher.Dispatcher.enable_caching",  # what sets the ``_cache`` replaced
         "numba.core.dispatcher.Dispatcher.get_call_template",
         "numba.core.types.unliteral",
         "numba.core.dispatcher._FunctionCompiler.compile",
         "numba.np.arrayobj.raise_with_shape_context",
         "numba.core.callconv.CPUCallConv.return_user_exc",
         "numba.core.cgutils.if_unlikely")


def _typed_without_literals(dispatcher) -> None:
    """A call of ``dispatcher`` from another kernel is typed by its arguments' plain types.
    numba types a constant argument (``_put(out, pos, 0, 2)``) as a literal and compiles
    the callee once per constant: twelve signatures of one small helper of the SWF writer.
    No kernel here reads a constant's value at compile time, so one signature serves them."""
    template = dispatcher.get_call_template

    def get_call_template(args, kws):
        return template(tuple(types.unliteral(a) for a in args),
                        {k: types.unliteral(v) for k, v in kws.items()})

    dispatcher.get_call_template = get_call_template


SLICE_SHAPES_DIFFER = "cannot assign slice from input of different size"


@intrinsic
def _slice_shapes_differ(typingctx, src_shapes, index_shape):
    """Raise ``ValueError(SLICE_SHAPES_DIFFER)``: numba's message for a slice assigned an
    array of another shape, as its targets without strings have it."""
    def codegen(context, builder, sig, args):
        with cgutils.if_unlikely(builder, cgutils.true_bit):
            context.call_conv.return_user_exc(builder, ValueError, (SLICE_SHAPES_DIFFER,))
        return context.get_dummy_value()

    return signature(types.none, src_shapes, index_shape), codegen


def _slice_errors_unformatted(dispatcher) -> None:
    """A slice assigned an array of another shape raises ``ValueError`` without the two
    shapes in its message. numba formats that message with its string functions, compiled
    in every process for each number of dimensions met: about 4 s of the first kernel that
    assigns an array to a slice (bench/README.md "The house's compile at a third"). The
    message numba would read is swapped only while one of these kernels compiles, under
    numba's compiler lock, which every compilation holds. A function of numba's own that is
    compiled for one of them meanwhile and assigns a slice keeps the plain message when
    numba reuses it for other code of the process."""
    compiler = dispatcher._compiler
    compile_ = compiler.compile

    def compile_unformatted(args, return_type):
        from numba.core.compiler_lock import global_compiler_lock
        from numba.np import arrayobj

        with global_compiler_lock:
            held = arrayobj.raise_with_shape_context
            arrayobj.raise_with_shape_context = _slice_shapes_differ
            try:
                return compile_(args, return_type)
            finally:
                arrayobj.raise_with_shape_context = held

    compiler.compile = compile_unformatted


def _listed(decorator):
    """``decorator``, which also lists the dispatcher it makes in ``KERNELS``, caches it in
    ``KernelCache``, types its calls without literals and leaves slice errors unformatted."""
    def make(f):
        dispatcher = decorator(f)
        dispatcher._cache = KernelCache(f)
        _typed_without_literals(dispatcher)
        _slice_errors_unformatted(dispatcher)
        KERNELS.append(dispatcher)
        return dispatcher
    return make


@contextlib.contextmanager
def thread_count(threads):
    """Within the block, the kernels run over blocks by this thread use ``threads`` threads
    (at most numba's NUMBA_NUM_THREADS; None: unchanged). The blocks do not depend on the
    count (``blocks.py``), so the results do not either."""
    if threads is None:
        yield
        return
    before = numba.get_num_threads()
    numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    try:
        yield
    finally:
        numba.set_num_threads(before)


kernel = _listed(numba.njit(cache=False, nogil=True, fastmath=False, error_model="numpy"))
# A serial kernel over a block of faces, vertices or points (``blocks.over_items``), or of
# rows given their working memory (``blocks.over_range``'s scratch), that allocates nothing:
# compiled without numba's reference counting. Its loop would otherwise count a reference
# up and down (two atomic operations) for each array an inline step takes, at every item:
# culling's decisions on 1M quads took 1.5x numba's parallel loop's time for it alone, which
# that loop's body does not pay. A kernel made so that allocates or returns an array fails
# to compile, loudly (numba's "NRT required but not enabled").
items_kernel = _listed(numba.njit(cache=False, nogil=True, fastmath=False, error_model="numpy",
                                  _nrt=False))
# The named steps of a long kernel: numba inlines them into their caller before compiling
# it, which saves the call. The arrays a step takes are still reference-counted each time it
# runs, so a step that runs very often must take few arrays or stay written out in its
# caller's loop, as the BSP build's partition of a list (a dozen arrays, once per node) is
# (bench/README.md "Figures behind the code's choices").
inline_kernel = _listed(numba.njit(cache=False, nogil=True, fastmath=False,
                                   error_model="numpy", inline="always"))


class _Compiles(event.Listener):
    """Tells ``firstrun`` when numba compiles one of our kernels (never on a cache hit)."""

    def on_start(self, ev):
        dispatcher = (ev.data or {}).get("dispatcher")
        if dispatcher is not None and any(dispatcher is k for k in KERNELS):
            firstrun.compiling(dispatcher.py_func.__qualname__)

    def on_end(self, ev):
        pass


event.register("numba:compile", _Compiles())


from . import tune  # noqa: E402  (applies the process-wide patches if they were asked for)

tune.numba_imported()

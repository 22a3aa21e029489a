"""The one place numba's flags are chosen: ``kernel``, ``parallel_kernel`` and
``inline_kernel``.

``cache=True`` so that a second run does not pay the JIT: numba keeps the compiled code beside
the module when that folder is writable and falls back to a per-user cache folder otherwise
(``NUMBA_CACHE_DIR`` overrides both). ``fastmath`` stays off: pictures must be reproducible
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
from numba.core import event
from numba.core.runtime import rtsys

from . import firstrun

#: every dispatcher made by the decorators below, in the order their modules were imported
KERNELS: list = []


def _load_without_refresh(dispatcher) -> None:
    """Load ``dispatcher``'s cached code without first refreshing numba's registries.

    numba's cache refreshes the target context before every load: on the first load in a
    process that imports and installs every typing and lowering registry numba has (linear
    algebra, random generators, typed containers...; bench/README.md "Figures behind the
    code's choices"), and loading machine code needs none of it. numba refreshes the
    context itself before anything it compiles or lowers, so only the runtime (NRT), which
    the loaded code allocates through, is started here. Where numba's cache lacks these
    methods the load is
    left as numba does it."""
    cache = getattr(dispatcher, "_cache", None)
    guard = getattr(cache, "_guard_against_spurious_io_errors", None)
    load = getattr(cache, "_load_overload", None)
    if guard is None or load is None:
        return

    def load_overload(sig, target_context):
        rtsys.initialize(target_context)
        with guard(), _without_llvm_lock_events():
            return load(sig, target_context)
        return None     # the guard swallowed an I/O error: compile instead

    cache.load_overload = load_overload


@contextlib.contextmanager
def _without_llvm_lock_events():
    """No numba events around each foreign call into LLVM while cached code loads.

    numba broadcasts an event each time a thread takes LLVM's lock, for the timings it
    reports of a compilation; loading a kernel takes the lock many times, and the events
    cost more than the calls (bench/README.md "Run of 2026-12-23"). A load runs under numba's
    compiler lock, so no compilation, whose timings they are, runs meanwhile."""
    from llvmlite.binding import ffi

    callbacks = getattr(getattr(getattr(ffi, "lib", None), "_lock", None), "_cblist", None)
    if not isinstance(callbacks, list):
        yield
        return
    held = callbacks[:]
    callbacks.clear()
    try:
        yield
    finally:
        callbacks[:] = held + [c for c in callbacks if c not in held]


def _listed(decorator):
    """``decorator``, which also lists the dispatcher it makes in ``KERNELS``."""
    def make(f):
        dispatcher = decorator(f)
        _load_without_refresh(dispatcher)
        KERNELS.append(dispatcher)
        return dispatcher
    return make


@contextlib.contextmanager
def thread_count(threads):
    """Within the block, the parallel kernels of this thread use ``threads`` threads (at
    most numba's NUMBA_NUM_THREADS; None: unchanged). The kernels split their work into
    blocks that do not depend on the count, so the results do not either."""
    if threads is None:
        yield
        return
    before = numba.get_num_threads()
    numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    try:
        yield
    finally:
        numba.set_num_threads(before)


kernel = _listed(numba.njit(cache=True, nogil=True, fastmath=False, error_model="numpy"))
parallel_kernel = _listed(numba.njit(cache=True, nogil=True, fastmath=False, parallel=True,
                                     error_model="numpy"))
# The named steps of a long kernel: numba inlines them into their caller before compiling
# it, which saves the call. The arrays a step takes are still reference-counted each time it
# runs, so a step that runs very often must take few arrays or stay written out in its
# caller's loop, as the BSP build's partition of a list (a dozen arrays, once per node) is
# (bench/README.md "Figures behind the code's choices").
inline_kernel = _listed(numba.njit(cache=True, nogil=True, fastmath=False,
                                   error_model="numpy", inline="always"))
prange = numba.prange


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

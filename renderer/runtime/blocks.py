"""Serial kernels run over blocks by the render's own small thread pool.

A kernel compiled with numba's ``parallel=True`` costs three to four times the compile time
of the same loop compiled serially (bench/README.md "First run"): each ``prange`` becomes a
separately compiled function and passes over the whole kernel. Where the work splits into
independent blocks (rows of the picture, ranges of faces, the raster's row owners), the
kernel is serial and ``nogil``, takes its block's bounds, and ``over_range`` / ``over_parts``
run the blocks on a pool of threads, the calling thread among them: the kernels run at once
on the cores, since they release the GIL.

The blocks depend only on the size of the work, never on the number of threads, and their
results come back in block order: a kernel's output is the same with one thread or many.
The number of threads is numba's (``numba.get_num_threads()``, which ``--threads`` sets for
a render, ``jit.thread_count``), read by ``thread_count`` without starting numba's own
threads, which no kernel here uses.

Two kinds of bounds: ``over_range`` passes Python ints (int64 in the kernel), for the rows of
a picture, whose kernels compute neighbours' rows (``y - 1``) and whose inner loops run from
0; ``over_items`` passes unsigned ones (``np.uintp``), for blocks of faces, vertices or
points. A loop ``for i in range(lo, hi)`` with a signed ``lo`` makes numba wrap a negative
``i`` around at every ``a[i]``, and that select keeps LLVM from vectorising the loop
(bench/README.md "Compiled kernels that travel, and serial kernels over blocks"); with
unsigned bounds ``i`` is unsigned and the wrap-around is gone. Arithmetic on such an index
is the kernel's to type deliberately (numba 0.68): ``i + 1`` or ``i * n`` is int64 (a signed
index again, wrapped around), ``smaller``/``larger`` (``min``/``max``) of ``i`` and an
int64, or a variable that is ``i`` on one branch and an int64 on another, is float64, which
numba refuses as an index (loudly): keep both sides unsigned (``np.uintp(n)``, ``c * size``
with ``size`` a uintp), or cast with ``np.int64(i)`` where signed is meant.

What a serial loop pays that a ``prange``'s body does not (bench/README.md "Serial kernels
over blocks of items"): numba counts a reference up and down, two atomic operations, each
time an inline step takes an array or a tuple of arrays, at every item; a kernel over items
that allocates nothing is therefore an ``items_kernel``, compiled without reference counting.
A helper called once per item is an inline step (``inline_kernel``): a call of a separately
compiled kernel inside the loop can cost as much as the work itself. And a loop keeps what it
computes as numbers rather than reading it back from its output, and takes a small input's
values (a centre, the lights' fields) into locals once.
"""
from __future__ import annotations

import functools
import itertools
import queue
import threading

import numba
import numpy as np

#: at most this many blocks per call: enough for two to eight cores to share uneven work
#: (rows where the model is, faces of different sizes), few enough that dispatching them
#: stays far below a kernel's own time
MAX_BLOCKS = 32

#: the fewest rows of a picture in a block
ROWS = 8
#: the fewest faces, vertices or points in a block: a block's dispatch (some microseconds)
#: stays far below its work, and a small scene is one block on the calling thread
ITEMS = 4096

#: the numba names ``thread_count`` relies on (a test fails when one is gone)
NEEDS = ("numba.np.ufunc.parallel._is_initialized", "numba.config.NUMBA_NUM_THREADS")


def thread_count() -> int:
    """The calling thread's number of threads for blocks: numba's. Until something sets it,
    that is ``NUMBA_NUM_THREADS``, read here without ``numba.get_num_threads()``, which
    would first start numba's threading layer (its library and its idle threads, some 10 ms
    of every command) for parallel loops no kernel has."""
    from numba.np.ufunc import parallel

    if getattr(parallel, "_is_initialized", True):
        return numba.get_num_threads()
    return numba.config.NUMBA_NUM_THREADS


_tasks: queue.SimpleQueue = queue.SimpleQueue()
_helpers: list = []
_helpers_lock = threading.Lock()


class _Share(threading.Event):
    """Set when a helper's share of a call is done; ``error``: what it raised, if anything."""

    error: BaseException | None = None


def _helper() -> None:
    while True:
        work, share = _tasks.get()
        try:
            work()
        except BaseException as e:  # noqa: BLE001 - handed to the caller, raised there
            share.error = e
        finally:
            share.set()


def _enough_helpers(n: int) -> None:
    """At least ``n`` helper threads: daemons, which never keep a process alive."""
    with _helpers_lock:
        while len(_helpers) < n:
            t = threading.Thread(target=_helper, name=f"vrender-kernel-{len(_helpers)}",
                                 daemon=True)
            t.start()
            _helpers.append(t)


@functools.lru_cache(maxsize=256)
def bounds(n: int, min_block: int) -> tuple[tuple[int, int], ...]:
    """[lo, hi) blocks covering 0..n, of at least ``min_block`` items (but one when n is
    smaller) and at most ``MAX_BLOCKS`` of them: a function of n alone. Kept per size (a
    scene's sizes come back every frame; making them anew cost more than a small kernel's
    block)."""
    count = max(1, min(MAX_BLOCKS, n // max(1, min_block)))
    edges = [n * i // count for i in range(count + 1)]
    return tuple((edges[i], edges[i + 1]) for i in range(count))


@functools.lru_cache(maxsize=256)
def _unsigned_bounds(n: int, min_block: int) -> tuple[tuple[np.uintp, np.uintp], ...]:
    """``bounds`` as np.uintp pairs, kept per size as they are."""
    return tuple((np.uintp(lo), np.uintp(hi)) for lo, hi in bounds(n, min_block))


def _run(tasks: list, call) -> list:
    """``call(task)`` for every task, on this thread and helpers (numba's thread count in
    all), each taking the next task left; the results in task order."""
    threads = min(thread_count(), len(tasks))
    if threads <= 1:
        return [call(task) for task in tasks]
    out = [None] * len(tasks)
    counter = itertools.count()

    def work():
        for i in counter:
            if i >= len(tasks):
                return
            out[i] = call(tasks[i])

    _enough_helpers(threads - 1)
    shares = [_Share() for _ in range(threads - 1)]
    for share in shares:
        _tasks.put((work, share))
    try:
        work()
    finally:
        for share in shares:
            share.wait()
    for share in shares:
        if share.error is not None:
            raise share.error
    return out


def over_range(kernel, n: int, *args, min_block: int = ROWS, scratch=None) -> list:
    """``kernel(*args, lo, hi)`` for the blocks of ``bounds(n, min_block)``, ``lo`` and
    ``hi`` Python ints: for the rows of a picture. Their results, in block order.
    ``scratch``: a function giving a tuple of arrays, made for each block and passed before
    ``lo``: the working memory of a kernel that allocates nothing (``items_kernel``), whose
    blocks run at once."""
    return _over(bounds(int(n), int(min_block)), kernel, args, scratch)


def over_items(kernel, n: int, *args, min_block: int = ITEMS, scratch=None) -> list:
    """``kernel(*args, lo, hi)`` for the blocks of ``bounds(n, min_block)``, ``lo`` and
    ``hi`` unsigned (``np.uintp``): for blocks of faces, vertices or points, whose loops
    ``for i in range(lo, hi)`` then index without a wrap-around (the module's docstring).
    Their results, in block order. ``scratch``: as ``over_range``'s."""
    return _over(_unsigned_bounds(int(n), int(min_block)), kernel, args, scratch)


def _over(blocks, kernel, args, scratch) -> list:
    """``kernel(*args, [*scratch(),] lo, hi)`` for each (lo, hi) of ``blocks``."""
    if scratch is None:
        return _run(blocks, lambda b: kernel(*args, b[0], b[1]))
    return _run(blocks, lambda b: kernel(*args, *scratch(), b[0], b[1]))


def over_parts(kernel, parts: int, *args) -> list:
    """``kernel(*args, part)`` for part = 0 .. parts-1 (the kernel divides the work by
    ``part`` itself, as the raster's row owners); their results, in part order."""
    return _run(list(range(parts)), lambda part: kernel(*args, part))

"""How much memory a picture's frame buffers take, checked before anything is allocated,
and how the freed buffers of one frame are kept for the next."""
from __future__ import annotations

import contextlib
import ctypes
import os
import sys
import threading

from ..errors import RenderError

#: freed blocks below this size are kept in the heap for the next allocation (glibc's
#: largest M_MMAP_THRESHOLD on 64-bit systems: a 1080p frame's buffers are all below it)
HEAP_BLOCK_LIMIT = 32 << 20
#: free heap kept instead of returned to the system (a few frames' worth of buffers)
HEAP_KEEP = 256 << 20

#: bytes per pixel the raster stage holds: visibility id, depth, float RGBA, RGBA8, bary
BYTES_PER_PIXEL = 4 + 4 + 16 + 4 + 8
MAX_PIXELS = 1 << 28


def check_size(width: int, height: int, ssaa: int = 1):
    """Refuse absurd image sizes before allocating anything: beyond MAX_PIXELS, or needing
    more memory than the machine has available; the message says how much it would take."""
    if width <= 0 or height <= 0:
        raise RenderError(f"image size {width}x{height} must be positive")
    pixels = width * height * ssaa * ssaa
    need = pixels * BYTES_PER_PIXEL
    what = (f"image size {width}x{height}" + (f" with {ssaa}x supersampling" if ssaa > 1 else "")
            + f" would need about {format_bytes(need)} of frame buffers")
    if pixels > MAX_PIXELS:
        raise RenderError(f"{what}; the limit is {MAX_PIXELS // 2 ** 20} Mpixels")
    available = available_memory()
    if available is not None and need > available:
        raise RenderError(f"{what}, more than the {format_bytes(available)} of memory "
                          "available; use a smaller --size or --ssaa")


def format_bytes(n: float) -> str:
    """1.5 GiB, 12.0 TiB, ...: binary units, one decimal."""
    for unit in ("KiB", "MiB", "GiB", "TiB", "PiB"):
        n /= 1024.0
        if n < 1024.0:
            break
    else:
        return f"{n / 1024.0:.3g} EiB"
    return f"{n:.1f} {unit}"


def available_memory() -> int | None:
    """Bytes this process may still allocate: the kernel's MemAvailable, capped by a
    cgroup v2 memory limit when there is one; None where neither can be read."""
    found = []
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    found.append(int(line.split()[1]) * 1024)
                    break
    except (OSError, ValueError, IndexError):
        pass
    try:
        with open("/sys/fs/cgroup/memory.max") as fh:
            limit = fh.read().strip()
        if limit != "max":
            with open("/sys/fs/cgroup/memory.current") as fh:
                found.append(int(limit) - int(fh.read().strip()))
    except (OSError, ValueError):
        pass
    return max(min(found), 0) if found else None


#: whether ``small_pages`` turns numpy's huge-page advice off (``tune_process`` sets it)
SCENE_ON_SMALL_PAGES: list = []
_advice_lock = threading.Lock()
#: [how many blocks are within ``small_pages``, numpy's advice before the first of them]
_advice_held = [0, None]


def scene_on_small_pages() -> bool:
    """Let ``small_pages`` act in this process, on Linux, unless the user set numpy's own
    NUMPY_MADVISE_HUGEPAGE or numpy lacks the switch. Returns whether it will act."""
    if "NUMPY_MADVISE_HUGEPAGE" in os.environ or not sys.platform.startswith("linux"):
        return False
    try:
        from numpy._core.multiarray import _set_madvise_hugepage  # noqa: F401
    except ImportError:
        return False
    SCENE_ON_SMALL_PAGES[:] = [True]
    return True


@contextlib.contextmanager
def small_pages():
    """Within the block, numpy does not advise huge pages under the large arrays it makes.

    For what a scene's first render computes once and keeps (its faces' normals and planes,
    the closed test's edge lists, the coincident vertices' ids): fresh memory, touched once
    when written and then read in order by every frame. numpy asks for a huge page under
    every array of 4 MiB or more, and on a virtual machine whose host backs its memory at
    first touch, clearing a huge page pays the host's faults for 512 small ones at once:
    the 5M knot's first frame waited 1.0-1.4 s with the advice against 0.6-0.8 s without,
    its warm frames the same (bench/README.md "Small pages for what a scene computes once").
    The frames' own buffers keep the advice: they are reused frame after frame, and read at
    random. Blocks on several threads nest; the advice comes back when the last one ends.
    Does nothing unless ``scene_on_small_pages`` was called."""
    if not SCENE_ON_SMALL_PAGES:
        yield
        return
    from numpy._core.multiarray import _set_madvise_hugepage

    with _advice_lock:
        if _advice_held[0] == 0:
            _advice_held[1] = _set_madvise_hugepage(False)
        _advice_held[0] += 1
    try:
        yield
    finally:
        with _advice_lock:
            _advice_held[0] -= 1
            if _advice_held[0] == 0:
                _set_madvise_hugepage(_advice_held[1])


def reuse_freed_buffers() -> bool:
    """Ask glibc's malloc to keep the frame-sized blocks a render frees for the next one.

    By default glibc returns a freed block of some megabytes to the system and maps fresh
    pages for the next allocation of that size, depending on its history of earlier frees:
    one frame in two of a large mesh then pays thousands of page faults (bench/README.md
    "Page faults"). Fixed thresholds make every frame reuse the last one's
    memory. Nothing is done off glibc, or where the user set glibc's own MALLOC_MMAP_THRESHOLD_
    or MALLOC_TRIM_THRESHOLD_. Returns whether the thresholds were set."""
    try:
        glibc = sys.platform.startswith("linux") and os.confstr("CS_GNU_LIBC_VERSION")
    except (ValueError, OSError):
        glibc = None
    if not glibc:
        return False
    if "MALLOC_MMAP_THRESHOLD_" in os.environ or "MALLOC_TRIM_THRESHOLD_" in os.environ:
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    m_trim_threshold, m_mmap_threshold = -1, -3
    return bool(mallopt(m_mmap_threshold, HEAP_BLOCK_LIMIT)) and bool(
        mallopt(m_trim_threshold, HEAP_KEEP))

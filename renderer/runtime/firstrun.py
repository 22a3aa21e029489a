"""The first-run notice: said once, when numba compiles one of the renderer's kernels because
its on-disk cache does not hold it (a fresh installation, a new numba, an edited module).

This module imports nothing heavy, so that the command line can ask for the notice before
it knows whether the command will need numba at all; ``renderer/runtime/jit.py`` calls
:func:`compiling` from numba's compile event, which numba broadcasts only for a real
compilation, never for a kernel loaded from the cache. Watching that event costs nothing
on a warm run and is exact; checking the cache's index files (``*.nbi``) beforehand would
need the list of kernels a command is about to call and their argument types, which only
the running pipeline knows.
"""
from __future__ import annotations

from typing import Callable

#: What a first render costs on the project's machine (2 cores of an AMD EPYC, numba 0.68,
#: an empty cache; bench/startup.py, figures in bench/README.md "First run"): the kernels
#: of a PNG z-buffer render, and those of the object-space backends on top of them.
FIRST_RUN_SECONDS = {"zbuffer": 20, "depthsort": 35, "bsp": 45}

_say: Callable[[str], None] | None = None
_said = False


def notify(say: Callable[[str], None] | None) -> None:
    """Have ``say(text)`` called once, on the first compilation in this process (None: no
    notice, the default, so that the Python API stays silent)."""
    global _say, _said
    _say, _said = say, False


def message(backend: str = "zbuffer") -> str:
    """The notice's one line, with the measured first-run figure of ``backend``."""
    import sys

    seconds = FIRST_RUN_SECONDS.get(backend, max(FIRST_RUN_SECONDS.values()))
    text = (f"compiling the renderer's kernels for this machine (first run: about "
            f"{seconds} s, once; 'render warmup' compiles them all ahead of time)")
    cache = sys.modules.get(__name__.rsplit(".", 1)[0] + ".cache")
    reason = getattr(cache, "HOST_REASON", None)
    if reason:
        text += f"; for this CPU only, not {cache.BASELINE}: {reason}"
    return text


def compiling(kernel_name: str) -> None:
    """Called by ``renderer/runtime/jit.py`` when numba starts compiling one of our kernels."""
    global _said
    if _say is not None and not _said:
        _said = True
        _say(kernel_name)

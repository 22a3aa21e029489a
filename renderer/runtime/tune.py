"""Process-wide tuning for rendering many frames: ``tune_process()``.

What it sets concerns the whole process, so it is never done on import; the ``render``
command, the batch workers and the pytest plugin turn it on, and a script may with
``vrender.tune_process()``:

- idle OpenMP workers sleep instead of spinning (``OMP_WAIT_POLICY=PASSIVE``, unless set):
  renders often run many at once (``make -j``), and a spinning worker steals the core
  another render needs; read when the thread pool starts;
- glibc's malloc keeps the frame-sized blocks a render frees for the next frame
  (``memory.reuse_freed_buffers``);
- what a scene's first render computes once and keeps is made on small pages, whose first
  touch costs less than a huge page's on a virtual machine (``memory.small_pages``);
- numba loads cached code through the replacements of ``patches.py``.
"""
import os
import sys

_ASKED: list = []


def tune_process() -> None:
    """Tune this process for rendering (see the module's docstring); idempotent. The numba
    replacements are applied now if numba is imported, else when vrender first imports it."""
    if _ASKED:
        return
    _ASKED.append(True)
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    from .memory import reuse_freed_buffers, scene_on_small_pages

    reuse_freed_buffers()
    scene_on_small_pages()
    if "numba" in sys.modules:
        numba_imported()


def numba_imported() -> None:
    """Called once numba is imported by ``jit``: apply the replacements if tuning was asked."""
    if _ASKED:
        from . import patches

        patches.apply_all()


def tuned() -> bool:
    return bool(_ASKED)

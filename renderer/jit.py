"""The one place numba's flags are chosen: ``kernel``, ``parallel_kernel`` and
``inline_kernel``.

``cache=True`` so that a second run does not pay the JIT: numba keeps the compiled code beside
the module when that folder is writable and falls back to a per-user cache folder otherwise
(``NUMBA_CACHE_DIR`` overrides both). ``fastmath`` stays off: pictures must be reproducible
to the bit, and depth tests must see IEEE comparisons.
"""
import os

# Idle OpenMP workers sleep instead of spinning: renders often run many at once (make -j),
# and a spinning worker steals the core another render needs. Read when the pool starts.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numba  # noqa: E402

kernel = numba.njit(cache=True, nogil=True, fastmath=False, error_model="numpy")
parallel_kernel = numba.njit(cache=True, nogil=True, fastmath=False, parallel=True,
                             error_model="numpy")
# The named steps of a long kernel: numba inlines them into their caller before compiling
# it, which saves the call. The arrays a step takes are still reference-counted each time it
# runs, so a step that runs very often must take few arrays or stay written out in its
# caller's loop: as a step, the BSP build's partition of a list (a dozen arrays, once per
# node) cost 5 % of the build.
inline_kernel = numba.njit(cache=True, nogil=True, fastmath=False, error_model="numpy",
                           inline="always")
prange = numba.prange

"""World -> clip space: the view orientation and view mapping matrices applied to every
vertex (§10.3.2), with the clipping outcodes computed in the same pass over the vertices."""
from __future__ import annotations

import numpy as np

from ..model.batch import Polys
from .clip import PLANES, outcode
from ..runtime.jit import parallel_kernel, prange


@parallel_kernel
def _to_clip(positions, m, planes, mask, out, codes):
    """Each vertex times the clip-from-world matrix m, and its outcode (``clip.outcode``)."""
    for i in prange(len(positions)):
        x, y, z = positions[i, 0], positions[i, 1], positions[i, 2]
        for r in range(4):
            out[i, r] = m[r, 0] * x + m[r, 1] * y + m[r, 2] * z + m[r, 3]
        codes[i] = outcode(planes, mask, out[i, 0], out[i, 1], out[i, 2], out[i, 3])


def to_clip(polys: Polys, clip_from_world: np.ndarray, mask: int) -> tuple[Polys, np.ndarray]:
    """Transform a world batch to clip space; returns the clip-space batch and the (V,)
    int32 outcodes of its vertices against the planes in ``mask``."""
    assert polys.space == "world", polys.space
    out = np.empty((polys.n_vertices, 4))
    codes = np.empty(polys.n_vertices, np.int32)
    _to_clip(np.ascontiguousarray(polys.xyzw, np.float64),
             np.ascontiguousarray(clip_from_world, np.float64), PLANES, mask, out, codes)
    return polys.replace(xyzw=out, space="clip"), codes

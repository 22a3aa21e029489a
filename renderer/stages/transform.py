"""World -> clip space: the view orientation and view mapping matrices applied to every
vertex (§10.3.2), with the clipping outcodes computed in the same pass over the vertices."""
from __future__ import annotations

import numpy as np

from ..model.batch import Polys
from .clip import PLANES, outcode
from ..runtime.blocks import over_items
from ..runtime.jit import items_kernel


@items_kernel
def _to_clip(positions, m, planes, mask, out, codes, lo, hi):
    """Each vertex lo..hi-1 (a block of ``over_items``) times the clip-from-world matrix m,
    and its outcode (``clip.outcode``)."""
    for i in range(lo, hi):
        x, y, z = positions[i, 0], positions[i, 1], positions[i, 2]
        # the clip coordinates kept as numbers for the outcode, not read back from out
        cx = m[0, 0] * x + m[0, 1] * y + m[0, 2] * z + m[0, 3]
        cy = m[1, 0] * x + m[1, 1] * y + m[1, 2] * z + m[1, 3]
        cz = m[2, 0] * x + m[2, 1] * y + m[2, 2] * z + m[2, 3]
        cw = m[3, 0] * x + m[3, 1] * y + m[3, 2] * z + m[3, 3]
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = cx, cy, cz, cw
        codes[i] = outcode(planes, mask, cx, cy, cz, cw)


def to_clip(polys: Polys, clip_from_world: np.ndarray, mask: int) -> tuple[Polys, np.ndarray]:
    """Transform a world batch to clip space; returns the clip-space batch and the (V,)
    int32 outcodes of its vertices against the planes in ``mask``."""
    assert polys.space == "world", polys.space
    out = np.empty((polys.n_vertices, 4))
    codes = np.empty(polys.n_vertices, np.int32)
    over_items(_to_clip, polys.n_vertices, np.ascontiguousarray(polys.xyzw, np.float64),
               np.ascontiguousarray(clip_from_world, np.float64), PLANES, mask, out, codes)
    return polys.replace(xyzw=out, space="clip"), codes

"""World -> clip space: the view orientation and view mapping matrices applied to every
vertex (§10.3.2), with the clipping outcodes computed in the same pass over the vertices."""
from __future__ import annotations

import numpy as np

from .batch import Polys
from .clip import PLANES
from .jit import parallel_kernel, prange


@parallel_kernel
def _to_clip(positions, m, planes, mask, out, codes):
    for i in prange(len(positions)):
        x, y, z = positions[i, 0], positions[i, 1], positions[i, 2]
        for r in range(4):
            out[i, r] = m[r, 0] * x + m[r, 1] * y + m[r, 2] * z + m[r, 3]
        code = 0
        for p in range(6):
            if mask & (1 << p):
                d = (planes[p, 0] * out[i, 0] + planes[p, 1] * out[i, 1]
                     + planes[p, 2] * out[i, 2] + planes[p, 3] * out[i, 3])
                if d < 0.0:
                    code |= 1 << p
        codes[i] = code


def to_clip(polys_or_positions, clip_from_world: np.ndarray, mask: int, *, start=None,
            vert=None, face=None, attr=None, attr_names=()) -> tuple[Polys, np.ndarray]:
    """Transform world positions to clip space; returns the clip-space batch and the (V,)
    int32 outcodes of its vertices against the planes in ``mask``.

    Accepts a world-space Polys, or (V, 3) positions with the CSR arrays given by keyword.
    """
    if isinstance(polys_or_positions, Polys):
        p = polys_or_positions
        assert p.space == "world", p.space
        positions, start, vert, face = p.xyzw, p.start, p.vert, p.face
        attr, attr_names = p.attr, p.attr_names
    else:
        positions = np.asarray(polys_or_positions, np.float64)
        if attr is None:
            attr = np.zeros((len(positions), 0))
    out = np.empty((len(positions), 4))
    codes = np.empty(len(positions), np.int32)
    _to_clip(positions, np.ascontiguousarray(clip_from_world, np.float64), PLANES, mask,
             out, codes)
    return Polys(xyzw=out, attr=attr, start=start, vert=vert, face=face, space="clip",
                 attr_names=tuple(attr_names)), codes

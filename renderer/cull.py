"""Back-face culling in NPC (§10.3.2, Script 10.3.1).

With the eye at the point at infinity of +z, a polygon is a back face when the z component of
its external normal is not positive; for a polygon ordered counter-clockwise seen from
outside, that component is twice its signed area in the xy projection (Newell).
"""
from __future__ import annotations

import numpy as np

from .batch import Polys
from .jit import parallel_kernel, prange


@parallel_kernel
def _signed_area2(xyzw, start, vert, out):
    """Twice the signed area of each polygon's xy projection (shoelace); NaN for a polygon
    with a vertex that is not finite in x, y or z."""
    for f in prange(len(start) - 1):
        s, e = start[f], start[f + 1]
        acc = 0.0
        x0, y0 = xyzw[vert[s], 0], xyzw[vert[s], 1]
        for k in range(s + 1, e - 1):
            a, b = vert[k], vert[k + 1]
            acc += (xyzw[a, 0] - x0) * (xyzw[b, 1] - y0) - (xyzw[b, 0] - x0) * (xyzw[a, 1] - y0)
        for k in range(s, e):
            v = vert[k]
            if not (np.isfinite(xyzw[v, 0]) and np.isfinite(xyzw[v, 1])
                    and np.isfinite(xyzw[v, 2])):
                acc = np.nan
        out[f] = acc


def signed_areas(polys: Polys) -> np.ndarray:
    """(F,) twice the signed xy area: the z component of the Newell normal in NPC."""
    out = np.empty(polys.n_faces)
    _signed_area2(np.ascontiguousarray(polys.xyzw), polys.start, polys.vert, out)
    return out


def cull(polys: Polys, back_faces: bool) -> tuple[Polys, dict]:
    """Drop back faces (n_z <= 0) when ``back_faces``; always drop polygons seen edge-on,
    and polygons that cannot be projected: a vertex cut from a huge polygon can land on the
    eye plane (w = 0) by rounding, and its NPC coordinates are then not finite."""
    assert polys.space == "npc", polys.space
    area = signed_areas(polys)
    finite = np.isfinite(area)
    keep = finite & (area > 0 if back_faces else area != 0)
    n_keep = int(np.count_nonzero(keep))
    stats = {"polygons_in": polys.n_faces, "culled": polys.n_faces - n_keep,
             "not_finite": int(polys.n_faces - np.count_nonzero(finite))}
    return (polys if n_keep == polys.n_faces else polys.select(keep)), stats

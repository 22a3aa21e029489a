"""Back-face culling in NPC (§10.3.2, Script 10.3.1).

With the eye at the point at infinity of +z, a polygon is a back face when the z component of
its external normal is not positive; for a polygon ordered counter-clockwise seen from
outside, that component is twice its signed area in the xy projection (Newell).

The test and the compaction of the kept polygons are two passes over the batch in chunks of
polygons: the first decides every polygon and counts what each chunk keeps, the second
writes the kept polygons at their chunk's offset. The chunks are fixed by the batch's size,
not by the number of threads, and keep the polygons' order, so the result is the same on any
number of threads.
"""
from __future__ import annotations

import numpy as np

from ..kernels.scalars import smaller
from ..model.batch import Polys, read_only
from ..runtime.blocks import over_items
from ..runtime.jit import inline_kernel, items_kernel

#: polygons per chunk of the two passes (large enough that a chunk's set-up is nothing,
#: small enough that two threads get many chunks each)
CHUNK = 1 << 14


@inline_kernel
def _triangle_area2(xyzw, a, b, c):
    """Twice the signed xy area of triangle (a, b, c), written out without loops (twice as
    fast as the polygon loop); NaN when a vertex is not finite in x, y or z."""
    ax, ay, az = xyzw[a, 0], xyzw[a, 1], xyzw[a, 2]
    bx, by, bz = xyzw[b, 0], xyzw[b, 1], xyzw[b, 2]
    cx, cy, cz = xyzw[c, 0], xyzw[c, 1], xyzw[c, 2]
    # x * 0 is 0 for a finite x and NaN otherwise, so one sum tests the nine coordinates
    not_finite = (ax * 0.0 + ay * 0.0 + az * 0.0 + bx * 0.0 + by * 0.0 + bz * 0.0
                  + cx * 0.0 + cy * 0.0 + cz * 0.0)
    return (bx - ax) * (cy - ay) - (cx - ax) * (by - ay) + not_finite


@inline_kernel
def _culls(back_faces, one_sided, face, f):
    """Whether polygon f's back face is culled: all are, or its scene face's is."""
    return back_faces or (one_sided.shape[0] > 0 and one_sided[face[f]])


@inline_kernel
def _verdict(area, back_faces):
    """1: the polygon of this signed area is kept, 0: dropped, 2: not finite."""
    finite = area * 0.0 == 0.0  # np.isfinite, without the call
    kept = finite and (area > 0.0 if back_faces else area != 0.0)
    return 1 if kept else (0 if finite else 2)


@inline_kernel
def _area2(xyzw, vert, s, e):
    """Twice the signed xy area of the polygon vert[s:e] (shoelace, fanned from its first
    vertex); NaN when a vertex is not finite in x, y or z."""
    if e - s == 3:
        return _triangle_area2(xyzw, vert[s], vert[s + 1], vert[s + 2])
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
    return acc


@items_kernel
def _signed_area2(xyzw, start, vert, out, lo, hi):
    """Polygons lo..hi-1 (a block of ``over_items``): twice their signed xy area."""
    for f in range(lo, hi):
        out[f] = _area2(xyzw, vert, start[f], start[f + 1])


@items_kernel
def _decide(xyzw, start, vert, back_faces, one_sided, face, keep, counts, lo, hi):
    """Chunks lo..hi-1 of the batch (a block of ``over_items``): keep[f] for each polygon f
    of them, kept (1), dropped (0) or not finite (2); counts[c] = (polygons kept, their
    vertices, polygons not finite) of chunk c. Back faces are dropped when ``back_faces``,
    or when ``one_sided`` (per scene face; empty for none) says so of the polygon's scene
    face ``face[f]``."""
    F = np.uintp(len(start) - 1)
    size = np.uintp(CHUNK)
    for c in range(lo, hi):
        n_keep = n_vert = n_bad = 0
        # unsigned polygon indices, as the chunks': no wrap-around at each access
        for f in range(c * size, smaller(F, c * size + size)):
            k = _verdict(_area2(xyzw, vert, start[f], start[f + 1]),
                         _culls(back_faces, one_sided, face, f))
            keep[f] = k
            if k == 1:
                n_keep += 1
                n_vert += start[f + 1] - start[f]
            elif k == 2:
                n_bad += 1
        counts[c, 0] = n_keep
        counts[c, 1] = n_vert
        counts[c, 2] = n_bad


@items_kernel
def _decide_triangles(xyzw, tri, back_faces, one_sided, face, keep, counts, lo, hi):
    """``_decide`` for a batch of triangles only: no offsets to read (half the memory
    traffic of the general pass on a large mesh)."""
    F = np.uintp(tri.shape[0])
    size = np.uintp(CHUNK)
    for c in range(lo, hi):
        n_keep = n_bad = 0
        for f in range(c * size, smaller(F, c * size + size)):
            k = _verdict(_triangle_area2(xyzw, tri[f, 0], tri[f, 1], tri[f, 2]),
                         _culls(back_faces, one_sided, face, f))
            keep[f] = k
            n_keep += k == 1
            n_bad += k == 2
        counts[c, 0] = n_keep
        counts[c, 1] = 3 * n_keep
        counts[c, 2] = n_bad


@items_kernel
def _write_kept_triangles(tri, face, keep, offsets, out_tri, out_face, lo, hi):
    """``_write_kept`` for a batch of triangles only."""
    F = np.uintp(tri.shape[0])
    size = np.uintp(CHUNK)
    for c in range(lo, hi):
        j = offsets[c, 0]
        for f in range(c * size, smaller(F, c * size + size)):
            if keep[f] == 1:
                out_tri[j, 0] = tri[f, 0]
                out_tri[j, 1] = tri[f, 1]
                out_tri[j, 2] = tri[f, 2]
                out_face[j] = face[f]
                j += 1


@items_kernel
def _write_kept(start, vert, face, keep, offsets, out_start, out_vert, out_face, lo, hi):
    """The kept polygons of chunks lo..hi-1 (a block of ``over_items``) from their offsets
    (polygons, vertices) on."""
    F = np.uintp(len(start) - 1)
    size = np.uintp(CHUNK)
    for c in range(lo, hi):
        j, o = offsets[c, 0], offsets[c, 1]
        for f in range(c * size, smaller(F, c * size + size)):
            if keep[f] == 1:
                s, e = start[f], start[f + 1]
                if e - s == 3:
                    out_vert[o] = vert[s]
                    out_vert[o + 1] = vert[s + 1]
                    out_vert[o + 2] = vert[s + 2]
                    o += 3
                else:
                    for k in range(s, e):
                        out_vert[o] = vert[k]
                        o += 1
                out_face[j] = face[f]
                j += 1
                out_start[j] = o


def signed_areas(polys: Polys) -> np.ndarray:
    """(F,) twice the signed xy area: the z component of the Newell normal in NPC."""
    out = np.empty(polys.n_faces)
    over_items(_signed_area2, polys.n_faces, np.ascontiguousarray(polys.xyzw), polys.start,
               polys.vert, out)
    return out


def cull(polys: Polys, back_faces: bool, one_sided=None) -> tuple[Polys, dict]:
    """Drop back faces (n_z <= 0) when ``back_faces``, or those of the scene faces where
    ``one_sided`` ((F0,) bool, or None) is True (glTF's single-sided materials); always drop
    polygons seen edge-on, and polygons that cannot be projected: a vertex cut from a huge
    polygon can land on the eye plane (w = 0) by rounding, and its NPC coordinates are then
    not finite."""
    assert polys.space == "npc", polys.space
    one_sided = (np.zeros(0, np.bool_) if one_sided is None or back_faces
                 else np.ascontiguousarray(one_sided, np.bool_))
    face = np.ascontiguousarray(polys.face, np.int64)
    # the decisions read the faces only for one-sided ones (the kernels are compiled for
    # writable arrays, and the world batch's face ids are the scene's read-only ones)
    decide_face = (np.zeros(0, np.int64) if not len(one_sided) else
                   face if face.flags.writeable else face.copy())
    # the kept polygons' face ids are read from a read-only view, whichever the batch holds
    # (the scene's own or a backend's): one signature of the writing kernels
    face = read_only(face)
    F = polys.n_faces
    start = np.ascontiguousarray(polys.start, np.int64)
    vert = np.ascontiguousarray(polys.vert, np.int64)
    keep = np.empty(F, np.uint8)
    counts = np.empty(((F + CHUNK - 1) // CHUNK, 3), np.int64)
    xyzw = np.ascontiguousarray(polys.xyzw)
    # every polygon has three vertices or more, so 3 F of them means triangles only
    triangles = len(vert) == 3 * F
    if triangles:
        over_items(_decide_triangles, len(counts), xyzw, vert.reshape(F, 3), bool(back_faces),
                   one_sided, decide_face, keep, counts, min_block=1)
    else:
        # blocks of whole chunks: each block decides its polygons and counts its chunks
        over_items(_decide, len(counts), xyzw, start, vert, bool(back_faces), one_sided,
                   decide_face, keep, counts, min_block=1)
    n_keep = int(counts[:, 0].sum())
    stats = {"polygons_in": F, "culled": F - n_keep, "not_finite": int(counts[:, 2].sum())}
    if n_keep == F:
        return polys, stats
    offsets = np.zeros_like(counts[:, :2])
    np.cumsum(counts[:-1, :2], axis=0, out=offsets[1:])
    if triangles:
        out_tri = np.empty((n_keep, 3), np.int64)
        out_face = np.empty(n_keep, np.int64)
        over_items(_write_kept_triangles, len(offsets), vert.reshape(F, 3), face, keep,
                   offsets, out_tri, out_face, min_block=1)
        return polys.replace(start=np.arange(0, 3 * n_keep + 1, 3, dtype=np.int64),
                             vert=out_tri.reshape(-1), face=out_face), stats
    out_start = np.empty(n_keep + 1, np.int64)
    out_start[0] = 0
    out_vert = np.empty(int(counts[:, 1].sum()), np.int64)
    out_face = np.empty(n_keep, np.int64)
    over_items(_write_kept, len(offsets), start, vert, face, keep, offsets, out_start,
               out_vert, out_face, min_block=1)
    return polys.replace(start=out_start, vert=out_vert, face=out_face), stats

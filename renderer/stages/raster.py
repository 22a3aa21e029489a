"""Triangle set-up and scan conversion into a visibility buffer (§10.3.6).

The raster stage writes, per pixel, which triangle is seen there (``tri_id``, -1 for the
background), its depth, and optionally the perspective-correct barycentric coordinates of
the pixel centre in that triangle. Shading is a later, separate pass over these buffers
(``shade``), so flat, Gouraud and Phong shading and texturing all reuse one rasteriser.

- Vertices are snapped to a fixed-point grid of 1/256 pixel and edge functions are exact
  64-bit integers, so a pixel centre on an edge shared by two triangles is decided the same
  way from both sides: a tie-break rule on the edge's inward normal (the top-left rule in
  another guise) gives it to exactly one of them. Shared edges are drawn exactly once.
- Each span is found exactly from the three edge functions, then walked left to right with
  the depth step of eq. (10.4): z_{k+1} = z_k + dz/dx.
- Depth: float32, or 24-bit integers (``depth_bits=24``). Larger z is nearer (NPC).
- With ``depth_test`` off the triangles are painted in the given order (painter's algorithm,
  for the depth-sort and BSP backends).
- Rows are dealt to threads in blocks of 32 interleaved: every pixel is written by one thread,
  in triangle order, so the picture does not depend on the number of threads.
"""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from ..runtime.jit import parallel_kernel, prange

SUBPIXEL_BITS = 8
ONE = 1 << SUBPIXEL_BITS
HALF = ONE >> 1
BLOCK_SHIFT = 5  # blocks of 32 rows: fewer triangles straddle two threads than with 8
NARROW = 8  # boxes narrower than this many pixels find their spans by testing centres
GUARD = float(1 << 22)  # |device coordinate| kept below 2^22 px: fixed point fits in int32
DEPTH24 = float((1 << 24) - 1)


@dataclass
class Frame:
    """The visibility buffer of one render.

    tri_id : (H, W) int32, index of the triangle seen at each pixel, -1 for the background.
    depth : (H, W) float32 NPC depth (or int32 24-bit depth), larger is nearer.
    bary : (H, W, 2) float32 perspective-correct barycentrics of vertices 1 and 2 (where
        ``tri_id`` is -1 they are undefined), or None.
    """

    tri_id: np.ndarray
    depth: np.ndarray
    bary: np.ndarray | None


@parallel_kernel
def _snap(xyzw, sx, sy, ox, oy, fx, fy, finite):
    """Device coordinates (x_dev = ox + sx x, y_dev = oy - sy y) on the fixed-point grid;
    returns the number of vertices with a coordinate that is not finite."""
    n_bad = 0
    for i in prange(len(xyzw)):
        ok = (np.isfinite(xyzw[i, 0]) and np.isfinite(xyzw[i, 1])
              and np.isfinite(xyzw[i, 2]) and np.isfinite(xyzw[i, 3]))
        finite[i] = ok
        n_bad += 0 if ok else 1
        x = min(max(ox + sx * xyzw[i, 0], -GUARD), GUARD)
        y = min(max(oy - sy * xyzw[i, 1], -GUARD), GUARD)
        fx[i] = np.int32(np.round(x * ONE)) if ok else 0
        fy[i] = np.int32(np.round(y * ONE)) if ok else 0
    return n_bad


@parallel_kernel
def _rows(fx, fy, tri, width, height, rows):
    """Rows of pixel centres each triangle's bounding box spans (min > max: none, also when
    the box holds no column of centres: most slivers are dropped here, once)."""
    for t in prange(len(tri)):
        i0, i1, i2 = tri[t, 0], tri[t, 1], tri[t, 2]
        x0, x1, x2 = np.int64(fx[i0]), np.int64(fx[i1]), np.int64(fx[i2])
        xmin = max((min(x0, x1, x2) - HALF + ONE - 1) >> SUBPIXEL_BITS, 0)
        xmax = min((max(x0, x1, x2) - HALF) >> SUBPIXEL_BITS, width - 1)
        y0, y1, y2 = np.int64(fy[i0]), np.int64(fy[i1]), np.int64(fy[i2])
        rows[t, 0] = max((min(y0, y1, y2) - HALF + ONE - 1) >> SUBPIXEL_BITS, 0)
        rows[t, 1] = min((max(y0, y1, y2) - HALF) >> SUBPIXEL_BITS, height - 1)
        if xmin > xmax:
            rows[t, 0] = 1
            rows[t, 1] = 0


@parallel_kernel
def _raster(fx, fy, xyzw, tri, rows, width, height, depth_test, int_depth, zbuf_f, zbuf_i,
            ids, want_bary, bary, nparts, block_owner, use_ceiling, ceiling, clear):
    for part in prange(nparts):
        if clear:
            # each thread clears the rows it owns: the buffers are cleared by both cores,
            # and its rows are in its cache when its triangles reach them
            for iy in range(height):
                if block_owner[iy >> BLOCK_SHIFT] == part:
                    ids[iy, :width] = -1
                    if int_depth:
                        zbuf_i[iy, :width] = -1
                    else:
                        zbuf_f[iy, :width] = -np.inf
        for t in range(len(tri)):
            # rows first, from the compact per-triangle array: most triangles are skipped by
            # the threads that do not own their rows without touching their vertices
            ymin = np.int64(rows[t, 0])
            ymax = np.int64(rows[t, 1])
            if ymin > ymax:
                continue
            b0 = ymin >> BLOCK_SHIFT
            b1 = ymax >> BLOCK_SHIFT
            if b1 - b0 + 1 < nparts:
                mine = False
                for b in range(b0, b1 + 1):
                    if block_owner[b] == part:
                        mine = True
                if not mine:
                    continue
            i0, i1, i2 = tri[t, 0], tri[t, 1], tri[t, 2]
            x0, y0 = np.int64(fx[i0]), np.int64(fy[i0])
            x1, y1 = np.int64(fx[i1]), np.int64(fy[i1])
            x2, y2 = np.int64(fx[i2]), np.int64(fy[i2])
            area2 = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
            if area2 == 0:
                continue
            swapped = False
            if area2 < 0:
                # make the edge functions positive inside whatever the winding on screen
                i1, i2 = i2, i1
                x1, y1, x2, y2 = x2, y2, x1, y1
                area2 = -area2
                swapped = True
            # pixels whose centres (px + 1/2) fall in the bounding box
            xmin = (min(x0, x1, x2) - HALF + ONE - 1) >> SUBPIXEL_BITS
            xmax = (max(x0, x1, x2) - HALF) >> SUBPIXEL_BITS
            xmin = max(xmin, 0)
            xmax = min(xmax, width - 1)
            if xmin > xmax:
                continue
            # edge k goes from vertex k+1 to k+2 and is opposite vertex k:
            # E_k(p) = a_k px + b_k py + c_k, positive inside
            a_0, b_0 = y1 - y2, x2 - x1
            a_1, b_1 = y2 - y0, x0 - x2
            a_2, b_2 = y0 - y1, x1 - x0
            c_0 = -(a_0 * x1 + b_0 * y1)
            c_1 = -(a_1 * x2 + b_1 * y2)
            c_2 = -(a_2 * x0 + b_2 * y0)
            # tie-break on the inward normal: exactly one of two triangles sharing an edge
            # owns the pixel centres on it
            t_0 = 0 if (a_0 > 0 or (a_0 == 0 and b_0 > 0)) else 1
            t_1 = 0 if (a_1 > 0 or (a_1 == 0 and b_1 > 0)) else 1
            t_2 = 0 if (a_2 > 0 or (a_2 == 0 and b_2 > 0)) else 1
            # depth plane of the triangle in pixel units
            fx0, fy0 = x0 / ONE, y0 / ONE
            ex1, ey1 = (x1 - x0) / ONE, (y1 - y0) / ONE
            ex2, ey2 = (x2 - x0) / ONE, (y2 - y0) / ONE
            z0 = xyzw[i0, 2]
            dz1 = xyzw[i1, 2] - z0
            dz2 = xyzw[i2, 2] - z0
            det = ex1 * ey2 - ex2 * ey1
            dzdx = (dz1 * ey2 - dz2 * ey1) / det
            dzdy = (dz2 * ex1 - dz1 * ex2) / det
            if want_bary:
                q0, q1, q2 = 1.0 / xyzw[i0, 3], 1.0 / xyzw[i1, 3], 1.0 / xyzw[i2, 3]
            px0 = (xmin << SUBPIXEL_BITS) + HALF
            s_0, s_1, s_2 = a_0 * ONE, a_1 * ONE, a_2 * ONE
            for iy in range(ymin, ymax + 1):
                if block_owner[iy >> BLOCK_SHIFT] != part:
                    continue
                py = (iy << SUBPIXEL_BITS) + HALF
                e_0 = a_0 * px0 + b_0 * py + c_0
                e_1 = a_1 * px0 + b_1 * py + c_1
                e_2 = a_2 * px0 + b_2 * py + c_2
                hi = xmax - xmin
                if hi < NARROW:
                    # a narrow box: find the span by testing its few pixel centres, cheaper
                    # than three integer divisions and giving the same exact interval
                    lo = 0
                    while lo <= hi and not (e_0 + s_0 * lo >= t_0 and e_1 + s_1 * lo >= t_1
                                            and e_2 + s_2 * lo >= t_2):
                        lo += 1
                    if lo > hi:
                        continue
                    while not (e_0 + s_0 * hi >= t_0 and e_1 + s_1 * hi >= t_1
                               and e_2 + s_2 * hi >= t_2):
                        hi -= 1
                else:
                    lo = 0
                    # exact span: e_k + s_k j >= t_k for j in [lo, hi], s_k = a_k ONE
                    if s_0 > 0:
                        lo = max(lo, -((e_0 - t_0) // s_0))
                    elif s_0 < 0:
                        hi = min(hi, (e_0 - t_0) // (-s_0))
                    elif e_0 < t_0:
                        continue
                    if s_1 > 0:
                        lo = max(lo, -((e_1 - t_1) // s_1))
                    elif s_1 < 0:
                        hi = min(hi, (e_1 - t_1) // (-s_1))
                    elif e_1 < t_1:
                        continue
                    if s_2 > 0:
                        lo = max(lo, -((e_2 - t_2) // s_2))
                    elif s_2 < 0:
                        hi = min(hi, (e_2 - t_2) // (-s_2))
                    elif e_2 < t_2:
                        continue
                if lo > hi:
                    continue
                zz = z0 + dzdx * (xmin + lo + 0.5 - fx0) + dzdy * (iy + 0.5 - fy0)
                for j in range(lo, hi + 1):
                    ix = xmin + j
                    if depth_test:
                        if int_depth:
                            zc = min(max(zz, 0.0), 1.0)
                            zi = np.int32(zc * DEPTH24 + 0.5)
                            if zi <= zbuf_i[iy, ix]:
                                zz += dzdx
                                continue
                            zbuf_i[iy, ix] = zi
                        else:
                            zf = np.float32(zz)
                            if zf <= zbuf_f[iy, ix] or (use_ceiling and
                                                         zf >= ceiling[iy, ix]):
                                zz += dzdx
                                continue
                            zbuf_f[iy, ix] = zf
                    elif int_depth:
                        zbuf_i[iy, ix] = np.int32(min(max(zz, 0.0), 1.0) * DEPTH24 + 0.5)
                    else:
                        zbuf_f[iy, ix] = np.float32(zz)
                    ids[iy, ix] = t
                    if want_bary:
                        l0 = (e_0 + s_0 * j) * q0
                        l1 = (e_1 + s_1 * j) * q1
                        l2 = (e_2 + s_2 * j) * q2
                        total = l0 + l1 + l2
                        if swapped:
                            bary[iy, ix, 0] = np.float32(l2 / total)
                            bary[iy, ix, 1] = np.float32(l1 / total)
                        else:
                            bary[iy, ix, 0] = np.float32(l1 / total)
                            bary[iy, ix, 1] = np.float32(l2 / total)
                    zz += dzdx


def rasterize(xyzw: np.ndarray, tri: np.ndarray, width: int, height: int, *,
              depth_test: bool = True, depth_bits: int = 32, want_bary: bool = False,
              threads: int | None = None, workstation=None, depth_init=None,
              depth_ceiling=None) -> Frame:
    """Scan-convert triangles into a visibility buffer.

    xyzw : (V, 4) float64 device coordinates: pixel x, pixel y (rows down), NPC depth, clip
        w; or NPC coordinates when ``workstation`` (a ``project.Workstation``) is given, which
        then maps x and y to pixels on the way.
    tri : (T, 3) int64 vertex indices, in drawing order (matters without the depth test).
    depth_init : (H, W) float32 depths the buffer starts from (only nearer samples are
        drawn), and depth_ceiling : (H, W) float32 depths samples must stay behind: together
        they peel one layer of transparent surfaces at a time (float32 depth only).
    """
    if depth_bits not in (24, 32):
        raise ValueError("depth_bits must be 24 or 32")
    V = len(xyzw)
    # fixed point in int32 and rows in int32: half the bytes the raster threads read
    fx = np.empty(V, np.int32)
    fy = np.empty(V, np.int32)
    finite = np.empty(V, np.bool_)
    xyzw = np.ascontiguousarray(xyzw, dtype=np.float64)
    ws = workstation
    if ws is None:
        n_bad = _snap(xyzw, 1.0, -1.0, 0.0, 0.0, fx, fy, finite)
    else:
        n_bad = _snap(xyzw, ws.scale_x, ws.scale_y, ws.offset_x, ws.offset_y, fx, fy, finite)
    int_depth = depth_bits == 24
    # the kernel clears the buffers (background id, farthest depth) unless the depth starts
    # from depth_init
    clear = depth_init is None
    if int_depth:
        zbuf_i = np.empty((height, width), np.int32)
        zbuf_f = np.zeros((1, 1), np.float32)
    elif depth_init is not None:
        zbuf_f = np.array(depth_init, np.float32, copy=True).reshape(height, width)
        zbuf_i = np.zeros((1, 1), np.int32)
    else:
        zbuf_f = np.empty((height, width), np.float32)
        zbuf_i = np.zeros((1, 1), np.int32)
    use_ceiling = depth_ceiling is not None
    ceiling = (np.ascontiguousarray(depth_ceiling, np.float32) if use_ceiling
               else np.zeros((1, 1), np.float32))
    if (use_ceiling or depth_init is not None) and (int_depth or not depth_test):
        raise ValueError("peeling needs the float32 depth test")
    ids = np.empty((height, width), np.int32) if clear else np.full((height, width), -1,
                                                                      np.int32)
    # written wherever a triangle is seen, and read nowhere else
    bary = np.empty((height, width, 2) if want_bary else (1, 1, 2), np.float32)
    nparts = threads or numba.get_num_threads()
    tri = np.ascontiguousarray(tri, dtype=np.int64).reshape(-1, 3)
    if n_bad:
        # a triangle with a NaN or infinite vertex covers nothing (such a vertex has no
        # place on the grid): make it a point, whose zero area the kernel skips; the other
        # triangles keep their indices
        tri = tri.copy()
        tri[~finite[tri].all(axis=1)] = 0
    rows = np.empty((len(tri), 2), np.int32)
    _rows(fx, fy, tri, width, height, rows)
    # the thread that owns each block of rows (a table: no division per row)
    block_owner = (np.arange((height >> BLOCK_SHIFT) + 1) % nparts).astype(np.int64)
    _raster(fx, fy, xyzw, tri, rows, width, height, depth_test, int_depth, zbuf_f, zbuf_i,
            ids, want_bary, bary, nparts, block_owner, use_ceiling, ceiling, clear)
    return Frame(tri_id=ids, depth=zbuf_i if int_depth else zbuf_f,
                 bary=bary if want_bary else None)

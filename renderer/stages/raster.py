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

from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from ..kernels.scalars import larger, smaller
from ..runtime.blocks import over_items, over_parts, thread_count
from ..runtime.jit import inline_kernel, items_kernel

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


@items_kernel
def _snap(xyzw, sx, sy, ox, oy, fx, fy, finite, lo, hi):
    """Device coordinates (x_dev = ox + sx x, y_dev = oy - sy y) of vertices lo..hi-1 (a
    block of ``over_items``) on the fixed-point grid; returns the number of them with a
    coordinate that is not finite."""
    n_bad = 0
    for i in range(lo, hi):
        ok = (np.isfinite(xyzw[i, 0]) and np.isfinite(xyzw[i, 1])
              and np.isfinite(xyzw[i, 2]) and np.isfinite(xyzw[i, 3]))
        finite[i] = ok
        n_bad += 0 if ok else 1
        x = smaller(larger(ox + sx * xyzw[i, 0], -GUARD), GUARD)
        y = smaller(larger(oy - sy * xyzw[i, 1], -GUARD), GUARD)
        fx[i] = np.int32(np.rint(x * ONE)) if ok else 0
        fy[i] = np.int32(np.rint(y * ONE)) if ok else 0
    return n_bad


@items_kernel
def _rows(fx, fy, tri, width, height, rows, lo, hi):
    """Rows of pixel centres the bounding box of each triangle lo..hi-1 (a block of
    ``over_items``) spans (min > max: none, also when the box holds no column of centres:
    most slivers are dropped here, once)."""
    for t in range(lo, hi):
        i0, i1, i2 = tri[t, 0], tri[t, 1], tri[t, 2]
        x0, x1, x2 = np.int64(fx[i0]), np.int64(fx[i1]), np.int64(fx[i2])
        xmin = larger((smaller(x0, x1, x2) - HALF + ONE - 1) >> SUBPIXEL_BITS, 0)
        xmax = smaller((larger(x0, x1, x2) - HALF) >> SUBPIXEL_BITS, width - 1)
        y0, y1, y2 = np.int64(fy[i0]), np.int64(fy[i1]), np.int64(fy[i2])
        rows[t, 0] = larger((smaller(y0, y1, y2) - HALF + ONE - 1) >> SUBPIXEL_BITS, 0)
        rows[t, 1] = smaller((larger(y0, y1, y2) - HALF) >> SUBPIXEL_BITS, height - 1)
        if xmin > xmax:
            rows[t, 0] = 1
            rows[t, 1] = 0


#: the triangles on the fixed-point grid: fx, fy (V,) int32 snapped device coordinates,
#: xyzw (V, 4) the vertices (z: NPC depth, w: clip w), tri (T, 3) vertex indices, rows (T, 2)
#: the rows of pixel centres each bounding box spans (``_rows``)
Snapped = namedtuple("Snapped", "fx fy xyzw tri rows")
#: what a render asks of the kernel: the viewport, the depth test and its 24-bit form, the
#: barycentrics, the ceiling of depth peeling, and whether the buffers start cleared
RasterMode = namedtuple("RasterMode",
                        "width height depth_test int_depth want_bary use_ceiling clear")
#: the threads: how many, and the thread that owns each block of rows
Parts = namedtuple("Parts", "n block_owner")


@inline_kernel
def _clear_owned_rows(part, block_owner, width, height, int_depth, ids, zbuf_f, zbuf_i):
    """The rows thread ``part`` owns to the background id and the farthest depth."""
    # each thread clears the rows it owns: the buffers are cleared by both cores, and its
    # rows are in its cache when its triangles reach them
    for iy in range(height):
        if block_owner[iy >> BLOCK_SHIFT] == part:
            ids[iy, :width] = -1
            if int_depth:
                zbuf_i[iy, :width] = -1
            else:
                zbuf_f[iy, :width] = -np.inf


@inline_kernel
def _owns_a_row(part, ymin, ymax, nparts, block_owner):
    """Whether thread ``part`` owns one of the rows ymin..ymax (checked block by block only
    when the rows span fewer blocks than there are threads)."""
    b0 = ymin >> BLOCK_SHIFT
    b1 = ymax >> BLOCK_SHIFT
    if b1 - b0 + 1 >= nparts:
        return True
    for b in range(b0, b1 + 1):
        if block_owner[b] == part:
            return True
    return False


@inline_kernel
def _edge_function(xa, ya, xb, yb):
    """The edge function E(p) = a px + b py + c of the edge from a to b, positive inside
    the triangle once its winding is made positive, and its tie-break on the inward normal
    (a, b): 0 (the centres on the edge are the triangle's) or 1 (they are the neighbour's),
    so that exactly one of two triangles sharing an edge owns them."""
    a, b = ya - yb, xb - xa
    c = -(a * xa + b * ya)
    tie = 0 if (a > 0 or (a == 0 and b > 0)) else 1
    return a, b, c, tie


@inline_kernel
def _depth_plane(x0, y0, x1, y1, x2, y2, z0, z1, z2):
    """The triangle's depth plane in pixel units: (its first vertex x, y, dz/dx, dz/dy),
    for eq. (10.4)'s step z_{k+1} = z_k + dz/dx along a span."""
    fx0, fy0 = x0 / ONE, y0 / ONE
    ex1, ey1 = (x1 - x0) / ONE, (y1 - y0) / ONE
    ex2, ey2 = (x2 - x0) / ONE, (y2 - y0) / ONE
    dz1 = z1 - z0
    dz2 = z2 - z0
    det = ex1 * ey2 - ex2 * ey1
    return fx0, fy0, (dz1 * ey2 - dz2 * ey1) / det, (dz2 * ex1 - dz1 * ex2) / det


@inline_kernel
def _inside(e, s, tie, j):
    """Whether pixel centre j of the row is inside all three edges (E_k >= tie-break)."""
    return (e[0] + s[0] * j >= tie[0] and e[1] + s[1] * j >= tie[1]
            and e[2] + s[2] * j >= tie[2])


@inline_kernel
def _span_by_centres(e, s, tie, hi):
    """The span lo..hi of a narrow box's row, found by testing its few pixel centres:
    cheaper than three integer divisions and the same exact interval (lo > hi: none)."""
    lo = 0
    while lo <= hi and not _inside(e, s, tie, lo):
        lo += 1
    if lo > hi:
        return lo, hi
    while not _inside(e, s, tie, hi):
        hi -= 1
    return lo, hi


@inline_kernel
def _edge_bounds(e, s, tie, lo, hi):
    """lo..hi narrowed to the centres j inside one edge, e + s j >= tie, s = a ONE
    (lo > hi: none, also when the edge is horizontal with the row outside it)."""
    if s > 0:
        lo = larger(lo, -((e - tie) // s))
    elif s < 0:
        hi = smaller(hi, (e - tie) // (-s))
    elif e < tie:
        hi = lo - 1
    return lo, hi


@inline_kernel
def _span_exact(e, s, tie, hi):
    """The exact span lo..hi of a row from its three edge functions (lo > hi: none)."""
    lo, hi = _edge_bounds(e[0], s[0], tie[0], 0, hi)
    if lo > hi:
        return lo, hi
    lo, hi = _edge_bounds(e[1], s[1], tie[1], lo, hi)
    if lo > hi:
        return lo, hi
    return _edge_bounds(e[2], s[2], tie[2], lo, hi)


@inline_kernel
def _perspective_bary(e, s, q, j, swapped):
    """Perspective-correct barycentrics of vertices 1 and 2 at centre j of the span: the
    screen-space weights (the edge functions) over w, normalised (§10.6)."""
    l0 = (e[0] + s[0] * j) * q[0]
    l1 = (e[1] + s[1] * j) * q[1]
    l2 = (e[2] + s[2] * j) * q[2]
    total = l0 + l1 + l2
    if swapped:
        return np.float32(l2 / total), np.float32(l1 / total)
    return np.float32(l1 / total), np.float32(l2 / total)


@items_kernel
def _raster(snapped, ids, zbuf_f, zbuf_i, bary, ceiling, mode, parts, part):
    """Every triangle into the rows thread ``part`` owns: edge functions, spans, the depth
    test and the perspective-correct barycentrics (the module's docstring)."""
    fx, fy, xyzw, tri, rows = snapped
    width, height, depth_test, int_depth, want_bary, use_ceiling, clear = mode
    nparts, block_owner = parts
    if clear:
        _clear_owned_rows(part, block_owner, width, height, int_depth, ids, zbuf_f,
                          zbuf_i)
    for t in range(len(tri)):
        # rows first, from the compact per-triangle array: most triangles are skipped by
        # the threads that do not own their rows without touching their vertices
        ymin = np.int64(rows[t, 0])
        ymax = np.int64(rows[t, 1])
        if ymin > ymax or not _owns_a_row(part, ymin, ymax, nparts, block_owner):
            continue
        i0, i1, i2 = tri[t, 0], tri[t, 1], tri[t, 2]
        x0, y0 = np.int64(fx[i0]), np.int64(fy[i0])
        x1, y1 = np.int64(fx[i1]), np.int64(fy[i1])
        x2, y2 = np.int64(fx[i2]), np.int64(fy[i2])
        area2 = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
        if area2 == 0:
            continue
        swapped = area2 < 0
        if swapped:
            # make the edge functions positive inside whatever the winding on screen
            i1, i2 = i2, i1
            x1, y1, x2, y2 = x2, y2, x1, y1
        # pixels whose centres (px + 1/2) fall in the bounding box
        xmin = larger((smaller(x0, x1, x2) - HALF + ONE - 1) >> SUBPIXEL_BITS, 0)
        xmax = smaller((larger(x0, x1, x2) - HALF) >> SUBPIXEL_BITS, width - 1)
        if xmin > xmax:
            continue
        # edge k goes from vertex k+1 to k+2 and is opposite vertex k
        a_0, b_0, c_0, t_0 = _edge_function(x1, y1, x2, y2)
        a_1, b_1, c_1, t_1 = _edge_function(x2, y2, x0, y0)
        a_2, b_2, c_2, t_2 = _edge_function(x0, y0, x1, y1)
        tie = (t_0, t_1, t_2)
        s = (a_0 * ONE, a_1 * ONE, a_2 * ONE)
        z0 = xyzw[i0, 2]
        fx0, fy0, dzdx, dzdy = _depth_plane(x0, y0, x1, y1, x2, y2, z0, xyzw[i1, 2],
                                            xyzw[i2, 2])
        q = (1.0, 1.0, 1.0)
        if want_bary:
            q = (1.0 / xyzw[i0, 3], 1.0 / xyzw[i1, 3], 1.0 / xyzw[i2, 3])
        px0 = (xmin << SUBPIXEL_BITS) + HALF
        for iy in range(ymin, ymax + 1):
            if block_owner[iy >> BLOCK_SHIFT] != part:
                continue
            py = (iy << SUBPIXEL_BITS) + HALF
            e = (a_0 * px0 + b_0 * py + c_0, a_1 * px0 + b_1 * py + c_1,
                 a_2 * px0 + b_2 * py + c_2)
            if xmax - xmin < NARROW:
                lo, hi = _span_by_centres(e, s, tie, xmax - xmin)
            else:
                lo, hi = _span_exact(e, s, tie, xmax - xmin)
            if lo > hi:
                continue
            zz = z0 + dzdx * (xmin + lo + 0.5 - fx0) + dzdy * (iy + 0.5 - fy0)
            for j in range(lo, hi + 1):
                ix = xmin + j
                if depth_test:
                    if int_depth:
                        zc = smaller(larger(zz, 0.0), 1.0)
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
                    zbuf_i[iy, ix] = np.int32(smaller(larger(zz, 0.0), 1.0) * DEPTH24 + 0.5)
                else:
                    zbuf_f[iy, ix] = np.float32(zz)
                ids[iy, ix] = t
                if want_bary:
                    bary[iy, ix, 0], bary[iy, ix, 1] = _perspective_bary(e, s, q, j,
                                                                         swapped)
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
    sx, sy, ox, oy = ((1.0, -1.0, 0.0, 0.0) if ws is None else
                      (ws.scale_x, ws.scale_y, ws.offset_x, ws.offset_y))
    n_bad = sum(over_items(_snap, V, xyzw, float(sx), float(sy), float(ox), float(oy), fx, fy,
                           finite))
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
    nparts = threads or thread_count()
    tri = np.ascontiguousarray(tri, dtype=np.int64).reshape(-1, 3)
    if n_bad:
        # a triangle with a NaN or infinite vertex covers nothing (such a vertex has no
        # place on the grid): make it a point, whose zero area the kernel skips; the other
        # triangles keep their indices
        tri = tri.copy()
        tri[~finite[tri].all(axis=1)] = 0
    rows = np.empty((len(tri), 2), np.int32)
    over_items(_rows, len(tri), fx, fy, tri, int(width), int(height), rows)
    # the thread that owns each block of rows (a table: no division per row)
    block_owner = (np.arange((height >> BLOCK_SHIFT) + 1) % nparts).astype(np.int64)
    over_parts(_raster, nparts, Snapped(fx, fy, xyzw, tri, rows), ids, zbuf_f, zbuf_i, bary,
               ceiling, RasterMode(int(width), int(height), bool(depth_test), int_depth,
                                   bool(want_bary), use_ceiling, clear),
               Parts(nparts, block_owner))
    return Frame(tri_id=ids, depth=zbuf_i if int_depth else zbuf_f,
                 bary=bary if want_bary else None)

"""Polylines: pieces of lines chained through their shared ends, and dashes along them.

Pieces (segments in pixels) are chained into polylines through the points where exactly two
of them meet (at a corner where three or more meet, lines end; their ends are matched on a
grid of ``MATCH_PER_PIXEL`` steps a pixel), and points that continue a straight line are
left out. ``dashes`` cuts polylines into the dashes of a pattern, for a format without dash
patterns (SWF) and for the raster picture.
"""
from __future__ import annotations

import numpy as np

from .scalars import smaller
from ..runtime.jit import kernel

#: points of pieces' ends are matched on a grid this many steps a pixel, finer than any
#: file's (SVG and PDF a tenth of a pixel, SWF a twentieth)
MATCH_PER_PIXEL = 64.0


def polylines(pieces: np.ndarray):
    """(xy (N, 2), start (L + 1,)) polylines chaining the (S, 2, 2) segments ``pieces``."""
    if len(pieces) == 0:
        return np.zeros((0, 2)), np.zeros(1, np.int64)
    ends = np.ascontiguousarray(pieces, np.float64).reshape(-1, 2)
    q = np.rint(ends * MATCH_PER_PIXEL).astype(np.int64)
    q -= q.min(axis=0)
    key = q[:, 0] * (int(q[:, 1].max()) + 1) + q[:, 1]
    nodes, node_of = np.unique(key, return_inverse=True)
    node_of = node_of.reshape(-1, 2).astype(np.int64)
    # drop pieces that round to one point
    keep = node_of[:, 0] != node_of[:, 1]
    node_of = np.ascontiguousarray(node_of[keep])
    ends = np.ascontiguousarray(ends.reshape(-1, 2, 2)[keep])
    return _chain(node_of, ends, len(nodes))


@kernel
def _chain(node_of, ends, n_nodes):
    S = node_of.shape[0]
    degree = np.zeros(n_nodes + 1, np.int64)
    for s in range(S):
        degree[node_of[s, 0] + 1] += 1
        degree[node_of[s, 1] + 1] += 1
    first = np.cumsum(degree)
    fill = first[:-1].copy()
    inc = np.empty(2 * S, np.int64)
    for s in range(S):
        for k in range(2):
            v = node_of[s, k]
            inc[fill[v]] = s
            fill[v] += 1
    used = np.zeros(S, np.bool_)
    xy = np.empty((2 * S, 2))
    start = np.zeros(S + 1, np.int64)
    n = 0
    lines = 0
    for rnd in range(2):
        for s0 in range(S):
            if used[s0]:
                continue
            # the first round starts lines at their ends (corners and free ends); the
            # second, closed loops
            a, b = node_of[s0, 0], node_of[s0, 1]
            da = first[a + 1] - first[a]
            db = first[b + 1] - first[b]
            if rnd == 0 and da == 2 and db == 2:
                continue
            begin = 1 if (rnd == 0 and da == 2) else 0
            s = s0
            cur = node_of[s, begin]
            xy[n, 0] = ends[s, begin, 0]
            xy[n, 1] = ends[s, begin, 1]
            n += 1
            while True:
                used[s] = True
                k = 1 if node_of[s, 0] == cur else 0
                nxt = node_of[s, k]
                px, py = ends[s, k, 0], ends[s, k, 1]
                # a point that continues a straight line is left out
                if n - start[lines] >= 2:
                    ux = xy[n - 1, 0] - xy[n - 2, 0]
                    uy = xy[n - 1, 1] - xy[n - 2, 1]
                    vx = px - xy[n - 1, 0]
                    vy = py - xy[n - 1, 1]
                    cross = ux * vy - uy * vx
                    if (abs(cross) <= 1e-9 * (ux * ux + uy * uy + vx * vx + vy * vy)
                            and ux * vx + uy * vy > 0.0):
                        n -= 1
                xy[n, 0] = px
                xy[n, 1] = py
                n += 1
                cur = nxt
                if first[cur + 1] - first[cur] != 2:
                    break
                s_next = -1
                for m in range(first[cur], first[cur + 1]):
                    if not used[inc[m]]:
                        s_next = inc[m]
                if s_next < 0:
                    break
                s = s_next
            lines += 1
            start[lines] = n
    return xy[:n].copy(), start[:lines + 1].copy()


def dashes(xy: np.ndarray, start: np.ndarray, on: float, off: float):
    """The dashes of polylines as two-point polylines (for formats without dash patterns):
    ``on`` pixels drawn, ``off`` left out, the pattern running on along each polyline."""
    if len(start) < 2:
        return np.zeros((0, 2)), np.zeros(1, np.int64)
    return _dashes(np.ascontiguousarray(xy, np.float64), np.ascontiguousarray(start, np.int64),
                   float(on), float(off))


@kernel
def _dashes(xy, start, on, off):
    period = on + off
    cap = 16
    for k in range(start.shape[0] - 1):
        total = 0.0
        for v in range(start[k], start[k + 1] - 1):
            total += np.sqrt((xy[v + 1, 0] - xy[v, 0]) ** 2 + (xy[v + 1, 1] - xy[v, 1]) ** 2)
        cap += 2 * (int(total / period) + 2) + 2 * (start[k + 1] - start[k])
    out = np.empty((cap, 2))
    out_start = np.zeros(cap // 2 + 1, np.int64)
    n = 0
    lines = 0
    for k in range(start.shape[0] - 1):
        phase = 0.0  # distance into the pattern, which runs on along the whole polyline
        for v in range(start[k], start[k + 1] - 1):
            ax, ay = xy[v, 0], xy[v, 1]
            dx, dy = xy[v + 1, 0] - ax, xy[v + 1, 1] - ay
            length = np.sqrt(dx * dx + dy * dy)
            t = 0.0
            while t < length:
                left = (on - phase) if phase < on else (period - phase)
                step = smaller(left, length - t)
                if phase < on:
                    # a dash, or the part of one before a corner, as a piece of its own
                    out[n, 0] = ax + dx * t / length
                    out[n, 1] = ay + dy * t / length
                    out[n + 1, 0] = ax + dx * (t + step) / length
                    out[n + 1, 1] = ay + dy * (t + step) / length
                    n += 2
                    lines += 1
                    out_start[lines] = n
                t += step
                phase += step
                if phase >= period:
                    phase -= period
    return out[:n].copy(), out_start[:lines + 1].copy()

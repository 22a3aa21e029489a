"""A convex polygon minus a union of convex polygons, as disjoint convex pieces (§10.3.4).

The visible fragment of a polygon p is p minus the earlier polygons that overlap it. When
those are convex, the difference needs no general boolean operation: cutting p by the line of
each edge of an occluder q leaves, edge after edge, the part of p outside that edge (a convex
piece, kept) and the part inside (cut again by q's next edge); what is inside every edge is
inside q and is dropped. Doing this for every occluder in turn gives p minus their union as
convex pieces that never overlap.

Most polygons of a mesh lose a corner or nothing to what is in front of them, or vanish
behind it, so the pieces are usually none (hidden) or one (the visible part is convex): those
need no boolean library at all. The caller decides what to do with a rest of several pieces.

Tolerances, as ``geometry.split_by_plane`` keeps them for planes: a vertex within ``eps`` of
a line is on it and goes to both sides; an edge is cut only when its ends are farther than
``eps`` on opposite sides, so touching polygons are not cut; pieces thinner than ``thin``
(twice the area over the perimeter) are rounding slivers and dropped.
"""
from __future__ import annotations

import numpy as np

from ..kernels.arrays import grow_ints, grow_rows
from ..kernels.scalars import larger, smaller
from ..runtime.blocks import over_range
from ..runtime.jit import inline_kernel, kernel

#: outcome of ``convex_rests`` for a polygon: nothing left, one convex piece, more pieces
HIDDEN, ONE_PIECE, PIECES = 0, 1, 2


@inline_kernel
def _append_piece(buf, nb, pstart, plen, npc, src, s, m):
    """Copy m points of ``src`` from s as a new piece. Returns the grown arrays, counts."""
    buf = grow_rows(buf, nb + m)
    pstart = grow_ints(pstart, npc + 1)
    plen = grow_ints(plen, npc + 1)
    for k in range(m):
        buf[nb + k, 0] = src[s + k, 0]
        buf[nb + k, 1] = src[s + k, 1]
    pstart[npc] = nb
    plen[npc] = m
    return buf, nb + m, pstart, plen, npc + 1


@inline_kernel
def _axis_min(pts, s, e, axis):
    lo = np.inf
    for k in range(s, e):
        lo = smaller(lo, pts[k, axis])
    return lo


@inline_kernel
def _axis_max(pts, s, e, axis):
    hi = -np.inf
    for k in range(s, e):
        hi = larger(hi, pts[k, axis])
    return hi


@inline_kernel
def _thin(pts, s, m, thin):
    """Whether the convex ring pts[s:s + m] is narrower than ``thin`` (2 area / perimeter)."""
    if m < 3:
        return True
    area2 = 0.0
    x0, y0 = pts[s, 0], pts[s, 1]
    for k in range(1, m - 1):
        a = s + k
        area2 += (pts[a, 0] - x0) * (pts[a + 1, 1] - y0) - (pts[a + 1, 0] - x0) * (pts[a, 1] - y0)
    # a convex polygon's perimeter is at most its box's: most pieces are plainly not thin
    box = 2.0 * (_axis_max(pts, s, s + m, 0) - _axis_min(pts, s, s + m, 0)
                 + _axis_max(pts, s, s + m, 1) - _axis_min(pts, s, s + m, 1))
    if area2 > thin * box:
        return False
    perimeter = 0.0
    for k in range(m):
        a = s + k
        b = s + (k + 1) % m
        perimeter += np.hypot(pts[b, 0] - pts[a, 0], pts[b, 1] - pts[a, 1])
    return area2 <= thin * perimeter


@inline_kernel
def _boxes_apart(pts, s, m, P, qs, qe, eps):
    """Whether the boxes of pts[s:s + m] and P[qs:qe] have no common part wider than eps."""
    return (_axis_max(pts, s, s + m, 0) <= _axis_min(P, qs, qe, 0) + eps
            or _axis_max(P, qs, qe, 0) <= _axis_min(pts, s, s + m, 0) + eps
            or _axis_max(pts, s, s + m, 1) <= _axis_min(P, qs, qe, 1) + eps
            or _axis_max(P, qs, qe, 1) <= _axis_min(pts, s, s + m, 1) + eps)


@inline_kernel
def _outside_an_edge(A, a0, a1, B, b0, b1, eps):
    """Whether some edge of the convex ring A[a0:a1] has all of B[b0:b1] outside it or
    within ``eps`` inside it (both counter-clockwise)."""
    for k in range(a0, a1):
        k1 = k + 1 if k + 1 < a1 else a0
        ex, ey = A[k1, 0] - A[k, 0], A[k1, 1] - A[k, 1]
        if ex == 0.0 and ey == 0.0:
            continue
        # the depth of B inside the edge's line: a distance when eps > 0; with eps 0 only
        # its sign matters, so the cross product serves and no square root rounds it
        scale = 1.0 / np.hypot(ex, ey) if eps > 0.0 else 1.0
        deepest = -np.inf
        for v in range(b0, b1):
            depth = (ex * (B[v, 1] - A[k, 1]) - ey * (B[v, 0] - A[k, 0])) * scale
            deepest = larger(deepest, depth)
        if deepest <= eps:
            return True
    return False


@inline_kernel
def convex_apart(A, a0, a1, B, b0, b1, eps):
    """Separating axes: whether the convex, counter-clockwise rings A[a0:a1] and B[b0:b1]
    have no common part wider than ``eps`` (an axis across each edge of either; for a convex
    ring lying inside its own edges, B outside an edge of A is a gap along that axis)."""
    return _outside_an_edge(A, a0, a1, B, b0, b1, eps) or _outside_an_edge(B, b0, b1, A, a0,
                                                                           a1, eps)


@inline_kernel
def _scratch():
    """The growing scratch arrays of ``_rest_of``: piece points, piece starts and lengths,
    the current and next lists of pieces, distances to a line."""
    return (np.empty((256, 2)), np.empty(64, np.int64), np.empty(64, np.int64),
            np.empty(64, np.int64), np.empty(64, np.int64), np.empty(64))


# compiled once, called by both kernels below, once per polygon (inlined, it was compiled
# into each of them: half of their compile time)
@kernel
def _rest_of(P, S, i, occluders, limits, scratch):
    """Polygon i minus its occluders ``occ[occ_start[i]:occ_start[i + 1]]`` (``occluders``
    = (occ_start, occ); ``limits`` = (eps, thin, max_pieces)): (outcome, the piece left when
    one is, the number of pieces left (-1: more than ``max_pieces`` at some step), the
    scratch arrays of ``_scratch``, grown; the pieces are ``cur[:count]``, their points
    ``buf[pstart[k]:pstart[k] + plen[k]]``)."""
    occ_start, occ = occluders
    eps, thin, max_pieces = limits
    buf, pstart, plen, cur, nxt, dist = scratch
    nb = 0
    npc = 0
    buf, nb, pstart, plen, npc = _append_piece(buf, nb, pstart, plen, npc, P, S[i],
                                               S[i + 1] - S[i])
    cur[0] = 0
    n_cur = 1
    over = False
    for e in range(occ_start[i], occ_start[i + 1]):
        q = occ[e]
        qs, qe = S[q], S[q + 1]
        n_nxt = 0
        for c in range(n_cur):
            piece = cur[c]
            if _boxes_apart(buf, pstart[piece], plen[piece], P, qs, qe, eps) or convex_apart(
                    buf, pstart[piece], pstart[piece] + plen[piece], P, qs, qe, eps):
                nxt = grow_ints(nxt, n_nxt + 1)
                nxt[n_nxt] = piece
                n_nxt += 1
                continue
            rest = piece
            for k in range(qs, qe):
                k1 = k + 1 if k + 1 < qe else qs
                ax, ay = P[k, 0], P[k, 1]
                ex, ey = P[k1, 0] - ax, P[k1, 1] - ay
                length = np.hypot(ex, ey)
                if length <= 1e-300:
                    continue
                rs, rm = pstart[rest], plen[rest]
                dist = np.empty(rm) if dist.shape[0] < rm else dist
                n_in = 0
                n_outside = 0
                for v in range(rm):
                    d = (ex * (buf[rs + v, 1] - ay) - ey * (buf[rs + v, 0] - ax)) / length
                    dist[v] = d
                    if d > eps:
                        n_in += 1
                    elif d < -eps:
                        n_outside += 1
                if n_outside == 0:
                    continue
                if n_in == 0:
                    # wholly outside this edge, so outside q: the piece stays whole
                    nxt = grow_ints(nxt, n_nxt + 1)
                    nxt[n_nxt] = rest
                    n_nxt += 1
                    rest = -1
                    break
                # the outside part, then the inside part, each at most rm + 1 points
                buf = grow_rows(buf, nb + 2 * rm + 4)
                for side in range(2):
                    s0 = nb
                    for v in range(rm):
                        w = v + 1 if v + 1 < rm else 0
                        dv, dw = dist[v], dist[w]
                        keep = dv <= eps if side == 0 else dv >= -eps
                        if keep:
                            buf[nb, 0] = buf[rs + v, 0]
                            buf[nb, 1] = buf[rs + v, 1]
                            nb += 1
                        if (dv > eps and dw < -eps) or (dv < -eps and dw > eps):
                            f = dv / (dv - dw)
                            buf[nb, 0] = buf[rs + v, 0] + f * (buf[rs + w, 0] - buf[rs + v, 0])
                            buf[nb, 1] = buf[rs + v, 1] + f * (buf[rs + w, 1] - buf[rs + v, 1])
                            nb += 1
                    pstart = grow_ints(pstart, npc + 1)
                    plen = grow_ints(plen, npc + 1)
                    pstart[npc] = s0
                    plen[npc] = nb - s0
                    npc += 1
                outside_piece, inside_piece = npc - 2, npc - 1
                if not _thin(buf, pstart[outside_piece], plen[outside_piece], thin):
                    nxt = grow_ints(nxt, n_nxt + 1)
                    nxt[n_nxt] = outside_piece
                    n_nxt += 1
                rest = inside_piece
                if _thin(buf, pstart[rest], plen[rest], thin):
                    rest = -1
                    break
            # what is left of ``rest`` is inside q: hidden
        cur, nxt = nxt, cur
        n_cur = n_nxt
        if n_cur > max_pieces:
            over = True
            break
        if n_cur == 0:
            break
    # the pieces left are cur[:n_cur] (-1 pieces: more than max_pieces at some step)
    scratch = (buf, pstart, plen, cur, nxt, dist)
    if over:
        return PIECES, -1, -1, scratch
    if n_cur > 1:
        return PIECES, -1, n_cur, scratch
    if n_cur == 0:
        return HIDDEN, -1, 0, scratch
    return ONE_PIECE, cur[0], 1, scratch


#: a one-piece rest of an m-gon keeps at most 2 m + this many points (more, which cuts
#: seldom make: the caller's booleans take it)
_EXTRA_POINTS = 8


def convex_rests(P, S, todo, occ_start, occ, eps, thin, max_pieces):
    """Each polygon i of ``todo`` minus the union of its occluders, as convex pieces.

    P : (N, 2) float64 points of convex polygons, counter-clockwise, polygon i being
    P[S[i]:S[i + 1]]; occ[occ_start[i]:occ_start[i + 1]] its occluders. Returns
    (T,) int64 outcome per polygon of ``todo`` (HIDDEN, ONE_PIECE, or PIECES for several, or
    for more than ``max_pieces`` at any step: the caller does those another way), and the
    one-piece rests as CSR: (M, 2) float64 points and (T + 1,) int64 offsets (empty unless
    ONE_PIECE). Runs of polygons go to the threads; the result does not depend on how many.
    """
    T = todo.shape[0]
    slot = _rest_slots(S, todo, occ_start, occ)
    outcome = np.empty(T, np.int64)
    n_points = np.zeros(T, np.int64)
    slots = np.empty((slot[T], 2))
    n_runs = min(T, 64)
    over_range(_rests_of_runs, n_runs, P, S, todo, occ_start, occ, eps, thin, max_pieces,
               slot, n_runs, outcome, n_points, slots, min_block=1)
    out, out_start = _gather_rests(slot, n_points, slots)
    return outcome, out, out_start


@kernel
def _rest_slots(S, todo, occ_start, occ):
    """(T + 1,) offsets of room for each rest: a cut adds at most one point to a convex
    piece."""
    T = todo.shape[0]
    slot = np.zeros(T + 1, np.int64)
    for t in range(T):
        i = todo[t]
        m = S[i + 1] - S[i]
        room = m
        for e in range(occ_start[i], occ_start[i + 1]):
            room += S[occ[e] + 1] - S[occ[e]]
        slot[t + 1] = slot[t] + smaller(room, 2 * m + _EXTRA_POINTS)
    return slot


@kernel
def _rests_of_runs(P, S, todo, occ_start, occ, eps, thin, max_pieces, slot, n_runs, outcome,
                   n_points, slots, lo, hi):
    """The rests of the polygons of runs lo..hi-1 (of ``n_runs``), one-piece rests into
    their slots."""
    T = todo.shape[0]
    for r in range(lo, hi):
        scratch = _scratch()
        for t in range(r * T // n_runs, (r + 1) * T // n_runs):
            kind, piece, _, scratch = _rest_of(P, S, todo[t], (occ_start, occ),
                                               (eps, thin, max_pieces), scratch)
            buf, pstart, plen = scratch[0], scratch[1], scratch[2]
            if kind == ONE_PIECE and plen[piece] > slot[t + 1] - slot[t]:
                kind = PIECES
            outcome[t] = kind
            if kind == ONE_PIECE:
                m = plen[piece]
                n_points[t] = m
                for v in range(m):
                    slots[slot[t] + v, 0] = buf[pstart[piece] + v, 0]
                    slots[slot[t] + v, 1] = buf[pstart[piece] + v, 1]


@kernel
def _gather_rests(slot, n_points, slots):
    """The one-piece rests from their slots as CSR: (M, 2) points, (T + 1,) offsets."""
    T = n_points.shape[0]
    out_start = np.zeros(T + 1, np.int64)
    for t in range(T):
        out_start[t + 1] = out_start[t] + n_points[t]
    out = np.empty((out_start[T], 2))
    for t in range(T):
        for v in range(n_points[t]):
            out[out_start[t] + v, 0] = slots[slot[t] + v, 0]
            out[out_start[t] + v, 1] = slots[slot[t] + v, 1]
    return out, out_start


@kernel
def convex_pieces(P, S, todo, occ_start, occ, eps, thin, max_pieces):
    """Each polygon of ``todo`` minus the union of its occluders as all its convex pieces
    (``convex_rests`` keeps only rests of one): (T,) int64 number of pieces (-1 for more than
    ``max_pieces`` at any step), the pieces as CSR points (M, 2) float64 and offsets
    (K + 1,) int64, and the polygon of ``todo`` of each piece (K,) int64."""
    T = todo.shape[0]
    count = np.empty(T, np.int64)
    out = np.empty((64, 2))
    out_start = np.zeros(64, np.int64)
    owner = np.empty(64, np.int64)
    n_out = 0
    k_out = 0
    scratch = _scratch()
    for t in range(T):
        _, _, n, scratch = _rest_of(P, S, todo[t], (occ_start, occ), (eps, thin, max_pieces),
                                    scratch)
        buf, pstart, plen, cur = scratch[0], scratch[1], scratch[2], scratch[3]
        count[t] = n
        for c in range(larger(n, 0)):
            piece = cur[c]
            m = plen[piece]
            out = grow_rows(out, n_out + m)
            out_start = grow_ints(out_start, k_out + 2)
            owner = grow_ints(owner, k_out + 1)
            for v in range(m):
                out[n_out + v, 0] = buf[pstart[piece] + v, 0]
                out[n_out + v, 1] = buf[pstart[piece] + v, 1]
            n_out += m
            owner[k_out] = t
            k_out += 1
            out_start[k_out] = n_out
    return count, out[:n_out], out_start[:k_out + 1], owner[:k_out]

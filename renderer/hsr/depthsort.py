"""Depth-sort: Newell, Newell and Sancha's ordering of NPC polygons (§10.3.3).

Input: culled, clipped, NPC-mapped but unordered convex polygons (Script 10.3.6's black box).
Output: the same surface back-to-front (farthest first), with polygons split where the
visibility relation has a cycle or two polygons intersect (Fig. 10.25), ready for a painter.

The NPC eye is the point at infinity of +z and a larger z is nearer, so the pre-sort of
Script 10.3.4 ("minimal z first") puts the farthest polygon at the head of the list.

How the list is kept. The head P is compared with every polygon Q that may conflict with it
(Script 10.3.2); when Q must be painted first, Q is moved in front of P and becomes the new
head. The list is therefore a *stack* of moved polygons (the prefix, top = head) followed by a
heap of the others ordered on (min z, index). A polygon on the stack is "marked": the stack
is a chain in which every entry must be painted before the one below it, so a stacked Q that
would move again closes a cycle of the visibility relation, and one polygon of the pair is
split by the plane of the other instead. Of the polygons that conflict with the head, a
stacked one comes first, the highest on the stack (the shortest cycle); else the first in
list order, so the heap's candidates are tested in that order until one conflicts. Each
stacked polygon keeps the rest of that list: when what was moved above it has been painted
it goes on where it stopped, since the pairs tested before cannot conflict later (polygons
never change, and the pieces of one it does not cover it does not cover either).

Which pairs are cut. Script 10.3.2's tests are sufficient conditions: when they fail both
ways each polygon straddles the other's plane, which does not make them cross. Over the
common part of their xy projections the difference of their depths is affine, so its signs
at the corners of that part (p clipped to q's outline, ``sides_over_overlap``) give the
exact relation: p behind q there (no conflict), in front (q is painted first), or crossing
it, and only then is one of them split. A split just because the planes straddle would add
pieces, and with them cycles, that the order does not need.

How pairs are pruned. Only polygons whose xy bounding boxes meet can conflict: a uniform grid
over the xy boxes yields the candidates of each head, so a scene whose depth complexity is
bounded costs about n log n (the heap) instead of the bubble-sort's n^2. The grid holds the
live polygons only: a query unlinks the entries of split and painted polygons it meets, and
each time the polygon count doubles the grid is made again over the live ones, its cells
fitted to the pieces, which are smaller than the polygons it was first made for.

Tolerances (NPC units, ``eps``). A vertex within ``eps`` of a plane is *on* it: edge-sharing
and coplanar polygons, and polygons touching at a vertex, are not split and are ordered by the
plane tests; projections that only touch (overlap narrower than ``eps``) do not conflict.
This replaces the book's 1.001 explosion, which moves geometry and still fails on slivers.
An edge is cut only when its ends are farther than ``eps`` on opposite sides, so a cut vertex
is never within ``eps`` of an existing one and a vertex near the plane goes to both pieces.
A piece inherits its parent's plane instead of refitting one to a possibly thin polygon.

Limits. The work (grid entries visited or made, candidates and pairs tested, ``work_limit``)
and the splits
(``split_limit``) are bounded, both scaled by ``--hsr-budget``; a sort that would pass
either stops with ``WorkLimitError``, and one that meets a cycle no plane of its polygons
opens raises ``RenderError`` rather than paint it in list order: an order this module
returns is always a correct one. Cut vertices that lie inside a neighbour's edge are then
inserted into the ordered polygons' edges (``seams``).

Attributes of cut vertices are interpolated perspective-correctly: in NPC and device space the
batch keeps clip w in its last column, and 1/w is affine in the image.
"""
from __future__ import annotations

import time

import numpy as np

from ..kernels.arrays import batch_with_room, grow, room_for_pieces
from ..model.batch import Polys, flat_arrays, grown_batch, select_csr
from ..errors import RenderError, WorkLimitError
from ..kernels.geometry import PLANE_A, PLANE_B, PLANE_BOX_WIDTH, PLANE_C, PLANE_D
from ..kernels.geometry import XMAX, XMIN, YMAX, YMIN, ZMAX, ZMIN
from ..kernels.geometry import overlap_xy, plane_box, power_of_two_extent, split_by_plane
from ..kernels.grid import cell_range, grid_insert, grid_over, grid_shape, xy_boxes
from ..kernels.scalars import larger, smaller
from ..kernels.sort import median
from ..runtime.jit import inline_kernel, kernel
from ..tolerance import TOL
from .seams import close_t_junctions

# polygon states in the depth-sort list
_HEAP, _STACK, _OUT, _DEAD = 0, 1, 2, 3
# outcomes of the pair test
_OK, _MOVE, _SPLIT = 0, 1, 2


# ---- the pair test of Script 10.3.2 ---------------------------------------------------------

@inline_kernel
def _count_side(dist, eps, pos, neg):
    """(pos, neg) once a point at signed distance ``dist`` from a plane is counted: strictly
    above it (> eps) / below it (< -eps)."""
    return pos or dist > eps, neg or dist < -eps


@kernel
def _sides(X, S, PV, f, PB, g, eps):
    """Whether polygon f has a vertex strictly above (> eps) / below (< -eps) g's plane."""
    a, b, c, d = PB[g, PLANE_A], PB[g, PLANE_B], PB[g, PLANE_C], PB[g, PLANE_D]
    pos = False
    neg = False
    for k in range(S[f], S[f + 1]):
        v = PV[k]
        pos, neg = _count_side(a * X[v, 0] + b * X[v, 1] + c * X[v, 2] + d, eps, pos, neg)
    return pos, neg


@kernel
def sides_over_overlap(X, S, PV, p, q, plane, eps, ring, spare):
    """Whether convex polygon p, where its xy projection overlaps q's, has points strictly
    in front of (> eps) / behind (< -eps) the plane (a, b, c, d) of q.

    p is clipped by the lines of q's xy edges (Sutherland-Hodgman), its points interpolated
    in 3D along its own edges, so they stay on p. Over the common projection the two depths
    differ by an affine function, so the signs at the clipped ring's vertices are the signs
    everywhere in it: p and q overlapping in xy have a consistent order unless they cross
    there. ``ring`` and ``spare`` are (R, 3) float64 scratch arrays; when R rows are too
    few (never for R >= 2 (m_p + m_q)) both sides are reported, which a caller must treat
    as a crossing.
    """
    a, b, c, d = plane[0], plane[1], plane[2], plane[3]
    cap = ring.shape[0]
    n = S[p + 1] - S[p]
    if n > cap:
        return True, True
    for k in range(n):
        v = PV[S[p] + k]
        ring[k, 0], ring[k, 1], ring[k, 2] = X[v, 0], X[v, 1], X[v, 2]
    # q's turning in xy, so that "inside" is on the left of its edges either way
    sq, eq = S[q], S[q + 1]
    area2 = 0.0
    for k in range(sq, eq):
        v0 = PV[k]
        v1 = PV[k + 1] if k + 1 < eq else PV[sq]
        area2 += X[v0, 0] * X[v1, 1] - X[v1, 0] * X[v0, 1]
    if area2 == 0.0:
        return False, False
    turn = 1.0 if area2 > 0.0 else -1.0
    src, dst = ring, spare
    for k in range(sq, eq):
        v0 = PV[k]
        v1 = PV[k + 1] if k + 1 < eq else PV[sq]
        x0, y0 = X[v0, 0], X[v0, 1]
        ex, ey = X[v1, 0] - x0, X[v1, 1] - y0
        m = 0
        for i in range(n):
            j = i + 1 if i + 1 < n else 0
            di = turn * (ex * (src[i, 1] - y0) - ey * (src[i, 0] - x0))
            dj = turn * (ex * (src[j, 1] - y0) - ey * (src[j, 0] - x0))
            if di >= 0.0:
                if m >= cap:
                    return True, True
                dst[m, 0], dst[m, 1], dst[m, 2] = src[i, 0], src[i, 1], src[i, 2]
                m += 1
            if (di >= 0.0) != (dj >= 0.0):
                if m >= cap:
                    return True, True
                t = di / (di - dj)
                for kk in range(3):
                    dst[m, kk] = src[i, kk] + t * (src[j, kk] - src[i, kk])
                m += 1
        src, dst = dst, src
        n = m
        if n == 0:
            return False, False
    pos = False
    neg = False
    for i in range(n):
        pos, neg = _count_side(a * src[i, 0] + b * src[i, 1] + c * src[i, 2] + d, eps, pos,
                               neg)
    return pos, neg


@kernel
def _depth_test(X, S, PV, PB, p, q, eps, vtol, ring, spare):
    """Script 10.3.2 for head p against q: _OK (p cannot cover q), _MOVE (q must be painted
    before p: the converse tests hold), or _SPLIT (p crosses q where they overlap in xy).
    When neither pair's tests hold, ``sides_over_overlap`` decides; ``ring`` and ``spare``
    are its scratch rows.

    Planes are oriented with c >= 0, so the eye (+z at infinity) is on their positive side;
    a plane with |c| <= vtol contains the eye, and then either side separates (§10.3.3 case 1).
    """
    # z, x, y extents (eq. 10.3): p wholly farther than q, or beside it
    if PB[p, ZMAX] <= PB[q, ZMIN] + eps:
        return _OK
    if PB[p, XMAX] <= PB[q, XMIN] + eps or PB[q, XMAX] <= PB[p, XMIN] + eps:
        return _OK
    if PB[p, YMAX] <= PB[q, YMIN] + eps or PB[q, YMAX] <= PB[p, YMIN] + eps:
        return _OK
    # the eye and p on opposite sides of h_q
    p_pos, p_neg = _sides(X, S, PV, p, PB, q, eps)
    q_vertical = PB[q, PLANE_C] <= vtol
    if not p_pos or (q_vertical and not p_neg):
        return _OK
    # the eye and q on the same side of h_p
    q_pos, q_neg = _sides(X, S, PV, q, PB, p, eps)
    p_vertical = PB[p, PLANE_C] <= vtol
    if not q_neg or (p_vertical and not q_pos):
        return _OK
    if not overlap_xy(X, S, PV, p, q, eps):
        return _OK
    # Swap(p, q): the same tests for the converse pair
    if PB[q, ZMAX] <= PB[p, ZMIN] + eps:
        return _MOVE
    if not q_pos or not p_neg:
        return _MOVE
    # each straddles the other's plane, which does not make them cross where they overlap:
    # the depths there decide (p nowhere in front of q there, nowhere behind it, or both)
    front, behind = sides_over_overlap(X, S, PV, p, q, PB[q], eps, ring, spare)
    if not front:
        return _OK
    if not behind:
        return _MOVE
    return _SPLIT


# ---- the heap of unmoved polygons, ordered on (min z, index) --------------------------------

@kernel
def _before(hk, hi, i, j):
    """Whether entry i of the heap comes before entry j: a smaller min z, or the same and a
    smaller index."""
    return hk[i] < hk[j] or (hk[i] == hk[j] and hi[i] < hi[j])


@kernel
def _swap(hk, hi, i, j):
    """Entries i and j of the heap change places."""
    hk[i], hk[j] = hk[j], hk[i]
    hi[i], hi[j] = hi[j], hi[i]


@kernel
def _heap_push(hk, hi, n, key, idx):
    hk[n] = key
    hi[n] = idx
    i = n
    while i > 0:
        parent = (i - 1) // 2
        if _before(hk, hi, i, parent):
            _swap(hk, hi, i, parent)
            i = parent
        else:
            break
    return n + 1


@kernel
def _heap_pop(hk, hi, n):
    n -= 1
    hk[0] = hk[n]
    hi[0] = hi[n]
    i = 0
    while True:
        left = 2 * i + 1
        if left >= n:
            break
        best = left
        if left + 1 < n and _before(hk, hi, left + 1, left):
            best = left + 1
        if _before(hk, hi, best, i):
            _swap(hk, hi, i, best)
            i = best
        else:
            break
    return n


# ---- the steps of the sort ------------------------------------------------------------------

@inline_kernel
def _enlist(PB, f, state, heap, grid):
    """Polygon f joins the list: into the heap (keys, indices, size) on its min z, and into
    the cells of the grid (origin, cell, shape, cell heads, entries and their count).
    Returns both, grown."""
    hk, hi, hn = heap
    gx0, gy0, cell, nx, ny, cell_head, e_next, e_poly, ne = grid
    state[f] = _HEAP
    hn = _heap_push(hk, hi, hn, PB[f, ZMIN], f)
    i0, i1, j0, j1 = cell_range(PB[f, XMIN], PB[f, XMAX], PB[f, YMIN], PB[f, YMAX], gx0, gy0,
                                cell, nx, ny)
    e_next, e_poly, ne = grid_insert(cell_head, e_next, e_poly, ne, f, i0, i1, j0, j1, nx)
    return (hk, hi, hn), (gx0, gy0, cell, nx, ny, cell_head, e_next, e_poly, ne)


@inline_kernel
def _presort(polys, n, PB, state, order, heap, grid):
    """Script 10.3.4, the pre-sort: the plane (turned to c >= 0) and box of each of the n
    input polygons (``polys`` = X, S, PV), then the heap on min z and the grid. Degenerate
    polygons cover nothing and are output first. Returns the heap, the number output, and
    the grid."""
    X, S, PV = polys
    n_out = 0
    for f in range(n):
        area2 = plane_box(X, S, PV, f, PB[f])
        if PB[f, PLANE_C] < 0.0:
            for k in range(4):
                PB[f, k] = -PB[f, k]
        if not area2 > 0.0:
            state[f] = _OUT
            order[n_out] = f
            n_out += 1
            continue
        heap, grid = _enlist(PB, f, state, heap, grid)
    return heap, n_out, grid


@inline_kernel
def _head(state, stack, sp, hk, hi, hn):
    """The head of the list: the top of the stack of moved polygons, else the heap's
    minimum (-1 when the list is empty); whether it is stacked; the stack's and the heap's
    sizes once the polygons split or painted since they were put there are dropped."""
    while sp > 0 and state[stack[sp - 1]] != _STACK:
        sp -= 1
    if sp > 0:
        return stack[sp - 1], True, sp, hn
    while hn > 0 and state[hi[0]] != _HEAP:
        hn = _heap_pop(hk, hi, hn)
    if hn == 0:
        return -1, False, sp, hn
    return hi[0], False, sp, hn


@inline_kernel
def _candidates(PB, state, stamp, query, p, grid, cand, eps):
    """A new head p's candidates into ``cand``: the polygons in the list sharing a grid cell
    with p, their boxes overlapping p's and not wholly nearer (eq. 10.3); ``stamp`` marks
    those seen for this query. Returns cand (grown), their number and the grid entries
    visited."""
    gx0, gy0, cell, nx, ny, cell_head, e_next, e_poly, _ = grid
    nc = 0
    visited = 0
    i0, i1, j0, j1 = cell_range(PB[p, XMIN], PB[p, XMAX], PB[p, YMIN], PB[p, YMAX], gx0, gy0,
                                cell, nx, ny)
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            c = j * nx + i
            prev = -1
            en = cell_head[c]
            while en >= 0:
                q = e_poly[en]
                nxt = e_next[en]
                visited += 1
                if state[q] == _DEAD or state[q] == _OUT:
                    # a split or painted polygon never comes back: unlink its entry, so that
                    # a query costs the cell's live polygons, not all it ever held
                    if prev < 0:
                        cell_head[c] = nxt
                    else:
                        e_next[prev] = nxt
                    en = nxt
                    continue
                prev = en
                en = nxt
                if q == p or stamp[q] == query:
                    continue
                stamp[q] = query
                if PB[p, ZMAX] <= PB[q, ZMIN] + eps:
                    continue
                if PB[p, XMAX] <= PB[q, XMIN] + eps or PB[q, XMAX] <= PB[p, XMIN] + eps:
                    continue
                if PB[p, YMAX] <= PB[q, YMIN] + eps or PB[q, YMAX] <= PB[p, YMIN] + eps:
                    continue
                cand = grow(cand, nc + 1)
                cand[nc] = q
                nc += 1
    return cand, nc, visited


@inline_kernel
def _stacked_conflict(pair, p, cand, nc, zkey, state, stack, sp, tol):
    """Script 10.3.2 between head p and its stacked candidates, at once: a conflict closes a
    cycle, and of those the highest on the stack (the shortest cycle) is kept. The heap's
    candidates move, in their order, to the front of ``cand``, their min z to ``zkey``.
    ``pair`` = (X, S, PV, PB, ring, spare), the pair test's arrays; ``tol`` = (eps, vtol).
    Returns (q or -1, its outcome, the heap's candidates, zkey (grown), pairs tested, stack
    entries walked)."""
    X, S, PV, PB, ring, spare = pair
    eps, vtol = tol
    q = -1
    code = _OK
    q_level = -1
    n_heap = 0
    tests = 0
    walked = 0
    zkey = grow(zkey, nc)
    for k in range(nc):
        r = cand[k]
        if state[r] != _STACK:
            cand[n_heap] = r
            zkey[n_heap] = PB[r, ZMIN]
            n_heap += 1
            continue
        tests += 1
        r_code = _depth_test(X, S, PV, PB, p, r, eps, vtol, ring, spare)
        if r_code == _OK:
            continue
        r_level = sp - 1
        while stack[r_level] != r:
            r_level -= 1
        walked += sp - r_level
        if r_level > q_level:
            q, code, q_level = r, r_code, r_level
    return q, code, n_heap, zkey, tests, walked


@inline_kernel
def _open_list(pool, levels, level, p, q, cand, zkey, n_heap):
    """Head p's list at stack level ``level``: its n_heap heap candidates in list order
    (min z), pool[lvl_cur:lvl_hi] past the list of the level below (``levels`` = lvl_poly,
    lvl_cur, lvl_hi); none when a stacked candidate q already conflicts. Returns the pool,
    grown."""
    lvl_poly, lvl_cur, lvl_hi = levels
    lo = lvl_hi[level - 1] if level > 0 else 0
    pool = grow(pool, lo + n_heap)
    if q >= 0:
        lvl_poly[level] = -1
        return pool
    by_z = np.argsort(zkey[:n_heap])
    for k in range(n_heap):
        pool[lo + k] = cand[by_z[k]]
    lvl_poly[level] = p
    lvl_cur[level] = lo
    lvl_hi[level] = lo + n_heap
    return pool


@inline_kernel
def _first_conflict(pair, p, pool, levels, level, state, child, tol):
    """The first of head p's list that it conflicts with (Script 10.3.2), or -1. Those
    before it leave the list: p does not cover them, nor ever will, nor their pieces; when p
    is the head again (what was moved above it painted) the list goes on from there.
    Nothing stacked below p has changed meanwhile, and a split polygon stands for its two
    pieces (``child``). Returns (q, its outcome, the pool (grown), pairs tested, entries
    walked)."""
    X, S, PV, PB, ring, spare = pair
    eps, vtol = tol
    lvl_poly, lvl_cur, lvl_hi = levels
    cur = lvl_cur[level]
    top = lvl_hi[level]
    q = -1
    code = _OK
    tests = 0
    walked = 0
    while cur < top:
        r = pool[cur]
        walked += 1
        if state[r] == _DEAD:
            pool = grow(pool, top + 1)
            pool[cur] = child[r]
            pool[top] = child[r] + 1
            top += 1
            continue
        if state[r] == _OUT:
            cur += 1
            continue
        tests += 1
        r_code = _depth_test(X, S, PV, PB, p, r, eps, vtol, ring, spare)
        if r_code != _OK:
            q, code = r, r_code
            break
        cur += 1
    lvl_cur[level] = cur
    lvl_hi[level] = top
    return q, code, pool, tests, walked


@inline_kernel
def _move_above(state, stack, lvl_poly, sp, p, on_stack, q):
    """Script 10.3.5: q must be painted before p, so it goes on the stack above p (p itself
    first when it is the heap's head). Returns the stack's size."""
    if not on_stack:
        state[p] = _STACK
        stack[sp] = p
        sp += 1
    state[q] = _STACK
    stack[sp] = q
    lvl_poly[sp] = -1
    return sp + 1


@inline_kernel
def _cut_in_cycle(X, S, PV, PB, q, state, stack, sp, eps):
    """A cycle closed by the stacked q whose closing pair does not cut: the first pair (a, b)
    of the cycle's stacked polygons where b's plane cuts a. Returns (a, b, pairs tested), or
    (-1, -1, pairs tested). A long cycle costs the square of its length, counted as work."""
    k = sp - 1
    while stack[k] != q:
        k -= 1
    tests = 0
    for ia in range(k, sp):
        a = stack[ia]
        if state[a] != _STACK:
            continue
        for ib in range(k, sp):
            b = stack[ib]
            if b == a or state[b] != _STACK:
                continue
            tests += 1
            a_pos, a_neg = _sides(X, S, PV, a, PB, b, eps)
            if a_pos and a_neg:
                return a, b, tests
    return -1, -1, tests


@inline_kernel
def _cut_pair(X, S, PV, PB, p, q, q_stacked, state, stack, sp, eps):
    """Fig. 10.25: which polygon to split (the victim) and by whose plane (the knife) when p
    and q conflict both ways: p by q's plane if it cuts p, else q by p's, else, in a cycle,
    another pair of it. Returns (victim, knife, pairs tested), victim and knife -1 when no
    plane cuts."""
    p_pos, p_neg = _sides(X, S, PV, p, PB, q, eps)
    if p_pos and p_neg:
        return p, q, 1
    q_pos, q_neg = _sides(X, S, PV, q, PB, p, eps)
    if q_pos and q_neg:
        return q, p, 2
    if q_stacked:
        return _cut_in_cycle(X, S, PV, PB, q, state, stack, sp, eps)
    return -1, -1, 2


@inline_kernel
def _unstack_above(victim, state, stack, sp, PB, hk, hi, hn):
    """A stacked victim is split: the chain above it no longer holds, so the polygons
    stacked above it go back to the heap. Returns the (grown) heap, its size and the stack's
    new size (the victim's place)."""
    k = sp - 1
    while stack[k] != victim:
        k -= 1
    hk = grow(hk, hn + sp - k + 2)
    hi = grow(hi, hn + sp - k + 2)
    for kk in range(k + 1, sp):
        r = stack[kk]
        if state[r] == _STACK:
            state[r] = _HEAP
            hn = _heap_push(hk, hi, hn, PB[r, ZMIN], r)
    return hk, hi, hn, k


@kernel
def _split_victim(batch, PB, lists, heap, grid, cutting, victim, knife, p, counts, eps):
    """Fig. 10.25: polygon ``victim`` of the batch (X, A, S, PV, F) cut by the plane of
    ``knife`` (head p's pair) into polygons npoly (above) and npoly + 1 (below), which take
    its place in the heap and the grid; a stacked victim first unstacks the polygons above
    it. ``lists`` = (state, stamp, stack, order), ``cutting`` = (dist, cut) scratch,
    ``counts`` = (vertices, polygons, stack size). Returns the batch, PB, lists, heap, grid
    and cutting, grown, and the vertex count and stack size."""
    state, stamp, stack, order = lists
    nv, npoly, sp = counts
    m = batch[2][victim + 1] - batch[2][victim]
    batch = room_for_pieces(batch, nv, npoly, 1, m)
    X, S, PV = batch[0], batch[2], batch[3]
    PB = grow(PB, npoly + 2)
    state = grow(state, npoly + 2)
    stamp = grow(stamp, npoly + 2)
    stack = grow(stack, npoly + 2)
    order = grow(order, npoly + 2)
    hk, hi, hn = heap
    hk = grow(hk, hn + 2)
    hi = grow(hi, hn + 2)
    cutting = (grow(cutting[0], m), grow(cutting[1], m))
    knife_plane = (PB[knife, PLANE_A], PB[knife, PLANE_B], PB[knife, PLANE_C], PB[knife, PLANE_D])
    nv = split_by_plane(batch, victim, knife_plane, eps, nv, npoly, cutting)
    if state[victim] == _STACK and victim != p:
        hk, hi, hn, sp = _unstack_above(victim, state, stack, sp, PB, hk, hi, hn)
    state[victim] = _DEAD
    heap = (hk, hi, hn)
    for piece in range(npoly, npoly + 2):
        # a piece lies in its parent's plane: inherit it rather than refit a sliver
        plane_box(X, S, PV, piece, PB[piece])
        for k in range(4):
            PB[piece, k] = PB[victim, k]
        stamp[piece] = 0
        heap, grid = _enlist(PB, piece, state, heap, grid)
    return batch, PB, (state, stamp, stack, order), heap, grid, cutting, nv, sp


@inline_kernel
def _room_after_split(levels, child, victim, npoly, S, max_m, scratch):
    """Room for the pieces npoly and npoly + 1 of ``victim`` in the lists of the levels and
    in ``child``, which remembers its first piece, and pair-test scratch rows (ring, spare)
    for their vertices. Returns the levels, child, the largest polygon and the scratch."""
    levels = (grow(levels[0], npoly + 2), grow(levels[1], npoly + 2), grow(levels[2], npoly + 2))
    child = grow(child, npoly + 2)
    child[victim] = npoly
    for piece in range(npoly, npoly + 2):
        if S[piece + 1] - S[piece] > max_m:
            max_m = S[piece + 1] - S[piece]
            scratch = (np.empty((4 * max_m, 3)), np.empty((4 * max_m, 3)))
    return levels, child, max_m, scratch


@kernel
def _regrid(PB, state, npoly, e_next, e_poly):
    """A new grid over the boxes of the polygons still in the list (heap or stack), cells
    about twice their typical box (``grid.grid_shape``): split pieces are smaller than
    the polygons the grid was made for. Returns the grid (origin, cell, shape, cell heads)
    and its entries."""
    live = 0
    for f in range(npoly):
        if state[f] == _HEAP or state[f] == _STACK:
            live += 1
    size = np.empty(larger(live, 1))
    x0 = y0 = np.inf
    x1 = y1 = -np.inf
    k = 0
    for f in range(npoly):
        if state[f] == _HEAP or state[f] == _STACK:
            size[k] = larger(PB[f, XMAX] - PB[f, XMIN], PB[f, YMAX] - PB[f, YMIN])
            k += 1
            x0, x1 = smaller(x0, PB[f, XMIN]), larger(x1, PB[f, XMAX])
            y0, y1 = smaller(y0, PB[f, YMIN]), larger(y1, PB[f, YMAX])
    if live == 0:
        return 0.0, 0.0, 1.0, 1, 1, -np.ones(1, np.int64), e_next, e_poly, 0
    cell, nx, ny = grid_shape(x0, y0, x1, y1, median(size[:live]), live, 1e-12)
    cell_head = -np.ones(nx * ny, np.int64)
    ne = 0
    for f in range(npoly):
        if state[f] == _HEAP or state[f] == _STACK:
            i0, i1, j0, j1 = cell_range(PB[f, XMIN], PB[f, XMAX], PB[f, YMIN], PB[f, YMAX],
                                        x0, y0, cell, nx, ny)
            e_next, e_poly, ne = grid_insert(cell_head, e_next, e_poly, ne, f, i0, i1, j0,
                                             j1, nx)
    return x0, y0, cell, nx, ny, cell_head, e_next, e_poly, ne


# ---- the depth-sort -------------------------------------------------------------------------

@kernel
def _depth_sort(batch, first_grid, tol, limits):
    """Scripts 10.3.2-10.3.6 over the flat batch (X, A, S, PV, FACE); see the module
    docstring for the list. ``first_grid`` = (x0, y0, cell, nx, ny), ``tol`` = (eps, vtol),
    ``limits`` = (max_splits, max_work).

    Returns the grown arrays, the counts, the output order and the counters
    (pair tests, splits, moves, unresolved cycles, degenerate polygons, work, and 1 when
    the work passed ``max_work``, 2 when a split past ``max_splits`` was needed: the sort
    stopped).
    """
    eps = tol[0]
    max_splits, max_work = limits
    n0 = len(batch[2]) - 1
    nv = batch[0].shape[0]
    npoly = n0
    Xg, Ag, Sg, PVg, Fg = batch_with_room(batch[0], batch[1], batch[2], batch[3], batch[4])
    cap = Fg.shape[0]
    PB = np.empty((cap, PLANE_BOX_WIDTH))
    state = np.empty(cap, np.int64)
    stamp = np.zeros(cap, np.int64)
    stack = np.empty(cap, np.int64)
    order = np.empty(cap, np.int64)
    cand = np.empty(64, np.int64)
    zkey = np.empty(64)
    # the list of each stack level's polygon (and of the heap's head, level 0): its
    # candidates not yet known to be painted safely before it, pool[lvl_cur:lvl_hi]
    pool = np.empty(256, np.int64)
    levels = (-np.ones(cap, np.int64), np.zeros(cap, np.int64), np.zeros(cap, np.int64))
    # the first of the two pieces of each split polygon
    child = -np.ones(cap, np.int64)
    max_m = 3
    for f in range(n0):
        max_m = larger(max_m, Sg[f + 1] - Sg[f])
    scratch = (np.empty((4 * max_m, 3)), np.empty((4 * max_m, 3)))
    cutting = (np.empty(8, np.float64), np.empty(8, np.int64))
    gx0, gy0, cell, nx, ny = first_grid
    grid = (gx0, gy0, cell, nx, ny, -np.ones(nx * ny, np.int64), np.empty(4 * n0 + 16, np.int64),
            np.empty(4 * n0 + 16, np.int64), 0)
    (hk, hi, hn), n_out, grid = _presort((Xg, Sg, PVg), n0, PB, state, order,
                                         (np.empty(cap), np.empty(cap, np.int64), 0), grid)
    n_degenerate = n_out
    sp = query = tests = splits = moves = unresolved = 0
    # grid entries visited or made, candidates and pair tests: past max_work the sort gives
    # up (over budget)
    work = 0
    over_budget = 0
    regrid_at = 2 * n0
    while True:
        if work > max_work:
            over_budget = 1
            break
        if npoly >= regrid_at:
            grid = _regrid(PB, state, npoly, grid[6], grid[7])
            work += grid[8]
            regrid_at = 2 * npoly
        p, on_stack, sp, hn = _head(state, stack, sp, hk, hi, hn)
        if p < 0:
            break
        level = sp - 1 if on_stack else 0
        pair = (Xg, Sg, PVg, PB, scratch[0], scratch[1])
        q = -1
        code = _OK
        q_stacked = False
        if not (on_stack and levels[0][level] == p):
            # a new head: the stacked candidates are tested at once, the heap's become its list
            query += 1
            cand, nc, visited = _candidates(PB, state, stamp, query, p, grid, cand, eps)
            q, code, n_heap, zkey, n_tests, walked = _stacked_conflict(pair, p, cand, nc, zkey,
                                                                       state, stack, sp, tol)
            q_stacked = q >= 0
            tests += n_tests
            work += visited + walked + nc
            pool = _open_list(pool, levels, level, p, q, cand, zkey, n_heap)
        if q < 0:
            q, code, pool, n_tests, walked = _first_conflict(pair, p, pool, levels, level, state,
                                                             child, tol)
            tests += n_tests
            work += walked
        if q >= 0 and code == _MOVE and not q_stacked:
            sp = _move_above(state, stack, levels[0], sp, p, on_stack, q)
            moves += 1
            continue
        # q cannot simply move: a cycle (q already moved) or two planes cutting each other,
        # so split one of a pair (Fig. 10.25)
        victim = -1
        knife = -1
        if q >= 0:
            if splits >= max_splits:
                # a picture painted from here on could be wrong: stop instead
                over_budget = 2
                break
            victim, knife, cut_tests = _cut_pair(Xg, Sg, PVg, PB, p, q, q_stacked, state, stack,
                                                 sp, eps)
            work += cut_tests
        if victim < 0:
            # nothing to paint first, or a cycle that no plane of the pair opens: paint p (the
            # wrapper refuses an order with unresolved cycles)
            if q >= 0:
                unresolved += 1
            state[p] = _OUT
            order[n_out] = p
            n_out += 1
            if on_stack:
                sp -= 1
            continue
        batch_g, PB, lists, heap, grid, cutting, nv, sp = _split_victim(
            (Xg, Ag, Sg, PVg, Fg), PB, (state, stamp, stack, order), (hk, hi, hn), grid, cutting,
            victim, knife, p, (nv, npoly, sp), eps)
        Xg, Ag, Sg, PVg, Fg = batch_g
        state, stamp, stack, order = lists
        hk, hi, hn = heap
        splits += 1
        levels, child, max_m, scratch = _room_after_split(levels, child, victim, npoly, Sg, max_m,
                                                          scratch)
        npoly += 2

    counters = np.array([tests, splits, moves, unresolved, n_degenerate, work, over_budget],
                        np.int64)
    return Xg[:nv], Ag[:nv], Sg[:npoly + 1], PVg[:Sg[npoly]], Fg[:npoly], order[:n_out], counters


def _grid(xy: np.ndarray, start: np.ndarray):
    """Origin, cell size and shape of a grid whose cells are about a typical polygon's box,
    from the polygons' (N, 2) points in CSR order."""
    if len(xy) == 0:
        return 0.0, 0.0, 1.0, 1, 1
    # a picture all at one point still gets cells of a positive size
    return grid_over(xy_boxes(xy, start), 1e-12)


def work_limit(n: int, budget: float = 1.0) -> int:
    """The default work allowed for sorting n polygons: grid entries visited or made, plus
    candidates and pairs tested. Scenes of bounded depth complexity need a few per n log2 n;
    soups of intersecting triangles far more, growing faster than n^2 (bench/README.md
    "Figures behind the code's choices"). The base lets small scenes of any kind through."""
    return int(min(budget * (WORK_BASE + WORK_PER_POLYGON * n * np.log2(n + 2)), 2 ** 62))


WORK_BASE = 300_000_000
WORK_PER_POLYGON = 200


def split_limit(n: int, budget: float = 1.0) -> int:
    """The default number of splits allowed for sorting n polygons. Meshes need few or none
    (bench/README.md "Figures behind the code's choices"); every split adds a polygon to
    sort, so a scene whose polygons all cut each other needs splits growing far faster than
    n, and the limit stops it at about 8 per polygon."""
    return int(min(budget * (SPLITS_BASE + SPLITS_PER_POLYGON * n), 2 ** 62))


SPLITS_BASE = 64
SPLITS_PER_POLYGON = 8


def depth_sort(polys: Polys, eps: float = TOL.npc_on_plane, max_splits: int | None = None,
               max_work: int | None = None):
    """Back-to-front order of NPC polygons by Newell's depth-sort (Scripts 10.3.2-10.3.6).

    Parameters
    ----------
    polys : Polys, space 'npc' (or 'device'), convex, clipped and culled, in any order.
        ``xyzw[:, :3]`` are the coordinates tested; ``xyzw[:, 3]`` is clip w (1 for parallel
        projections), used to interpolate attributes of cut vertices perspective-correctly.
    eps : float, distance within which a vertex is on a plane and projections are said to
        touch rather than overlap, in units of the picture's extent (x and y are scaled by a
        power of two into [-1, 1] for the tests, so the order does not depend on the scale).
    max_splits : int, optional; the sort raises ``WorkLimitError`` when it needs a split
        past this many. Default ``split_limit(n)``.
    max_work : int, optional; the sort raises ``WorkLimitError`` once its work (grid entries
        visited or made, candidates and pairs tested) passes this. Default
        ``work_limit(n)``.

    A cycle that no plane of its polygons opens (it would be painted in list order, which
    can be wrong) raises ``RenderError``: a returned order has ``unresolved`` 0.

    Returns
    -------
    Polys : same space and attributes, polygons farthest first; split pieces carry the source
        ``face`` and new vertices are appended to ``xyzw`` and ``attr``.
    stats : dict with n_in, n_out, splits, pair_tests, moves, unresolved, degenerate, work,
        seconds.
    """
    if polys.space not in ("npc", "device"):
        raise ValueError(f"depth_sort works in NPC or device space, not {polys.space!r}")
    t0 = time.perf_counter()
    n = polys.n_faces
    if max_splits is None:
        max_splits = split_limit(n)
    if max_work is None:
        max_work = work_limit(n)
    # the tolerances are distances in units of the picture: scale x and y by a power of two
    # (exactly, so the order cannot change) to bring them within [-1, 1]; z already is
    xyzw = np.array(polys.xyzw, dtype=np.float64)
    scale = power_of_two_extent(xyzw[polys.vert, :2] if len(polys.vert) else xyzw[:0, :2])
    xyzw[:, :2] /= scale
    gx0, gy0, cell, nx, ny = _grid(xyzw[polys.vert, :2], polys.start)
    X, A, S, PV, F, order, counters = _depth_sort(
        (xyzw, *flat_arrays(polys)), (gx0, gy0, cell, nx, ny), (float(eps), TOL.edge_on),
        (int(max_splits), int(min(max_work, 2 ** 62))))
    tests, splits, moves, unresolved, degenerate, work, over = (int(c) for c in counters)
    if over == 1:
        raise WorkLimitError(
            f"depth-sort stopped after {work:,} steps on {n:,} polygons (limit "
            f"{max_work:,}): "
            "the polygons overlap too much for --hsr depthsort; use --hsr zbuffer, or "
            "--hsr-budget to allow more work")
    if over == 2:
        raise WorkLimitError(
            f"depth-sort stopped at its limit of {max_splits:,} splits on {n:,} polygons: "
            "the polygons cut each other too much for --hsr depthsort; use --hsr zbuffer "
            "or --hsr bsp, or --hsr-budget to allow more splits")
    if unresolved:
        raise RenderError(
            f"depth-sort could not order {unresolved:,} cycles of polygons that no plane of "
            f"theirs separates ({n:,} polygons): use --hsr bsp or --hsr zbuffer")
    # the polygons in their order, without the split ones: their cut vertices left inside
    # neighbours' edges join those edges (no seam opens)
    S, PV = select_csr(S, PV, order)
    X, A, S, PV, t_junctions = close_t_junctions(X, A, S, PV, polys.n_vertices, eps)
    out = grown_batch(polys, X, A, S, PV, F[order], scale, 2)
    stats = {"n_in": n, "n_out": out.n_faces, "splits": splits, "pair_tests": tests,
             "moves": moves, "unresolved": unresolved, "degenerate": degenerate, "work": work,
             "t_junctions": t_junctions,
             "seconds": time.perf_counter() - t0}
    return out, stats

"""Binary space partition of a world-space batch, and its traversals (§10.3.5).

The tree is built once per scene in world coordinates and reused for every view (scene
coherence): only the traversal depends on the eye.

Construction. The root of every subtree is the plane of one of ``candidates`` polygons drawn
at random from the subtree's list, the one minimising ``split_weight * splits + |above -
below|``: few new polygons, and halves of similar size. The book tries 4-8 candidates; the
default here is 24 with a split weight of 8, because the tree is built once per scene while
every polygon a split adds is drawn in every frame (on the Stanford bunny 6 candidates and
weight 4 leave 2.3 times the input polygons, 24 and 8 leave 1.9 times, for about 2.4 times
the build time). When the list is long the candidates are scored on a random sample of it,
so choosing a root costs O(candidates * sample) rather than O(candidates * n). Polygons are
classified from their bounding boxes when a box clears the plane, which the lists carry
along row for row so that a list is read in order. Polygons spanning the plane are
split (attributes interpolated along the cut edges, face ids kept); polygons lying in it
(within ``eps``) are stored at the node. Randomness comes from a splitmix64 stream seeded by a
``numpy.random.Generator``, so the same seed gives the same tree. After the build, a cut
vertex that lies inside a neighbour's edge is inserted into it (``seams``), so that split
pieces and their unsplit neighbours still meet edge to edge in the picture. The tree
records where each vertex it made comes from (the two vertices of the edge it was cut or
inserted on, and the weight its attributes were interpolated with: ``VertexOrigins``), so
that values the tree cannot hold, because they depend on the eye (Gouraud's lit colours),
are computed at the scene's vertices only and carried to its own (``BSPTree.carry``).

Everything is iterative over flat arrays: the lists of the pending subtrees live in one
buffer used as a stack (the list being split is always the last one in it, so its children
overwrite it), which keeps memory linear even for a convex polyhedron, whose tree is a chain
of depth n.

Storage. ``node_plane`` (n, 4) unit planes a x + b y + c z + d = 0, ``node_child`` (n, 2)
child indices below / above (-1 for none), ``node_start`` (n + 1,) CSR of each node's
coplanar polygons, which are stored in node order in ``polys``.

Traversal (Scripts 10.3.8 and 10.3.9). The eye is a homogeneous point (x, y, z, w), so the
side of a plane is the sign of ``plane . eye`` both for a centre of projection (w = 1) and for
the point at infinity of a parallel projection (w = 0, the direction towards the viewer).
Back-to-front visits the subtree on the far side, the node, then the near side; front-to-back
is its exact reverse (also inside a node). The walk needs no stack: with the size of every
subtree known (counted once per tree), one pass over the nodes from the root down gives each
node its place in the output, and the polygons are then copied there in parallel.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..kernels.arrays import batch_with_room, grow, room_for_pieces
from ..model.batch import Polys, flat_arrays, grown_batch
from ..errors import WorkLimitError
from ..kernels.geometry import PLANE_BOX_WIDTH, XMAX, XMIN, YMAX, YMIN, ZMAX, ZMIN
from ..kernels.geometry import (edge_cut, newell_normals, normalised_points, plane_box,
                                power_of_two_extent, split_by_plane)
from ..kernels.scalars import larger, smaller
from ..runtime.blocks import over_items
from ..runtime.jit import inline_kernel, items_kernel, kernel
from ..tolerance import TOL
from .seams import close_t_junctions

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31 = np.uint64(30), np.uint64(27), np.uint64(31)

# classification of a polygon against a node's plane: bit 0 above, bit 1 below
_ON, _ABOVE, _BELOW, _SPAN = 0, 1, 2, 3
# columns of a pending subtree: its list's offset and length in ids, parent node, side, depth
_OFF, _CNT, _PARENT, _SIDE, _DEPTH = range(5)


@kernel
def _rand_below(rng, n):
    """A splitmix64 draw reduced to [0, n)."""
    rng[0] += _GOLDEN
    z = rng[0]
    z = (z ^ (z >> _S30)) * _MIX1
    z = (z ^ (z >> _S27)) * _MIX2
    z = z ^ (z >> _S31)
    return np.int64(z % np.uint64(n))


@kernel
def _put_box(PB, f, LB, i):
    """Row i of the list boxes: centre and half extents of polygon f's box."""
    LB[i, 0] = 0.5 * (PB[f, XMIN] + PB[f, XMAX])
    LB[i, 1] = 0.5 * (PB[f, YMIN] + PB[f, YMAX])
    LB[i, 2] = 0.5 * (PB[f, ZMIN] + PB[f, ZMAX])
    LB[i, 3] = 0.5 * (PB[f, XMAX] - PB[f, XMIN])
    LB[i, 4] = 0.5 * (PB[f, YMAX] - PB[f, YMIN])
    LB[i, 5] = 0.5 * (PB[f, ZMAX] - PB[f, ZMIN])


# ---- the steps of the construction ----------------------------------------------------------

@inline_kernel
def _side_of(plane, LB, i, X, S, PV, q, tol):
    """Where polygon q, row i of the list, lies against ``plane`` (a, b, c, d, |a|, |b|,
    |c|): _ABOVE or _BELOW when its box clears the plane by more than eps + slack
    (``tol``), else from its vertices, bit 0 for one above (> eps), bit 1 for one below
    (_ON, _ABOVE, _BELOW or _SPAN)."""
    pa, pb, pc, pd, aa, ab, ac = plane
    eps, slack = tol
    dc = pa * LB[i, 0] + pb * LB[i, 1] + pc * LB[i, 2] + pd
    rad = aa * LB[i, 3] + ab * LB[i, 4] + ac * LB[i, 5] + slack
    if dc - rad > eps:
        return np.int64(_ABOVE)
    if dc + rad < -eps:
        return np.int64(_BELOW)
    hi = -np.inf
    lo = np.inf
    for kv in range(S[q], S[q + 1]):
        v = PV[kv]
        sd = pa * X[v, 0] + pb * X[v, 1] + pc * X[v, 2] + pd
        hi = larger(hi, sd)
        lo = smaller(lo, sd)
    return np.int64(hi > eps) + 2 * np.int64(lo < -eps)


@inline_kernel
def _root_plane(PB, r):
    """Polygon r's plane as ``_side_of`` takes it: (a, b, c, d, |a|, |b|, |c|)."""
    pa, pb, pc, pd = PB[r, 0], PB[r, 1], PB[r, 2], PB[r, 3]
    return pa, pb, pc, pd, abs(pa), abs(pb), abs(pc)


@inline_kernel
def _first_list(PB, keep):
    """The root's list: the kept polygons in order, with their boxes (room for 2 n + 16
    entries). Returns ids, the boxes LB and the list's length."""
    n0 = len(keep)
    ids = np.empty(2 * n0 + 16, np.int64)
    LB = np.empty((2 * n0 + 16, 6))
    m = 0
    for f in range(n0):
        if keep[f]:
            ids[m] = f
            _put_box(PB, f, LB, m)
            m += 1
    return ids, LB, m


@inline_kernel
def _draw_candidates(ids, LB, off, cnt, n_cand, rng):
    """Move n_cand distinct random entries of the list to its front (a partial
    Fisher-Yates shuffle); returns how many there are (at most the list's length)."""
    nc = smaller(n_cand, cnt)
    for c in range(nc):
        j = c + _rand_below(rng, cnt - c)
        ids[off + c], ids[off + j] = ids[off + j], ids[off + c]
        for kk in range(6):
            LB[off + c, kk], LB[off + j, kk] = LB[off + j, kk], LB[off + c, kk]
    return nc


@inline_kernel
def _draw_sample(sample, off, cnt, rng):
    """The list positions that score the candidates: all of them, or a random sample when
    the list is longer than ``sample`` (the same for every candidate). Returns its size."""
    n_sample = smaller(cnt, sample.shape[0])
    if n_sample < cnt:
        for k in range(n_sample):
            sample[k] = off + _rand_below(rng, cnt)
    else:
        for k in range(n_sample):
            sample[k] = off + k
    return n_sample


@inline_kernel
def _choose_root(PB, polys, lists, off, cnt, rng, sample, choice, tol):
    """§10.3.5, "Tree construction": the position in the list (ids, LB) at ``off`` of the
    root polygon, the best of n_cand random candidates (``choice`` = n_cand, split_weight),
    and the polygons scored. ``polys`` = (X, S, PV), ``tol`` = (eps, slack).

    A candidate's cost is split_weight * splits + |above - below| of its plane over the
    sample. Scoring stops early when the cost cannot beat the best any more (the imbalance
    changes by at most one per polygon left, splits only grow).
    """
    X, S, PV = polys
    ids, LB = lists
    n_cand, split_weight = choice
    nc = _draw_candidates(ids, LB, off, cnt, n_cand, rng)
    n_sample = _draw_sample(sample, off, cnt, rng)
    best = 0
    best_cost = np.inf
    scored = 0
    for c in range(nc if nc > 1 else 0):
        r = ids[off + c]
        plane = _root_plane(PB, r)
        above = below = spans = 0
        for k in range(n_sample):
            scored += 1
            if k & 15 == 15 and best_cost < np.inf:
                left = abs(above - below) - (n_sample - k)
                if split_weight * spans + larger(left, 0) >= best_cost:
                    break
            i = sample[k]
            q = ids[i]
            if q == r:
                continue
            cls = _side_of(plane, LB, i, X, S, PV, q, tol)
            above += cls & _ABOVE
            below += cls >> 1
            spans += np.int64(cls == _SPAN)
        cost = split_weight * spans + abs(above - below)
        if cost < best_cost:
            best_cost = cost
            best = c
    return best, scored


@inline_kernel
def _add_node(node_plane, node_child, node_start, node, PB, root, parent, side):
    """Node ``node``: the root polygon's plane, no children yet, the child of ``parent`` on
    ``side`` (0 below, 1 above). Returns the (grown) node arrays."""
    if node + 1 > node_plane.shape[0]:
        node_plane = grow(node_plane, node + 1)
        node_child = grow(node_child, 2 * node_plane.shape[0])
        node_start = grow(node_start, node_plane.shape[0] + 1)
    for k in range(4):
        node_plane[node, k] = PB[root, k]
    node_child[2 * node] = -1
    node_child[2 * node + 1] = -1
    if parent >= 0:
        node_child[2 * parent + side] = node
    return node_plane, node_child, node_start


@inline_kernel
def _classify(PB, root, polys, lists, off, cnt, tol, code):
    """Every polygon of the list (ids, LB) at ``off`` against the root's plane into
    ``code``. Returns how many lie on it, above it and across it, and the vertices of those
    across."""
    X, S, PV = polys
    ids, LB = lists
    plane = _root_plane(PB, root)
    n_on = n_above = n_span = 0
    span_verts = 0
    for k in range(cnt):
        i = off + k
        q = ids[i]
        cls = np.int64(_ON) if q == root else _side_of(plane, LB, i, X, S, PV, q, tol)
        code[k] = cls
        if cls == _ON:
            n_on += 1
        elif cls == _ABOVE:
            n_above += 1
        elif cls == _SPAN:
            n_span += 1
            span_verts += S[q + 1] - S[q]
    return n_on, n_above, n_span, span_verts


@inline_kernel
def _push_children(pending, wn, off, n_a, n_b, node, depth):
    """The node's non-empty child lists become pending subtrees (their lists at ``off``, the
    above one first); the below one is pushed last, so it is popped (and its list, the last
    in the buffer, overwritten) first. Returns the (grown) pending table and its size."""
    if wn + 2 > pending.shape[0]:
        pending = grow(pending, wn + 2)
    for child_side in (1, 0):
        c_off = off if child_side == 1 else off + n_a
        c_cnt = n_a if child_side == 1 else n_b
        if c_cnt == 0:
            continue
        pending[wn, _OFF] = c_off
        pending[wn, _CNT] = c_cnt
        pending[wn, _PARENT] = node
        pending[wn, _SIDE] = child_side
        pending[wn, _DEPTH] = depth + 1
        wn += 1
    return pending, wn


@inline_kernel
def _record_cuts(X, S, PV, q, m, dist, cut, nv0, org, org_w):
    """The two vertices and the attribute weight of each vertex ``split_by_plane`` just cut
    on an edge of polygon q (``cut``, ``dist``: its scratch arrays): row r - nv0 of ``org``
    and ``org_w`` for vertex r. Returns the (grown) arrays."""
    s = S[q]
    for i in range(m):
        r = cut[i]
        if r < 0:
            continue
        j = i + 1 if i + 1 < m else 0
        va, vb = PV[s + i], PV[s + j]
        _, u, _ = edge_cut(X, va, vb, dist[i], dist[j])
        org = grow(org, r - nv0 + 1)
        org_w = grow(org_w, r - nv0 + 1)
        org[r - nv0, 0], org[r - nv0, 1] = va, vb
        org_w[r - nv0] = u
    return org, org_w


@kernel
def _carry(values, first, parent, weight):
    """Rows ``first`` on of ``values`` made as the tree made its vertices, in that order:
    row first + i = row parent[i, 0] + weight[i] (row parent[i, 1] - row parent[i, 0]),
    from rows made before it (the interpolation of ``split_by_plane``'s attributes)."""
    for i in range(len(weight)):
        a, b = parent[i, 0], parent[i, 1]
        u = weight[i]
        for c in range(values.shape[1]):
            values[first + i, c] = values[a, c] + u * (values[b, c] - values[a, c])


# ---- the construction -----------------------------------------------------------------------

@inline_kernel
def _first_pending(m):
    """The table of pending subtrees, holding the root's list of m polygons when there is
    one. Returns the table and its size."""
    pending = np.empty((64, 5), np.int64)
    if m == 0:
        return pending, 0
    pending[0, _OFF], pending[0, _CNT], pending[0, _PARENT] = 0, m, -1
    pending[0, _SIDE], pending[0, _DEPTH] = 0, 1
    return pending, 1


@inline_kernel
def _split_spanning(batch, PB, q, plane, eps, nv, npoly, cutting, nv0, origins):
    """Fig. 10.25: polygon q across the root's ``plane`` cut into polygons npoly (above)
    and npoly + 1 (below), which inherit q's plane; where each cut vertex came from goes to
    ``origins`` (org, org_w, its rows from vertex nv0 on). Returns the vertex count and the
    (grown) scratch arrays and origins."""
    X, A, S, PV, F = batch
    dist, cut = cutting
    msz = S[q + 1] - S[q]
    if dist.shape[0] < msz:
        dist = np.empty(msz)
        cut = np.empty(msz, np.int64)
    nv = split_by_plane(batch, q, plane, eps, nv, npoly, (dist, cut))
    # where each cut vertex came from, for values the tree does not carry
    org, org_w = _record_cuts(X, S, PV, q, msz, dist, cut, nv0, origins[0], origins[1])
    for piece in range(npoly, npoly + 2):
        # a piece lies in its parent's plane: inherit it rather than refit a sliver
        plane_box(X, S, PV, piece, PB[piece])
        for kk in range(4):
            PB[piece, kk] = PB[q, kk]
    return nv, (dist, cut), (org, org_w)


@inline_kernel
def _chain_goes_on(chain, n_on, n_span, n_a, n_b, work):
    """The chain of nodes that split nothing and leave one side empty (the faces of a convex
    surface), ``chain`` = (its length, the polygons its nodes took off their lists), after
    this node (n_on polygons on its plane, n_span across it, lists n_a above and n_b below)
    and the work its remaining steps are estimated at (0 before ``CHAIN_STEPS`` nodes): each
    node classifies what is left of the list, which loses taken / length polygons a node."""
    if not (n_span == 0 and (n_a == 0 or n_b == 0) and n_a + n_b > 0):
        return (0, 0), 0
    length, taken = chain[0] + 1, chain[1] + n_on
    if length < CHAIN_STEPS:
        return (length, taken), 0
    left = n_a + n_b
    return (length, taken), work + (left * left * length) // (2 * taken)


@kernel
def _build(batch, keep, tol, seed, choice, limits):
    """Build the tree of the batch (X, A, S, PV, FACE); returns the grown polygon arrays,
    the node arrays and the counters. ``tol`` = (eps, slack), ``choice`` = (n_cand,
    split_weight, sample_cap), ``limits`` = (max_work, max_polys).

    The lists of the pending subtrees live in ``ids`` (polygon indices) and, row for row, in
    ``LB`` (the centre and half extents of each polygon's box), so that classifying a list
    reads memory in order: a box clear of the plane by more than ``eps + slack`` decides
    without the polygon's vertices, and ``slack`` bounds the rounding of both computations,
    so the answer is always the vertex test's.

    ``work`` counts the polygons scored and classified; the build stops (flag 1) when it
    passes ``max_work``, or (flag 2) when the tree holds more than ``max_polys`` polygons,
    or (flag 3) as soon as it is a chain (``CHAIN_STEPS`` nodes in a row whose plane leaves
    every other polygon of its list on one side, unsplit: the faces of a convex surface)
    whose remaining steps, at the polygons each node has taken off its list so far, would
    pass ``max_work``: a count, so the refusal does not depend on the machine.
    """
    eps = tol[0]
    max_work, max_polys = limits
    nv = nv0 = batch[0].shape[0]
    npoly = len(batch[2]) - 1
    Xg, Ag, Sg, PVg, Fg = batch_with_room(batch[0], batch[1], batch[2], batch[3], batch[4])
    origins = (np.empty((16, 2), np.int64), np.empty(16))
    PB = np.empty((Fg.shape[0], PLANE_BOX_WIDTH))
    for f in range(npoly):
        plane_box(Xg, Sg, PVg, f, PB[f])
    rng = np.empty(1, np.uint64)
    rng[0] = np.uint64(seed)
    ids, LB, m = _first_list(PB, keep)
    code = np.empty(m + 16, np.int64)
    sample = np.empty(choice[2], np.int64)
    cutting = (np.empty(8), np.empty(8, np.int64))
    pending, wn = _first_pending(m)
    node_plane = np.empty((64, 4))
    node_child = np.empty(128, np.int64)
    node_start = np.zeros(65, np.int64)
    node_poly = np.empty(m + 16, np.int64)
    nn = splits = max_depth = work = over_budget = estimate = 0
    chain = (0, 0)
    while wn > 0:
        if work > max_work or npoly > max_polys:
            over_budget = 1 if work > max_work else 2
            break
        wn -= 1
        off, cnt = pending[wn, _OFF], pending[wn, _CNT]
        depth = pending[wn, _DEPTH]
        best = 0
        if cnt > 1:
            best, scored = _choose_root(PB, (Xg, Sg, PVg), (ids, LB), off, cnt, rng, sample,
                                        (choice[0], choice[1]), tol)
            work += scored
        root = ids[off + best]
        node = nn
        nn += 1
        node_plane, node_child, node_start = _add_node(node_plane, node_child, node_start, node,
                                                       PB, root, pending[wn, _PARENT],
                                                       pending[wn, _SIDE])
        max_depth = larger(max_depth, depth)
        if cnt > code.shape[0]:
            code = grow(code, cnt)
        work += cnt
        n_on, n_above, n_span, span_verts = _classify(PB, root, (Xg, Sg, PVg), (ids, LB), off,
                                                      cnt, tol, code)
        # room for the pieces of the spanning polygons, and for the children's lists past
        # the end of the buffer (the checks save calls; ids and LB always grow together)
        if n_span > 0:
            Xg, Ag, Sg, PVg, Fg = room_for_pieces((Xg, Ag, Sg, PVg, Fg), nv, npoly, n_span,
                                                  span_verts)
            PB = grow(PB, npoly + 2 * n_span)
        if node_start[node] + n_on > node_poly.shape[0]:
            node_poly = grow(node_poly, node_start[node] + n_on)
        top = off + cnt
        if top + cnt + n_span > ids.shape[0]:
            ids = grow(ids, top + cnt + n_span)
            LB = grow(LB, top + cnt + n_span)
        # the list to the node, the above list then the below list past its end (written out:
        # as a step run once per node, counting its dozen arrays slowed the build)
        plane = (PB[root, 0], PB[root, 1], PB[root, 2], PB[root, 3])
        n_a = n_above + n_span
        io = node_start[node]
        ia = top
        ib = top + n_a
        for k in range(cnt):
            i = off + k
            q = ids[i]
            cls = code[k]
            if cls == _ON:
                node_poly[io] = q
                io += 1
            elif cls == _ABOVE:
                ids[ia] = q
                for kk in range(6):
                    LB[ia, kk] = LB[i, kk]
                ia += 1
            elif cls == _BELOW:
                ids[ib] = q
                for kk in range(6):
                    LB[ib, kk] = LB[i, kk]
                ib += 1
            else:
                # across the plane: split, the piece above to the above list
                nv, cutting, origins = _split_spanning((Xg, Ag, Sg, PVg, Fg), PB, q, plane, eps,
                                                       nv, npoly, cutting, nv0, origins)
                ids[ia] = npoly
                _put_box(PB, npoly, LB, ia)
                ia += 1
                ids[ib] = npoly + 1
                _put_box(PB, npoly + 1, LB, ib)
                ib += 1
                npoly += 2
        node_start[node + 1] = io
        n_b = ib - (top + n_a)
        splits += n_span
        chain, chain_estimate = _chain_goes_on(chain, n_on, n_span, n_a, n_b, work)
        if chain_estimate > 0:
            estimate = chain_estimate
            if estimate > max_work:
                over_budget = 3
                break
        # the children's lists down over this one
        for k in range(n_a + n_b):
            ids[off + k] = ids[top + k]
            for kk in range(6):
                LB[off + k, kk] = LB[top + k, kk]
        pending, wn = _push_children(pending, wn, off, n_a, n_b, node, depth)

    counters = np.array([splits, max_depth, work, over_budget, estimate], np.int64)
    org, org_w = origins
    return (Xg[:nv], Ag[:nv], Sg[:npoly + 1], PVg[:Sg[npoly]], Fg[:npoly],
            node_plane[:nn].copy(), node_child[:2 * nn].reshape(nn, 2).copy(),
            node_start[:nn + 1].copy(), node_poly[:node_start[nn]].copy(), counters,
            org[:nv - nv0].copy(), org_w[:nv - nv0].copy())


@items_kernel
def _facing_eye(node_plane, node_start, facing, eye, eye_side, keep, lo, hi):
    """Back-face culling inside the traversal: keep[p] is False for a polygon that clearly
    faces away from the eye. A node's polygons lie in its plane, each facing the way of the
    plane's normal (facing +1) or against it (-1), so one plane test decides them all; near
    the plane (within ``eye_side`` of the size of the test's terms: rounding) and for
    degenerate pieces (facing 0) the polygon is kept for the culling stage to decide.
    Nodes lo..hi-1 (a block of ``over_items``)."""
    ax, ay, az = abs(eye[0]), abs(eye[1]), abs(eye[2])
    for v in range(lo, hi):
        side = (node_plane[v, 0] * eye[0] + node_plane[v, 1] * eye[1]
                + node_plane[v, 2] * eye[2] + node_plane[v, 3] * eye[3])
        tol = eye_side * (ax + ay + az + abs(node_plane[v, 3] * eye[3]))
        toward = 1 if side > tol else (-1 if side < -tol else 0)
        for p in range(node_start[v], node_start[v + 1]):
            keep[p] = toward == 0 or facing[p] == 0 or facing[p] == toward


@kernel
def _subtree_sizes(node_child, node_start, start, keep, own_p, own_v, sub_p, sub_v):
    """Kept polygons and their vertices at each node and in each node's subtree (children
    have larger indices than their parent, so one backward pass sums them)."""
    for v in range(len(node_child) - 1, -1, -1):
        n_p = 0
        n_v = 0
        for p in range(node_start[v], node_start[v + 1]):
            if keep[p]:
                n_p += 1
                n_v += start[p + 1] - start[p]
        own_p[v] = n_p
        own_v[v] = n_v
        for c in (node_child[v, 0], node_child[v, 1]):
            if c >= 0:
                n_p += sub_p[c]
                n_v += sub_v[c]
        sub_p[v] = n_p
        sub_v[v] = n_v


@kernel
def _place(node_plane, node_child, own_p, own_v, sub_p, sub_v, eye, front_to_back, pos_p,
           pos_v):
    """Where the in-order traversal (Scripts 10.3.8, 10.3.9) puts each node's polygons.

    Back-to-front visits the subtree on the far side of a node's plane, the node, then the
    near side; front-to-back is the reverse. A subtree fills one block of the output, whose
    first polygon and vertex slot (``pos_p``, ``pos_v``, set by the parent, the root's 0) is
    known before the subtree is visited, so one forward pass over the nodes (parents come
    before their children) places every node without a stack or recursion: a chain of any
    depth costs the same. On return ``pos_p[v]``, ``pos_v[v]`` are node v's own slots.
    """
    if len(node_child):
        pos_p[0] = pos_v[0] = 0
    for v in range(len(node_child)):
        side = (node_plane[v, 0] * eye[0] + node_plane[v, 1] * eye[1]
                + node_plane[v, 2] * eye[2] + node_plane[v, 3] * eye[3])
        below, above = node_child[v, 0], node_child[v, 1]
        # first: the half-space without the eye when back-to-front, with it otherwise
        if (side >= 0.0) != front_to_back:
            first, second = below, above
        else:
            first, second = above, below
        b_p, b_v = pos_p[v], pos_v[v]
        if first >= 0:
            pos_p[first], pos_v[first] = b_p, b_v
            b_p += sub_p[first]
            b_v += sub_v[first]
        pos_p[v], pos_v[v] = b_p, b_v
        if second >= 0:
            pos_p[second] = b_p + own_p[v]
            pos_v[second] = b_v + own_v[v]


@items_kernel
def _emit(node_start, start, vert, face, keep, pos_p, pos_v, front_to_back, out_start,
          out_vert, out_face, lo, hi):
    """Copy each node's kept polygons to the slots ``_place`` gave it (reversed inside a
    node front-to-back), for nodes lo..hi-1 (a block of ``over_items``)."""
    for v in range(lo, hi):
        s, e = node_start[v], node_start[v + 1]
        i, o = pos_p[v], pos_v[v]
        for k in range(e - s):
            p = e - 1 - k if front_to_back else s + k
            if not keep[p]:
                continue
            out_start[i] = o
            out_face[i] = face[p]
            for j in range(start[p], start[p + 1]):
                out_vert[o] = vert[j]
                o += 1
            i += 1


WORK_BASE = 1_000_000_000
WORK_PER_POLYGON = 100
#: nodes in a row of a chain (each leaving all the others on one side of its plane) after
#: which its remaining work is estimated: enough that 24 candidates a node found no plane
#: that divides the list, few enough that a convex mesh of a million faces is refused in a
#: second
CHAIN_STEPS = 32
POLYGONS_BASE = 2_000_000
POLYGONS_PER_POLYGON = 64


def limits(n: int, budget: float = 1.0) -> tuple[int, int]:
    """The work (polygons scored and classified) and the tree size allowed for n polygons.

    Meshes need fewer than WORK_PER_POLYGON steps per n log2 n, random soups a few times
    more (bench/README.md "Figures behind the code's choices"); the base lets through the
    chain of a convex polyhedron (n^2 / 2 steps) up to about 30k faces. The size limit stops
    scenes whose polygons all cut each other (trees thousands of times the input) at about a
    gigabyte.
    """
    work = budget * (WORK_BASE + WORK_PER_POLYGON * n * np.log2(n + 2))
    polys = budget * (POLYGONS_BASE + POLYGONS_PER_POLYGON * n)
    return int(min(work, 2 ** 62)), int(min(polys, 2 ** 62))


@dataclass(frozen=True)
class VertexOrigins:
    """How the tree's vertices were made from the ``n_base`` vertices of the batch it was
    built from: rows n_base + i, in the order the splits and the seams made them, are
    row parent[i, 0] + weight[i] (row parent[i, 1] - row parent[i, 0]) of rows made
    before; ``order`` is the row of that numbering of each of the tree's vertices."""

    n_base: int
    parent: np.ndarray
    weight: np.ndarray
    order: np.ndarray


@dataclass
class BSPTree:
    """A BSP tree over a world-space batch, stored as flat arrays (see the module docstring).

    polys : Polys, space 'world', the tree's polygons (split pieces included) in node order.
    node_plane : (n, 4) float64, unit plane of each node, a x + b y + c z + d = 0.
    node_child : (n, 2) int64, the below (negative side) and above child, -1 if none.
    node_start : (n + 1,) int64, node v holds polygons node_start[v]:node_start[v + 1].
    facing : (F,) int8, +1 / -1 where a stored polygon faces the way of its node's plane
        normal or against it, 0 when too thin to tell (for culling in the traversal).
    stats : dict, build figures; ``order`` adds its last traversal time.
    origins : where the tree's vertices come from (``VertexOrigins``), for ``carry``.
    """

    polys: Polys
    node_plane: np.ndarray
    node_child: np.ndarray
    node_start: np.ndarray
    facing: np.ndarray | None = None
    stats: dict = field(default_factory=dict)
    origins: "VertexOrigins | None" = field(default=None, repr=False, compare=False)
    _all: tuple | None = field(default=None, repr=False, compare=False)

    @classmethod
    def build(cls, polys: Polys, seed: int = 0, candidates: int = 24, *,
              split_weight: float = 8.0, sample: int = 256,
              eps: float | None = None, budget: float = 1.0) -> "BSPTree":
        """Build the tree of a world-space batch (§10.3.5, "Tree construction").

        Parameters
        ----------
        polys : Polys, space 'world' (w = 1), convex planar polygons in any order.
        seed : int, seeds ``numpy.random.default_rng``; equal seeds give equal trees.
        candidates : int, random polygons whose planes are tried for each root (the book
            uses 4-8; see the module docstring for the default).
        split_weight : float, cost of one split against one polygon of imbalance.
        sample : int, at most this many polygons of a list score the candidates.
        eps : float >= 0, distance within which a vertex is on a plane; default
            ``TOL.world_on_plane`` (1e-9) times the diagonal of the batch's bounding box.
        budget : float > 0, scales the work and the tree size allowed (``limits``); past
            them the build raises ``WorkLimitError``.
        """
        if polys.space != "world":
            raise ValueError(f"the BSP tree is built in world space, not {polys.space!r}")
        if candidates < 1:
            raise ValueError("candidates must be at least 1")
        if eps is not None and not eps >= 0:
            raise ValueError("eps must be a distance, at least 0")
        t0 = time.perf_counter()
        # work at unit scale: positions divided by a power of two (exactly, so the tree
        # cannot change) near their largest magnitude, then the result scaled back
        xyzw = np.array(polys.xyzw, dtype=np.float64)
        scale = power_of_two_extent(xyzw[:, :3])
        xyzw[:, :3] /= scale
        if polys.n_vertices:
            diag = float(np.linalg.norm(np.ptp(xyzw[:, :3], axis=0)))
        else:
            diag = 1.0
        if eps is None:
            eps = TOL.world_on_plane * (diag if diag > 0 else 1.0)
        # a bound on the rounding of a plane's value at a vertex or at a box, far above it
        slack = (TOL.plane_rounding * float(np.max(np.abs(xyzw[:, :3]))) if polys.n_vertices
                 else 0.0)
        area2 = np.linalg.norm(newell_normals(xyzw, polys.start, polys.vert), axis=1)
        keep = area2 > TOL.world_degenerate_area * diag ** 2
        state = np.random.default_rng(seed).integers(0, 2 ** 63, dtype=np.uint64)
        max_work, max_polys = limits(int(keep.sum()), budget)
        X, A, S, PV, F, plane, child, nstart, npoly, counters, cut_from, cut_weight = _build(
            (xyzw, *flat_arrays(polys)), keep, (float(eps), float(slack)), np.uint64(state),
            (int(candidates), float(split_weight), int(max(sample, 1))), (max_work, max_polys))
        splits, depth, work, over, estimate = (int(c) for c in counters)
        if over == 3:
            raise WorkLimitError(
                f"BSP tree of {polys.n_faces:,} polygons stopped after {work:,} steps: its "
                "polygons lie on one side of one another's planes (a convex surface), so the "
                f"tree is a chain that needs about {estimate:,} steps (limit {max_work:,}); "
                "use --hsr zbuffer, or --hsr-budget to allow more work")
        if over:
            what = (f"after {work:,} steps (limit {max_work:,})" if over == 1 else
                    f"at {len(S) - 1:,} polygons, {splits:,} splits (limit {max_polys:,})")
            raise WorkLimitError(
                f"BSP tree of {polys.n_faces:,} polygons stopped {what}: the scene is too "
                "large or its polygons cut each other too much for --hsr bsp; use --hsr "
                "zbuffer, or --hsr-budget to allow more work")
        # the cut vertices the splits left inside neighbours' edges join those edges, so that
        # no seam of the surface opens between pixels
        X, A, S, PV, t_junctions, seam_from, seam_weight = close_t_junctions(
            X, A, S, PV, len(xyzw), eps, origins=True)
        plane = plane.copy()
        plane[:, 3] *= scale  # a x + b y + c z + d s = 0 in the original units
        stored, vertex_order = _in_node_order(
            grown_batch(polys, X, A, S, PV, F, scale, 3).select(npoly))
        n_in = int(keep.sum())
        stats = {"nodes": len(plane), "splits": splits, "depth": depth,
                 "polygons_in": polys.n_faces, "degenerate": int(polys.n_faces - n_in),
                 "polygons_out": stored.n_faces,
                 "growth": stored.n_faces / n_in if n_in else 1.0, "work": work,
                 "t_junctions": t_junctions,
                 "build_seconds": time.perf_counter() - t0}
        origins = VertexOrigins(polys.n_vertices, np.concatenate([cut_from, seam_from]),
                                np.concatenate([cut_weight, seam_weight]), vertex_order)
        return cls(stored, plane, child, nstart, _facing(stored, plane, nstart), stats,
                   origins=origins)

    def order(self, eye, front_to_back: bool = False, cull_back: bool = False) -> Polys:
        """The tree's polygons ordered for an eye (Script 10.3.8, or 10.3.9).

        Parameters
        ----------
        eye : (4,) float, homogeneous world point: (COP, 1) for a perspective, (-DOP, 0), the
            point at infinity towards the viewer, for a parallel projection
            (``ViewModel.eye_world()``).
        front_to_back : bool, nearest first instead of farthest first.
        cull_back : bool, leave out the polygons that clearly face away from the eye (for
            closed meshes, whose back faces are culled anyway): about half as many polygons
            for the stages after the traversal.

        Returns
        -------
        Polys, space 'world', every polygon of the tree once (or its front faces).
        """
        eye = np.asarray(eye, dtype=np.float64).reshape(4)
        t0 = time.perf_counter()
        p = self.polys
        n_nodes = len(self.node_plane)
        if cull_back:
            keep = np.empty(p.n_faces, np.bool_)
            over_items(_facing_eye, len(self.node_start) - 1, self.node_plane,
                       self.node_start, self.facing, eye, TOL.eye_side, keep)
            sizes = self._sizes(keep)
        else:
            # every polygon: the same for every eye, counted once
            if self._all is None:
                keep = np.ones(p.n_faces, np.bool_)
                self._all = (keep, self._sizes(keep))
            keep, sizes = self._all
        own_p, own_v, sub_p, sub_v = sizes
        n_out = int(sub_p[0]) if n_nodes else 0
        n_vert = int(sub_v[0]) if n_nodes else 0
        pos_p = np.empty(n_nodes, np.int64)
        pos_v = np.empty(n_nodes, np.int64)
        _place(self.node_plane, self.node_child, own_p, own_v, sub_p, sub_v, eye,
               bool(front_to_back), pos_p, pos_v)
        out_start = np.empty(n_out + 1, np.int64)
        out_start[-1] = n_vert
        out_vert = np.empty(n_vert, np.int64)
        out_face = np.empty(n_out, np.int64)
        over_items(_emit, len(self.node_start) - 1, self.node_start, p.start, p.vert, p.face,
                   keep, pos_p, pos_v, bool(front_to_back), out_start, out_vert, out_face)
        result = p.replace(start=out_start, vert=out_vert, face=out_face)
        self.stats["order_seconds"] = time.perf_counter() - t0
        self.stats["culled_in_traversal"] = p.n_faces - n_out
        return result

    def carry(self, values: np.ndarray) -> np.ndarray:
        """(V', K) values of the tree's vertices from (V, K) ``values`` of the vertices of
        the batch it was built from: each vertex a split or a seam made takes the values
        of the two it was made between, interpolated as its attributes were, so that
        what was computed at the batch's vertices (Gouraud's lit colours, which depend on
        the eye) is never computed again at a cut."""
        o = self.origins
        values = np.asarray(values, np.float64).reshape(o.n_base, -1)
        full = np.empty((o.n_base + len(o.weight), values.shape[1]))
        full[:o.n_base] = values
        _carry(full, o.n_base, o.parent, o.weight)
        return full[o.order]

    def _sizes(self, keep: np.ndarray) -> tuple:
        """Kept polygons and vertices per node and per subtree (``_subtree_sizes``)."""
        sizes = tuple(np.empty(len(self.node_plane), np.int64) for _ in range(4))
        _subtree_sizes(self.node_child, self.node_start, self.polys.start, keep, *sizes)
        return sizes


def _in_node_order(polys: Polys) -> tuple[Polys, np.ndarray]:
    """The same polygons with their vertices renumbered in order of first use (any unused
    ones last): a subtree's polygons are contiguous in node order and every traversal
    visits subtrees whole, so the stages after it read vertices nearly in sequence. Also
    returns the old number of each new vertex."""
    used, first = np.unique(polys.vert, return_index=True)
    unused = np.ones(polys.n_vertices, bool)
    unused[used] = False
    order = np.concatenate([used[np.argsort(first, kind="stable")], np.flatnonzero(unused)])
    renumber = np.empty(polys.n_vertices, np.int64)
    renumber[order] = np.arange(polys.n_vertices, dtype=np.int64)
    return polys.replace(xyzw=polys.xyzw[order], attr=polys.attr[order],
                         vert=renumber[polys.vert]), order


def _facing(polys: Polys, node_plane: np.ndarray, node_start: np.ndarray) -> np.ndarray:
    """(F,) int8 per stored polygon: +1 if its normal points the way of its node's plane
    normal, -1 if against it, 0 for a piece too thin to tell."""
    node = np.repeat(np.arange(len(node_plane)), np.diff(node_start))
    if polys.n_vertices == 0:
        return np.zeros(polys.n_faces, np.int8)
    # normalised: the directions of the normals kept, no underflow for tiny scenes
    n = newell_normals(normalised_points(polys.xyzw[:, :3]), polys.start, polys.vert)
    dot = np.einsum("ij,ij->i", n, node_plane[node, :3])
    length = np.linalg.norm(n, axis=1)
    clear = np.abs(dot) > 0.5 * length
    return np.where(clear, np.sign(dot), 0).astype(np.int8)

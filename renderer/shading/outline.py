"""Outlines (--edges): the visible edges of a drawing, from the visibility buffer.

The rule, for an edge between two faces f and g of the scene (and for a boundary edge, which
has one face): it is drawn where it is seen and

- it is a boundary (the surface ends there: against the background or what lies behind);
- it is a crease: f and g meet at more than the crease angle (``--crease``, 45 degrees);
- it is a contour: f turns its front to the viewer and g its back (two-sided surfaces);
- it is an occluding contour: f and g are not neighbours on the surface but one is seen
  beside the other, and a gap separates them at the pixel scale: the point seen of either
  lies farther than ``TOL.outline_depth_gap`` pixel footprints (the width of a pixel at
  that depth, in world units) from the other's plane.

Faces that touch (share a vertex) and meet within the crease angle with the same side
towards the viewer, the pieces of one face (clipping, BSP and depth-sort splits) and the
triangles of one polygon are not separated by a line. Faces that do not touch but are seen
side by side without a depth gap are one surface sampled more coarsely than it is
tessellated (a dense mesh: several of its edges inside one pixel); they are separated only
where their normals differ by more than the crease angle (a crease at the pixel scale), so a
smooth curve of a million triangles is drawn by its silhouette and its real creases, not by
the sub-pixel edges of its tessellation. (Faces that share only a vertex count as
neighbours, within sqrt(2) times the crease angle, because the four neighbours of a sample
at a corner of a grid of squares lie in squares that touch only there.)

Samples are compared with their four neighbours in the visibility buffer, which every
hidden-surface backend fills the same way; the nearer sample of a separated pair is marked,
and the marks are widened to ``--line-width`` (in pixels, times the supersampling factor) by
a disc, so that ``--ssaa`` averages them into antialiased lines. The gap is measured from the
faces' own planes and the samples' lines of sight (their world points found from the view's
matrices, not from the quantised depth buffer), so it is the same for every backend and
depth format; the footprint is the distance between neighbouring samples' lines of sight
at that depth, times the supersampling factor.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.derived import derived
from ..model.scene import coincident_vertices
from ..runtime.blocks import ROWS, over_items, over_range
from ..runtime.jit import inline_kernel, items_kernel
from .normals import ANGLE_TOLERANCE, DEFAULT_CREASE_DEGREES
from ..tolerance import TOL


@dataclass(frozen=True)
class Joints:
    """What tells whether two faces continue each other smoothly (``continues``), kept per
    scene: the faces' corners as merged vertex ids (CSR ``start``, ``vid``: vertices matched
    by position), their planes (``plane[f, :3]`` the unit normal, ``plane[f, :3] . x =
    plane[f, 3]`` in world coordinates, one row of four numbers for the kernels to read)
    and the two angles' cosines. Nothing is listed per pair: the
    visibility buffer asks only about the faces it shows side by side."""

    start: np.ndarray
    vid: np.ndarray
    plane: np.ndarray
    cos_vertex: float
    cos_edge: float


def smooth_joints(scene, crease_degrees: float | None) -> Joints:
    """The scene's ``Joints`` for a crease angle: a face continues another when they share an
    edge and meet at most at the crease angle, or share only a vertex and meet within sqrt(2)
    times that angle (faces that share only a vertex are diagonal neighbours in a grid,
    whose normals differ by the two angles of the edges between them, about sqrt(2) times
    one)."""
    crease = DEFAULT_CREASE_DEGREES if crease_degrees is None else float(crease_degrees)
    return _joints(scene, crease)


@derived
def _joints(scene, crease: float) -> Joints:
    ids, n_ids = coincident_vertices(scene)
    # no two vertices at one place (an indexed mesh): the corners' vertices are their ids
    # (a read-only array would be another signature of the kernels: gathered then too)
    same = n_ids == scene.n_vertices and scene.poly_vert.flags.writeable
    vid = scene.poly_vert if same else ids[scene.poly_vert]
    angle = math.radians(crease) + ANGLE_TOLERANCE
    return Joints(
        start=np.ascontiguousarray(scene.poly_start, np.int64),
        vid=np.ascontiguousarray(vid, np.int64), plane=scene.face_planes(),
        cos_vertex=math.cos(min(math.sqrt(2.0) * angle, math.pi)), cos_edge=math.cos(angle))


@inline_kernel
def _shared_corners(f, g, start, vid):
    """The pairs of corners (one of f, one of g) at a common vertex."""
    shared = 0
    for a in range(start[f], start[f + 1]):
        for b in range(start[g], start[g + 1]):
            if vid[a] == vid[b]:
                shared += 1
    return shared


@inline_kernel
def _cosine(f, g, plane):
    """The cosine of the angle between faces f and g's normals."""
    return plane[f, 0] * plane[g, 0] + plane[f, 1] * plane[g, 1] + plane[f, 2] * plane[g, 2]


@inline_kernel
def _joined(shared, d, cos_vertex, cos_edge):
    """Whether faces with ``shared`` pairs of corners at common vertices and normals at
    cosine d continue each other: one (a shared vertex) within ``cos_vertex``, more (an
    edge) within ``cos_edge``."""
    return shared > 0 and d >= cos_vertex and (shared == 1 or d >= cos_edge)


@items_kernel
def _continues_pairs(f, g, start, vid, plane, cos_vertex, cos_edge, out, lo, hi):
    """Pairs lo..hi-1 (a block of ``over_items``): whether face g[k] continues f[k]."""
    for k in range(lo, hi):
        out[k] = _joined(_shared_corners(f[k], g[k], start, vid), _cosine(f[k], g[k], plane),
                         cos_vertex, cos_edge)


def continues(joints: Joints, f: np.ndarray, g: np.ndarray) -> np.ndarray:
    """(n,) bool: face g[k] continues face f[k] smoothly (for tests and tools)."""
    f = np.ascontiguousarray(f, np.int64)
    out = np.empty(len(f), np.bool_)
    over_items(_continues_pairs, len(f), f, np.ascontiguousarray(g, np.int64), joints.start,
               joints.vid, joints.plane, joints.cos_vertex, joints.cos_edge, out)
    return out


def sample_rays(clip_from_world: np.ndarray, workstation) -> np.ndarray:
    """(2, 3, 4) float64: the line of sight through sample (x, y) runs from the world point
    ``R[0, 0] + x R[0, 1] + y R[0, 2]`` (homogeneous; on the near plane, NPC z = 1) to
    ``R[1, 0] + x R[1, 1] + y R[1, 2]`` (on the far plane, NPC z = 0), the sample's centre
    being at device (x + 1/2, y + 1/2): the inverse of the viewing and workstation
    transformations, which is linear in x and y before the homogeneous divide."""
    world_from_clip = np.linalg.inv(np.asarray(clip_from_world, np.float64))
    ws = workstation
    rays = np.empty((2, 3, 4))
    for k, z in enumerate((1.0, 0.0)):
        rays[k, 0] = world_from_clip @ [(0.5 - ws.offset_x) / ws.scale_x,
                                        (ws.offset_y - 0.5) / ws.scale_y, z, 1.0]
        rays[k, 1] = world_from_clip @ [1.0 / ws.scale_x, 0.0, 0.0, 0.0]
        rays[k, 2] = world_from_clip @ [0.0, -1.0 / ws.scale_y, 0.0, 0.0]
    return rays


@inline_kernel
def _ray_point(rays, k, x, y, c):
    """Coordinate c of the world point ``rays[k]`` gives for sample (x, y), before its
    homogeneous divide."""
    return rays[k, 0, c] + x * rays[k, 1, c] + y * rays[k, 2, c]


#: what ``_mark`` keeps of a sample it reads, in a row of its table: the sample's line of
#: sight (``_ray``: the near point 0:3, the direction 3:6), the parameter where that meets
#: the plane of the sample's face (6, ``_along``) and the point there (7:10)
SIGHT = 10


@inline_kernel
def _ray(rays, x, y, sight, k):
    """Row k of ``sight``, 0:3 the near point and 3:6 the direction (far minus near) of
    sample (x, y)'s line of sight, in world coordinates."""
    wn = _ray_point(rays, 0, x, y, 3)
    wf = _ray_point(rays, 1, x, y, 3)
    for c in range(3):
        near = _ray_point(rays, 0, x, y, c) / wn
        sight[k, c] = near
        sight[k, 3 + c] = _ray_point(rays, 1, x, y, c) / wf - near


@inline_kernel
def _along(sight, k, plane, f):
    """The parameter at which line of sight k of ``sight`` meets face f's plane (inf when it
    runs along it)."""
    den = plane[f, 0] * sight[k, 3] + plane[f, 1] * sight[k, 4] + plane[f, 2] * sight[k, 5]
    if den == 0.0:
        return np.inf
    return (plane[f, 3] - (plane[f, 0] * sight[k, 0] + plane[f, 1] * sight[k, 1]
                           + plane[f, 2] * sight[k, 2])) / den


@inline_kernel
def _see(rays, x, y, plane, f, sight, k):
    """Row k of ``sight`` for sample (x, y), whose face is f (``SIGHT``)."""
    _ray(rays, np.float64(x), np.float64(y), sight, k)
    t = _along(sight, k, plane, f)
    sight[k, 6] = t
    for c in range(3):
        sight[k, 7 + c] = sight[k, c] + t * sight[k, 3 + c]


@inline_kernel
def _apart(sight, kp, kq, f, g, plane, reach):
    """Whether the surfaces of faces f (seen by sample kp of ``sight``) and g (by sample kq)
    are apart at the pixel scale: the point of either farther than ``reach`` footprints from
    the other's plane, the footprint being the distance from f's point to kq's line of sight
    at its depth."""
    tpf = sight[kp, 6]
    tqg = sight[kq, 6]
    if not (abs(tpf) < np.inf and abs(tqg) < np.inf):
        return True  # a face seen edge-on: the surface turns away there
    # points at one parameter of two lines of sight lie at one depth (both run from the
    # near plane to the far one): the footprint is from f's point to kq's line at tpf
    s2 = 0.0
    hp = hq = 0.0
    for c in range(3):
        p = sight[kp, 7 + c]
        q = sight[kq, 7 + c]
        d = (sight[kq, c] + tpf * sight[kq, 3 + c]) - p
        s2 += d * d
        hp += plane[g, c] * p
        hq += plane[f, c] * q
    limit = reach * math.sqrt(s2)
    return abs(hp - plane[g, 3]) > limit or abs(hq - plane[f, 3]) > limit


@inline_kernel
def _separated(tp, tq, sight, kp, kq, tri_face, front, start, vid, plane, cos_vertex,
               cos_edge, reach):
    """Whether a line separates the samples of raster triangles tp and tq (-1: the
    background), seen as samples kp and kq of ``sight`` (the rule of the module's
    docstring)."""
    if tq < 0:
        return True
    fp, fq = tri_face[tp], tri_face[tq]
    if fp == fq:
        return False
    d = _cosine(fp, fq, plane)
    turned = front[tp] != front[tq]
    apart = _apart(sight, kp, kq, fp, fq, plane, reach)
    if not turned and not apart and d >= cos_edge:
        # one smooth surface here, whether the faces are neighbours or not (the vertex
        # test, which reads both faces' corners, is left out: the common case)
        return False
    shared = _shared_corners(fp, fq, start, vid)
    if shared > 0:
        # neighbours on the surface: a contour, or a crease of the edge or vertex they share
        return turned or not _joined(shared, d, cos_vertex, cos_edge)
    # not neighbours: an occluding contour, or one surface finer than the samples, whose
    # creases are where its normals turn by more than the crease angle between samples
    return apart or d < cos_edge


@items_kernel
def _mark(ids, depth, tri_face, front, start, vid, plane, rays, cos_vertex, cos_edge, reach,
          mark, sight, made, lo, hi):
    """Rows lo..hi-1 of ``mark``: 1 where a sample is the nearer of a pair of neighbours a
    line separates (``_separated``). ``sight`` (3 W, ``SIGHT``) and ``made`` (3 W,) are the
    block's working memory: the samples of rows y - 1, y and y + 1 as ``SIGHT`` keeps them,
    row r's sample x in row (r % 3) * W + x, made when first read (a sample is read from
    each of its neighbours, and in a dense mesh nearly every pair of neighbours is
    compared). Without reference counting: the steps take arrays, at every pair."""
    H, W = ids.shape
    for x in range(3 * W):
        made[x] = False
    for y in range(lo, hi):
        if y > lo:
            # row y + 1's samples take the places of row y - 2's
            first = ((y + 1) % 3) * W
            for x in range(W):
                made[first + x] = False
        for x in range(W):
            tp = ids[y, x]
            mark[y, x] = 0
            if tp < 0:
                continue
            zp = depth[y, x]
            fp = tri_face[tp]
            kp = (y % 3) * W + x
            for k in range(4):
                qx = x + (1 if k == 0 else (-1 if k == 1 else 0))
                qy = y + (1 if k == 2 else (-1 if k == 3 else 0))
                if qx < 0 or qy < 0 or qx >= W or qy >= H:
                    continue
                tq = ids[qy, qx]
                kq = kp
                if tq >= 0:
                    fq = tri_face[tq]
                    if fq == fp:
                        continue
                    zq = depth[qy, qx]
                    # the nearer side of the pair carries the line (larger z is nearer)
                    if zq > zp or (zq == zp and fq > fp):
                        continue
                    if not made[kp]:
                        _see(rays, x, y, plane, fp, sight, kp)
                        made[kp] = True
                    kq = (qy % 3) * W + qx
                    if not made[kq]:
                        _see(rays, qx, qy, plane, fq, sight, kq)
                        made[kq] = True
                if not _separated(tp, tq, sight, kp, kq, tri_face, front, start, vid, plane,
                                  cos_vertex, cos_edge, reach):
                    continue
                mark[y, x] = 1
                break


@items_kernel
def _widen(mark, radius, out, lo, hi):
    H, W = mark.shape
    r = int(math.ceil(radius))
    r2 = radius * radius + 1e-9
    for y in range(lo, hi):
        for x in range(W):
            hit = 0.0
            for dy in range(-r, r + 1):
                yy = y + dy
                if yy < 0 or yy >= H:
                    continue
                for dx in range(-r, r + 1):
                    xx = x + dx
                    if xx < 0 or xx >= W or dx * dx + dy * dy > r2:
                        continue
                    if mark[yy, xx]:
                        hit = 1.0
                        break
                if hit > 0.0:
                    break
            out[y, x] = hit


def widen(mark: np.ndarray, radius: float, out: np.ndarray) -> None:
    """Marks (H, W) uint8 widened by a disc of ``radius`` samples into ``out`` (0 or 1)."""
    over_range(_widen, mark.shape[0], mark, float(radius), out, min_block=ROWS)


def coverage(ids, depth, tri_face, front, joints: Joints, width_samples: float,
             rays: np.ndarray, samples_per_pixel: int = 1) -> np.ndarray:
    """(H, W) float32 line coverage of every sample (0 or 1). ``rays``: the samples' lines
    of sight (``sample_rays``); ``samples_per_pixel``: the supersampling factor, so that
    depth gaps are measured at the scale of a pixel, not of a sample."""
    mark = np.empty(ids.shape, np.uint8)
    width = ids.shape[1]
    over_range(_mark, ids.shape[0], ids, depth, np.ascontiguousarray(tri_face, np.int64),
               front, joints.start, joints.vid, joints.plane,
               np.ascontiguousarray(rays, np.float64), joints.cos_vertex, joints.cos_edge,
               float(TOL.outline_depth_gap * samples_per_pixel), mark, min_block=ROWS,
               scratch=lambda: (np.empty((3 * width, SIGHT)), np.empty(3 * width, np.bool_)))
    out = np.empty(ids.shape, np.float32)
    radius = (float(width_samples) - 1.0) / 2.0
    if radius < 0.5:
        out[:] = mark
    else:
        over_range(_widen, mark.shape[0], mark, radius, out, min_block=ROWS)
    return out


@items_kernel
def _draw(picture8, picture, cov, colour, lo, hi):
    """Each sample over ``colour`` by its coverage times the colour's alpha k: c (1 - k) +
    target k, the target the colour (the alpha: full) in the picture's units: of the 8-bit
    ``picture8`` when it has rows (255, rounded and clamped), else of the float ``picture``
    (1). Both pictures in one kernel: one compilation serves the two."""
    H, W = cov.shape
    a = colour[3]
    eight_bit = picture8.shape[0] > 0
    scale = 255.0 if eight_bit else 1.0
    for y in range(lo, hi):
        for x in range(W):
            k = cov[y, x] * a
            if k > 0.0:
                for c in range(4):
                    target = colour[c] * scale if c < 3 else scale
                    if eight_bit:
                        v = picture8[y, x, c] * (1.0 - k) + target * k + 0.5
                        picture8[y, x, c] = 0 if v < 0.0 else (255 if v >= 255.0 else
                                                               np.uint8(v))
                    else:
                        picture[y, x, c] = picture[y, x, c] * (1.0 - k) + target * k


def draw(picture: np.ndarray, cov: np.ndarray, colour) -> None:
    """Lay lines of ``colour`` (RGBA) over a float picture where ``cov`` says."""
    over_range(_draw, cov.shape[0], np.empty((0, 0, 4), np.uint8), picture, cov,
               np.asarray(colour, np.float64), min_block=ROWS)


def draw8(picture: np.ndarray, cov: np.ndarray, colour) -> None:
    """Lay lines of ``colour`` (RGBA) over an 8-bit picture where ``cov`` says."""
    over_range(_draw, cov.shape[0], picture, np.empty((0, 0, 4), np.float32), cov,
               np.asarray(colour, np.float64), min_block=ROWS)

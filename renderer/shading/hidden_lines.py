"""The drawing's edges for a render, and the hidden ones laid into the raster picture.

``segments`` asks ``hsr.edges`` for the edges of a render after its device stage, with the
scene's crease angle and face planes (``outline.smooth_joints``) and the view's clipping
planes: the vector outputs draw them as lines (``export/lines.py``). The raster picture
draws its visible outlines from the visibility buffer (``outline``); its hidden lines
(``--hidden-lines``) are the same hidden pieces the vector outputs draw, dashed along their
length as theirs are, marked in the samples they cross and widened to ``--line-width``, so
that every format draws one drawing.
"""
from __future__ import annotations

import math

import numpy as np

from ..kernels.polylines import dashes, polylines
from ..kernels.scalars import larger
from ..runtime.jit import kernel
from . import outline

#: a hidden line's dash and gap, in line widths
DASH = (6.0, 3.0)


def segments(s, polys, workstation):
    """The ``edges.EdgeSegments`` of a render (``pipeline.Setup``) whose NPC batch after
    culling is ``polys``, framed by ``workstation``."""
    from ..hsr.edges import view_edges
    from ..stages.clip import PLANES

    planes = PLANES[[p for p in range(6) if s.mask & (1 << p)]]
    joints = outline.smooth_joints(s.scene, s.crease)
    return view_edges(s.scene, joints, s.viewing.clip_from_world, planes, workstation, polys)


def mode(options) -> str:
    """'none', 'dashed' or 'solid': --hidden-lines of the options or a set-up."""
    value = getattr(options, "hidden_lines", None) or "none"
    return getattr(value, "value", value)


def coverage(s, r) -> np.ndarray:
    """(H, W) float32 coverage of the hidden lines of a render (in samples): ``s`` its
    set-up, ``r`` its raster stage's products."""
    seg = segments(s, r.polys, r.workstation)
    xy, start = polylines(seg.hidden_pieces())
    width = float(s.line_width) * s.ssaa
    if mode(s) == "dashed" and len(start) > 1:
        xy, start = dashes(xy, start, DASH[0] * width, DASH[1] * width)
    mark = np.zeros((s.height, s.width), np.uint8)
    _mark(np.ascontiguousarray(xy, np.float64), np.ascontiguousarray(start, np.int64), mark)
    out = np.empty(mark.shape, np.float32)
    radius = (width - 1.0) / 2.0
    if radius < 0.5:
        out[:] = mark
    else:
        outline.widen(mark, radius, out)
    return out


@kernel
def _mark(xy, start, mark):
    """Mark the samples the polylines cross (steps of a quarter sample along each)."""
    H, W = mark.shape
    for k in range(start.shape[0] - 1):
        for v in range(start[k], start[k + 1] - 1):
            ax, ay = xy[v, 0], xy[v, 1]
            dx, dy = xy[v + 1, 0] - ax, xy[v + 1, 1] - ay
            n = int(math.ceil(4.0 * larger(abs(dx), abs(dy)))) + 1
            for i in range(n + 1):
                x = int(math.floor(ax + dx * i / n))
                y = int(math.floor(ay + dy * i / n))
                if 0 <= x < W and 0 <= y < H:
                    mark[y, x] = 1

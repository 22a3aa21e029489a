"""The lines of a vector drawing: edge pieces merged into polylines, one set per line style.

``hsr/edges.py`` gives the drawing's edges as pieces, visible and hidden, in device pixels.
Here the pieces of each kind are chained into polylines through the points where exactly two
of them meet (at a corner where three or more meet, lines end), points that continue a
straight line are dropped, and each kind becomes one :class:`LineSet`: the visible lines in
``--line-color`` and ``--line-width``, the hidden ones (``--hidden-lines``) in
``--hidden-line-color``, dashed or solid. A writer draws each set as one stroked path
(SVG's ``stroke-dasharray``, PDF's dash pattern) or, where the format has no dashes (SWF),
as the dashes themselves (``dashes``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kernels.polylines import polylines
from ..shading import hidden_lines

#: a hidden line's dash and gap, in line widths (ISO 128's dashed line: dashes about 12
#: widths, gaps 3; here shorter, for pictures a few hundred pixels across), as the raster
#: picture's
DASH = hidden_lines.DASH


@dataclass(frozen=True)
class LineSet:
    """Polylines of one style: ``xy`` (N, 2) float64 device pixels, polyline k being
    ``xy[start[k]:start[k + 1]]``; ``rgba`` the colour (0..1), ``width`` in pixels,
    ``dash`` (on, off) in pixels or None for solid lines, ``hidden`` whether they are the
    hidden parts of the edges."""

    xy: np.ndarray
    start: np.ndarray
    rgba: tuple
    width: float
    dash: tuple | None = None
    hidden: bool = False

    @property
    def n_lines(self) -> int:
        return len(self.start) - 1

    def lines(self) -> list:
        return [self.xy[self.start[k]:self.start[k + 1]] for k in range(self.n_lines)]

    def length(self) -> float:
        """The total length of the lines, in pixels."""
        d = np.diff(self.xy, axis=0)
        step = np.hypot(d[:, 0], d[:, 1])
        inside = np.ones(len(step), bool)
        inside[self.start[1:-1] - 1] = False
        return float(step[inside].sum()) if len(step) else 0.0


def line_sets(segments, options, visible_on: bool) -> tuple:
    """The LineSets of a drawing's edge pieces (``edges.EdgeSegments``): the hidden lines
    first (under the visible ones), then the visible lines when ``visible_on``."""
    out = []
    width = float(options.line_width)
    hidden_mode = hidden_lines.mode(options)
    if hidden_mode != "none":
        xy, start = polylines(segments.hidden_pieces())
        dash = (DASH[0] * width, DASH[1] * width) if hidden_mode == "dashed" else None
        out.append(LineSet(xy, start, tuple(options.hidden_line_color), width, dash, True))
    if visible_on and options.line_color[3] > 0:
        xy, start = polylines(segments.visible())
        out.append(LineSet(xy, start, tuple(options.line_color), width))
    return tuple(out)

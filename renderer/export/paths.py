"""What the vector writers (SVG, PDF, SWF) share: fixed-point coordinates and colours.

Coordinates are written as integers on a fixed grid (a tenth of a pixel in SVG and PDF, a
twip in SWF): the numbers are short, exact and the same on every run, and rounding moves a
vertex by at most half a grid step, far below what a rasteriser shows.
"""
from __future__ import annotations

import numpy as np

#: width in pixels of the stroke in its own colour that closes the seams between adjacent
#: opaque paths (visible fragments, or a painter's polygons of one surface): antialiasing renderers blend each path's partial cover of a pixel on a
#: shared edge over what is there, so the background shows through (a light line between two
#: faces of one colour, still there with a half-pixel stroke in resvg); a one-pixel stroke
#: closes it, and grows the silhouette by half a pixel (bench/README.md "Figures behind the
#: code's choices")
SEAM_WIDTH = 1.0


def seam_width(picture) -> float | None:
    """The width of the seam-closing stroke of ``picture``'s opaque paths, or None when
    outlines cover the edges (translucent paths get none: they would show it twice)."""
    return None if picture.stroke is not None else SEAM_WIDTH


def fixed(xy: np.ndarray, per_pixel: float) -> np.ndarray:
    """(N, 2) int64 coordinates on a grid of ``per_pixel`` steps per pixel."""
    return np.rint(np.asarray(xy, np.float64) * per_pixel).astype(np.int64)


def hex_colour(rgb8) -> str:
    """'#rrggbb' of three 8-bit levels."""
    r, g, b = (int(c) for c in rgb8[:3])
    return f"#{r:02x}{g:02x}{b:02x}"


#: '00' .. 'ff'
_HEX = [f"{i:02x}" for i in range(256)]


def hex_colours(rgba8: np.ndarray) -> list:
    """'#rrggbb' of each row of (P, 3 or 4) 8-bit levels."""
    h = _HEX
    return ["#" + h[r] + h[g] + h[b] for r, g, b in rgba8[:, :3].tolist()]


def opacity(level: int) -> str:
    """An 8-bit alpha as a short decimal in 0..1 ('.5', '1')."""
    text = f"{level / 255.0:.3f}".rstrip("0").rstrip(".")
    return text[1:] if text.startswith("0.") else text


def path_rings(picture, paths: np.ndarray) -> tuple:
    """The rings of a vector picture's paths ``paths``, gathered: (M,) indices of their
    points into ``picture.xy`` (ring by ring, path by path), the rings' CSR offsets into
    them, and each path's ring count."""
    ps, rs = picture.path_start, picture.ring_start
    n_rings = ps[paths + 1] - ps[paths]
    rings = np.repeat(ps[paths], n_rings) + np.arange(n_rings.sum()) - np.repeat(
        np.cumsum(n_rings) - n_rings, n_rings)
    lens = rs[rings + 1] - rs[rings]
    points = np.repeat(rs[rings], lens) + np.arange(lens.sum()) - np.repeat(
        np.cumsum(lens) - lens, lens)
    ring_start = np.zeros(len(rings) + 1, np.int64)
    np.cumsum(lens, out=ring_start[1:])
    return points, ring_start, n_rings

"""Perspective divide to NPC and the workstation transformation from NPC to the device.

After the divide, NPC is right-handed with the eye at the point at infinity of +z (§10.3.2):
the visibility test along a projector becomes a comparison of z. The device (DC3) keeps NPC's
z as depth and keeps clip space's w, so that the raster stage can interpolate attributes
perspective-correctly (they are affine in clip space, not in the image).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.batch import Polys
from ..runtime.blocks import over_items
from ..runtime.jit import items_kernel


@items_kernel
def _divide(xyzw, out, lo, hi):
    """Vertices lo..hi-1 (a block of ``over_items``): (x/w, y/w, z/w, w)."""
    for i in range(lo, hi):
        w = xyzw[i, 3]
        out[i, 0] = xyzw[i, 0] / w
        out[i, 1] = xyzw[i, 1] / w
        out[i, 2] = xyzw[i, 2] / w
        out[i, 3] = w


def to_npc(polys: Polys, in_place: bool = False, unit_w: bool = False) -> Polys:
    """Divide by w; the batch's last column keeps w (positive inside the view volume).

    ``in_place``: overwrite the clip-space positions, for a caller that holds the only
    reference to them (the pipeline's own clip-space batch): no new (V, 4) array to fault in.
    ``unit_w``: the caller knows every w is exactly 1 (a parallel projection, whose matrix
    has the last row (0, 0, 0, 1), and clipping, which interpolates w between ones): the
    divide would change nothing, so with ``in_place`` it is left out.
    """
    assert polys.space == "clip", polys.space
    if in_place and unit_w:
        return polys.replace(space="npc")
    xyzw = np.ascontiguousarray(polys.xyzw)
    out = xyzw if in_place and xyzw.flags.writeable else np.empty_like(xyzw)
    over_items(_divide, len(xyzw), xyzw, out)
    return polys.replace(xyzw=out, space="npc")


@dataclass(frozen=True)
class Workstation:
    """NPC (x, y) -> pixels: x_dev = offset_x + scale_x * x, y_dev = offset_y - scale_y * y
    (rows go down).

    width, height : int, the image in pixels.
    scale_x, scale_y : float, pixels per NPC unit in x and in y (equal for a fitted picture;
        for the view model's window, in NPC the square [-1, 1]^2, they follow its aspect).
    offset_x, offset_y : float, the pixel position of the NPC origin.
    """

    width: int
    height: int
    scale_x: float
    scale_y: float
    offset_x: float
    offset_y: float

    def apply(self, xy: np.ndarray) -> np.ndarray:
        out = np.empty_like(xy)
        out[..., 0] = self.offset_x + self.scale_x * xy[..., 0]
        out[..., 1] = self.offset_y - self.scale_y * xy[..., 1]
        return out


def fit_workstation(box: np.ndarray, width: int, height: int, margin: float) -> Workstation:
    """Fit a (2, 2) NPC bounding box (min, max of x, y) of the projected picture to the
    image, aspect ratio kept (PLaSM's way)."""
    lo, hi = np.asarray(box[0], float), np.asarray(box[1], float)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        return window_workstation(width, height, 1.0)
    span = hi - lo
    avail_w = width * (1.0 - 2.0 * margin)
    avail_h = height * (1.0 - 2.0 * margin)
    candidates = [avail_w / span[0] if span[0] > 0 else np.inf,
                  avail_h / span[1] if span[1] > 0 else np.inf]
    s = min(candidates)
    if not np.isfinite(s):
        s = min(width, height) / 2.0
    centre = (lo + hi) / 2.0
    return Workstation(width, height, s, s, width / 2.0 - s * centre[0],
                       height / 2.0 + s * centre[1])


def window_workstation(width: int, height: int, window_aspect: float) -> Workstation:
    """The view model's window onto the largest centred rectangle of its aspect (PHIGS)."""
    if width / height > window_aspect:
        h = float(height)
        w = h * window_aspect
    else:
        w = float(width)
        h = w / window_aspect
    return Workstation(width, height, w / 2.0, h / 2.0, width / 2.0, height / 2.0)


def to_device(polys: Polys, ws: Workstation) -> Polys:
    """NPC -> device: pixels in x and y (rows down), NPC depth in z, clip w kept."""
    assert polys.space == "npc", polys.space
    out = polys.xyzw.copy()
    out[:, :2] = ws.apply(polys.xyzw[:, :2])
    return polys.replace(xyzw=out, space="device")

"""Where an object-space backend's picture differs from the z-buffer's, and whether each
such pixel is a tie that the raster's own rounding decides.

Both pictures come from the same rasteriser, which snaps vertices to 1/256 of a pixel: a
vertex moves by up to sqrt(2)/512 px, so a pixel centre within that distance of a polygon's
edge may fall on either side of it, and two faces whose depths at the centre differ by less
than the depth change over that distance may come out in either order. The backends draw
split pieces (the z-buffer the whole faces), whose snapped outlines are not the faces' own:
on such pixels either answer is right up to the raster's precision. Any other difference is
a wrong picture.
"""
from __future__ import annotations

import numpy as np

from vrender.renderer.stages import project
from vrender.renderer.pipeline import prepare, render, run, stages
from vrender.renderer.options import RenderOptions

#: the largest distance a vertex moves when snapped to the 1/256-pixel grid
SNAP = np.sqrt(2.0) / 512.0
#: float32 depth rounding, with the span walk's accumulation (eq. 10.4), NPC units
DEPTH_ROUNDING = 2.0 ** -22


def device_polygons(scene, options: RenderOptions):
    """The z-buffer path's device-space batch (unsnapped) and its polygons' source faces."""
    work = prepare(scene, options)
    stage_list = stages(work)
    work = run(work, stage_list[:[s.name for s in stage_list].index("device") + 1])
    device = project.to_device(work.polys, work.workstation)
    face = device.face if work.scene.source_face is None else work.scene.source_face[device.face]
    return device, face


def face_at(device, face, f, x, y):
    """Face f at the point (x, y) of the device: (depth, |grad depth|, signed distance to its
    boundary, positive inside) of its polygon that contains the point most deeply."""
    best = None
    for p in np.flatnonzero(face == f):
        pts = device.xyzw[device.vert[device.start[p]:device.start[p + 1]], :3]
        nxt = np.roll(pts, -1, axis=0)
        normal = np.array([np.sum((pts[:, 1] - nxt[:, 1]) * (pts[:, 2] + nxt[:, 2])),
                           np.sum((pts[:, 2] - nxt[:, 2]) * (pts[:, 0] + nxt[:, 0])),
                           np.sum((pts[:, 0] - nxt[:, 0]) * (pts[:, 1] + nxt[:, 1]))])
        if normal[2] == 0.0:
            continue
        c = pts.mean(axis=0)
        depth = c[2] - (normal[0] * (x - c[0]) + normal[1] * (y - c[1])) / normal[2]
        grad = np.hypot(normal[0], normal[1]) / abs(normal[2])
        edge = nxt[:, :2] - pts[:, :2]
        length = np.hypot(edge[:, 0], edge[:, 1])
        ok = length > 0
        cross = edge[:, 0] * (y - pts[:, 1]) - edge[:, 1] * (x - pts[:, 0])
        inside = np.min(np.sign(normal[2]) * cross[ok] / length[ok])
        if best is None or inside > best[2]:
            best = (depth, grad, inside)
    return best


def differences(scene, options: RenderOptions, picture=None) -> dict:
    """Counts of the pixels where the picture of ``options`` (rendered unless given) shows
    another face than the z-buffer's with the same options, by kind: 'edge' and 'depth'
    ties, 'right' (the backend's face is the nearer one in exact arithmetic: the z-buffer's
    rounding lost), and 'wrong' (anything else)."""
    r = picture if picture is not None else render(scene, options)
    # the z-buffer's picture: no work limits or tree seed of the other backends (they would
    # do nothing there, and are refused)
    spent = {"hsr_budget", "seed"}
    options = RenderOptions(**{**options.__dict__, "hsr": "zbuffer", "hsr_budget": None,
                               "seed": None, "explicit": options.explicit - spent})
    z = render(scene, options)
    out = {"edge": 0, "depth": 0, "right": 0, "wrong": 0, "pixels": 0}
    where = np.argwhere(r.face_id != z.face_id)
    if len(where) == 0:
        return out
    device, face = device_polygons(scene, options)
    for y, x in where:
        out["pixels"] += 1
        fz, fr = z.face_id[y, x], r.face_id[y, x]
        a = face_at(device, face, fz, x + 0.5, y + 0.5) if fz >= 0 else None
        b = face_at(device, face, fr, x + 0.5, y + 0.5) if fr >= 0 else None
        near_edge = any(s is not None and s[2] <= SNAP for s in (a, b))
        if near_edge:
            out["edge"] += 1
        elif a is None or b is None:
            out["wrong"] += 1
        elif b[0] >= a[0]:
            out["right"] += 1
        elif a[0] - b[0] <= SNAP * (a[1] + b[1]) + DEPTH_ROUNDING:
            out["depth"] += 1
        else:
            out["wrong"] += 1
    return out

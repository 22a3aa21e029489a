"""The colour models of §10.5 as scenes coloured per vertex: the RGB cube (Script 10.5.1),
the CMY cube (Script 10.5.3) and the HSV prism (Script 10.5.2).

Each MKPOL cell is the convex hull of its points; what is rendered is its boundary, with the
colour coordinates of each point as its vertex colour.
"""
from __future__ import annotations

import math

import numpy as np

from vrender.renderer.model.scene import make_scene

#: the unit cube's vertices in Script 10.5.1's order (x fastest) and its six faces,
#: counter-clockwise seen from outside
CUBE_POINTS = np.array([(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0),
                        (0, 0, 1), (1, 0, 1), (0, 1, 1), (1, 1, 1)], np.float64)
CUBE_FACES = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (1, 3, 7, 5),
              (0, 4, 6, 2)]


def _cube(name, colours):
    start = np.arange(0, 4 * len(CUBE_FACES) + 1, 4)
    return make_scene(name, CUBE_POINTS, start, np.concatenate(CUBE_FACES),
                      vertex_colors=np.column_stack([colours, np.ones(8)]).astype(np.float32),
                      closed=True)


def rgb_cube():
    """Script 10.5.1: each vertex of the unit cube coloured by its own coordinates."""
    return _cube("rgbcube", CUBE_POINTS)


def cmy_cube():
    """Script 10.5.3: the RGB cube moved by T(1,1,1) S(-1,-1,-1) in its position
    coordinates only, so the colour at position p is 1 - p (eq. 10.12)."""
    return _cube("cmycube", 1.0 - CUBE_POINTS)


def hsv_prism():
    """Script 10.5.2: black at the apex, white at the centre of the hexagon at V = 1, the six
    pure hues at its corners (red at H = 0); six tetrahedral cells, whose boundary is six
    side triangles and the hexagon fanned around white."""
    hues = [(1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 1, 1), (0, 0, 1), (1, 0, 1)]
    points = [(0.0, 0.0, 0.0), (0.0, 0.0, 1.0)]
    points += [(math.cos(k * math.pi / 3), math.sin(k * math.pi / 3), 1.0) for k in range(6)]
    colours = [(0, 0, 0), (1, 1, 1)] + hues
    faces = []
    for k in range(6):
        a, b = 2 + k, 2 + (k + 1) % 6
        faces.append((0, b, a))   # side, facing out and down
        faces.append((1, a, b))   # top, facing up
    start = np.arange(0, 3 * len(faces) + 1, 3)
    return make_scene("hsvprism", np.asarray(points), start, np.concatenate(faces),
                      vertex_colors=np.column_stack([np.asarray(colours, float),
                                                     np.ones(8)]).astype(np.float32),
                      closed=True)

"""The light sources of §10.7.5: Script 10.7.2's point, directional and spot light on a
subdivided cube, and Script 10.7.3's three coloured spots on a 30 x 30 grid.

Script 10.7.1's TheLight: intensity 1, ambientIntensity 0.4, location (0, 0, 0), direction
(1, 0, 0), attenuation (1, 0, 0), radius 10, beamWidth pi/4, cutOffAngle pi/6. The cube is
grid3D:<10,10,10>:0.1 turned by -pi/6 about z and moved by 1 along x: the boundary of the
complex, 6 x 100 squares, each lit on its own (the reason Script 10.7.2 subdivides it).
"""
from __future__ import annotations

import math

import numpy as np

from vrender.renderer.model.scene import Light, make_scene

MAGENTA = (1.0, 0.0, 1.0)


def the_light(kind: str, colour) -> Light:
    """Script 10.7.1's generic light."""
    return Light(kind=kind, color=tuple(colour), intensity=1.0, ambient_intensity=0.4,
                 location=(0.0, 0.0, 0.0), direction=(1.0, 0.0, 0.0),
                 attenuation=(1.0, 0.0, 0.0), radius=10.0, beam_width=math.pi / 4,
                 cut_off_angle=math.pi / 6)


def grid_box(n: int, a: float):
    """The boundary of grid3D:<n,n,n>:a: n x n squares on each face of the cube of side
    n a, counter-clockwise seen from outside; (points, (6 n^2, 4) faces)."""
    k = np.arange(n + 1) * a
    side = n * a
    points, faces = [], []
    for axis in range(3):
        for high in (False, True):
            u_axis, v_axis = (axis + 1) % 3, (axis + 2) % 3
            base = len(points)
            for i in range(n + 1):
                for j in range(n + 1):
                    p = [0.0, 0.0, 0.0]
                    p[axis] = side if high else 0.0
                    p[u_axis], p[v_axis] = k[i], k[j]
                    points.append(p)
            for i in range(n):
                for j in range(n):
                    q = [base + i * (n + 1) + j, base + (i + 1) * (n + 1) + j,
                         base + (i + 1) * (n + 1) + j + 1, base + i * (n + 1) + j + 1]
                    faces.append(q if high else q[::-1])
    return np.asarray(points), np.asarray(faces)


def lit_cube(kind: str):
    """Script 10.7.2: the subdivided cube under one magenta light of ``kind``.

    The whole scene, cube and light, is turned half a turn about z, so that the faces the
    light reaches (those towards the origin) are those the default isometric view sees."""
    pts, faces = grid_box(10, 0.1)
    c, s = math.cos(-math.pi / 6), math.sin(-math.pi / 6)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    pts = pts @ rot.T + np.array([1.0, 0.0, 0.0])
    half_turn = np.diag([-1.0, -1.0, 1.0])
    pts = pts @ half_turn.T
    light = the_light(kind, MAGENTA)
    light = Light(**{**light.__dict__, "location": tuple(half_turn @ light.location),
                     "direction": tuple(half_turn @ light.direction)})
    start = np.arange(0, 4 * len(faces) + 1, 4)
    name = "lights" if kind == "point" else f"lights-{kind}"
    # each side of the cube has its own vertices, with the side's normal: the squares are
    # lit per vertex (as a VRML browser lights them), so a spot's edge is not a staircase
    normals = np.repeat(np.array([[-1, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0], [0, 0, -1],
                                  [0, 0, 1]], float) @ rot.T @ half_turn.T, 121, axis=0)
    return make_scene(name, pts, start, faces.reshape(-1), closed=True, lights=(light,),
                      vertex_normals=normals)


def spot(colour, location, direction=(0.0, 0.0, -1.0)) -> Light:
    """Script 10.7.3's spot generator: radius 100, beamWidth pi/16, cutOffAngle pi/4."""
    return Light(kind="spot", color=tuple(colour), location=tuple(location),
                 direction=tuple(direction), radius=100.0, beam_width=math.pi / 16,
                 cut_off_angle=math.pi / 4)


def spots():
    """Script 10.7.3: grid2D:<30,30>:1 under red, green and blue spots from 20 above. The
    square has normals per vertex (+z), so that it is lit per vertex (Gouraud) as a VRML
    browser lights it, not once per unit square."""
    n = 30
    k = np.arange(n + 1, dtype=float)
    gx, gy = np.meshgrid(k, k, indexing="ij")
    pts = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
    faces = [(i * (n + 1) + j, (i + 1) * (n + 1) + j, (i + 1) * (n + 1) + j + 1,
              i * (n + 1) + j + 1) for i in range(n) for j in range(n)]
    start = np.arange(0, 4 * len(faces) + 1, 4)
    lights = (spot((1, 0, 0), (10, 15, 20)), spot((0, 1, 0), (20, 10, 20)),
              spot((0, 0, 1), (20, 20, 20)))
    return make_scene("spots", pts, start, np.concatenate(faces), closed=False,
                      vertex_normals=np.tile([0.0, 0.0, 1.0], (len(pts), 1)), lights=lights)

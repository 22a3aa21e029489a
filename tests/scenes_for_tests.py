"""Small scenes built in the tests, independent of the loaders."""
import numpy as np

from vrender.renderer.scene import Material, make_scene


def box(lo=(0, 0, 0), hi=(1, 1, 1)):
    """Closed box, outward counter-clockwise quads: (8, 3) vertices and (6, 4) faces."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = np.array([(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0),
                  (x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)], float)
    f = np.array([(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (2, 3, 7, 6), (1, 2, 6, 5),
                  (0, 4, 7, 3)])
    return v, f


def scene_from(v, faces, colours=None, name="test", **kw):
    faces = [list(f) for f in faces]
    start = np.concatenate([[0], np.cumsum([len(f) for f in faces])])
    vert = np.concatenate(faces)
    mats = None
    fm = None
    if colours is not None:
        names = sorted(set(colours), key=list(colours).index)
        mats = [Material(name=str(c), diffuse=tuple(c)) for c in names]
        fm = [names.index(c) for c in colours]
    return make_scene(name, v, start, vert, fm, mats, **kw)


def cube_scene(lo=(0, 0, 0), hi=(1, 1, 1)):
    v, f = box(lo, hi)
    return scene_from(v, f)


def uv_sphere(n_lat=24, n_lon=48, radius=1.0):
    """Closed sphere of quads (triangles at the poles), outward."""
    lat = np.linspace(0, np.pi, n_lat + 1)[1:-1]
    lon = np.linspace(0, 2 * np.pi, n_lon, endpoint=False)
    ring = np.array([[np.sin(a) * np.cos(b), np.sin(a) * np.sin(b), np.cos(a)]
                     for a in lat for b in lon])
    v = np.vstack([[0, 0, 1], ring, [0, 0, -1]]) * radius
    faces = []
    for j in range(n_lon):
        faces.append((0, 1 + j, 1 + (j + 1) % n_lon))
    for i in range(n_lat - 2):
        for j in range(n_lon):
            a = 1 + i * n_lon + j
            b = 1 + i * n_lon + (j + 1) % n_lon
            faces.append((a, a + n_lon, b + n_lon, b))
    south = len(v) - 1
    base = 1 + (n_lat - 2) * n_lon
    for j in range(n_lon):
        faces.append((base + j, south, base + (j + 1) % n_lon))
    return v, faces

"""Small scenes built in the tests, independent of the loaders."""
import numpy as np

from vrender.renderer.model.scene import Material, make_scene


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


def icosphere(levels: int):
    """Unit icosphere: the icosahedron's 20 triangles each split into four ``levels`` times
    (20 * 4**levels triangles), the new vertices pushed onto the sphere; (V, 3) float64
    vertices and (F, 3) int64 outward counter-clockwise triangles."""
    t = (1.0 + 5.0 ** 0.5) / 2.0
    v = np.array([(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
                  (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)],
                 float)
    f = np.array([(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9),
                  (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2),
                  (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10),
                  (8, 6, 7), (9, 8, 1)], np.int64)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    for _ in range(levels):
        edges = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        key = np.sort(edges, axis=1)
        unique, inverse = np.unique(key[:, 0] * len(v) + key[:, 1], return_inverse=True)
        mid = v[unique // len(v)] + v[unique % len(v)]
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        m = (inverse.reshape(3, -1) + len(v)).T  # midpoints of edges 01, 12, 20
        v = np.vstack([v, mid])
        a, b, c = f[:, 0], f[:, 1], f[:, 2]
        m01, m12, m20 = m[:, 0], m[:, 1], m[:, 2]
        f = np.concatenate([np.column_stack([a, m01, m20]), np.column_stack([b, m12, m01]),
                            np.column_stack([c, m20, m12]), np.column_stack([m01, m12, m20])])
    return v, f


def write_binary_ply(path, v, f):
    """A binary little-endian PLY of triangles with no normals (what a scan exports)."""
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(v)}\n"
              "property float x\nproperty float y\nproperty float z\n"
              f"element face {len(f)}\nproperty list uchar int vertex_indices\nend_header\n")
    faces = np.empty(len(f), dtype=[("n", "u1"), ("i", "<i4", 3)])
    faces["n"] = 3
    faces["i"] = f
    with open(path, "wb") as out:
        out.write(header.encode("ascii"))
        out.write(np.ascontiguousarray(v, "<f4").tobytes())
        out.write(faces.tobytes())


def tessellated_box(n: int):
    """Closed unit cube whose every side is an n x n grid of squares, each cut into two
    triangles (12 n^2 triangles): a dense mesh with real creases at the cube's edges."""
    t = np.linspace(0.0, 1.0, n + 1)
    u, v = np.meshgrid(t, t, indexing="ij")
    u, v = u.ravel(), v.ravel()
    zero, one = np.zeros_like(u), np.ones_like(u)
    sides = [np.column_stack(s) for s in ((u, v, one), (v, u, zero), (one, u, v),
                                          (zero, v, u), (v, one, u), (u, zero, v))]
    k = np.arange(n)
    i, j = np.meshgrid(k, k, indexing="ij")
    a = (i * (n + 1) + j).ravel()
    quads = np.column_stack([a, a + n + 1, a + n + 2, a + 1])
    tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    per = (n + 1) ** 2
    return (np.vstack(sides),
            np.concatenate([tris + s * per for s in range(6)]).astype(np.int64))

"""PLY triangle strips (``element tristrips``, as classic range scans ship them): read by our
own PLY reader, binary and ASCII, with the -1 restart index, every other triangle turned over
so that the strip keeps one winding (renderer/load/ply.py)."""
import numpy as np
import pytest

from vrender.cli.main import main
from vrender.renderer.load import load_scene
from vrender.renderer.load.ply import strip_triangles
from vrender.renderer.options import RenderOptions
from vrender.renderer.pipeline import render
from vrender.renderer.model.scene import is_closed_oriented

N_AROUND, N_TUBE = 24, 12


def torus_vertices():
    """(N_AROUND * N_TUBE, 3) points of a torus about +z, ring i of the big circle, j of
    the tube."""
    i, j = np.meshgrid(np.arange(N_AROUND), np.arange(N_TUBE), indexing="ij")
    u, v = 2 * np.pi * i / N_AROUND, 2 * np.pi * j / N_TUBE
    r = 2.0 + 0.7 * np.cos(v)
    return np.stack([r * np.cos(u), r * np.sin(u), 0.7 * np.sin(v)], -1).reshape(-1, 3)


def vid(i, j):
    return (i % N_AROUND) * N_TUBE + j % N_TUBE


def band(i):
    """The strip of band i of the torus, closed round the tube: v(i, j), v(i+1, j) in turn,
    which makes its first triangle (and so every one) face outwards."""
    return [k for j in range(N_TUBE + 1) for k in (vid(i, j), vid(i + 1, j))]


def reference_triangles(rows):
    """The triangles of strips, decoded the plain way (GL_TRIANGLE_STRIP, -1 restarts)."""
    out = []
    for row in rows:
        strip = []
        for k in list(row) + [-1]:
            if k != -1:
                strip.append(k)
                continue
            for t in range(len(strip) - 2):
                a, b, c = strip[t:t + 3]
                if len({a, b, c}) == 3:
                    out.append((a, b, c) if t % 2 == 0 else (b, a, c))
            strip = []
    return np.array(out, np.int64)


def restarted():
    """Every band in one row, -1 between them (the Cyberware scans' layout)."""
    row = []
    for i in range(N_AROUND):
        row += band(i) + [-1]
    return [row[:-1]]


def joined():
    """Every band in one row, joined by repeated indices instead (degenerate triangles):
    the next band starts on an even position, so one joint index more where needed."""
    row = []
    for i in range(N_AROUND):
        strip = band(i)
        if row:
            row += [row[-1], strip[0]]
            if len(row) % 2:
                row.append(strip[0])
        row += strip
    return [row]


def header(fmt, vertices, rows, count_type, index_type, faces=0):
    lines = ["ply", f"format {fmt} 1.0", "comment strips of a torus",
             f"element vertex {len(vertices)}", "property float x", "property float y",
             "property float z"]
    if faces:
        lines += [f"element face {faces}", "property list uchar int vertex_indices"]
    if rows:
        lines += [f"element tristrips {len(rows)}",
                  f"property list {count_type} {index_type} vertex_indices"]
    return ("\n".join(lines + ["end_header"]) + "\n").encode()


def write_binary(path, rows, order="<", count_type="int", index_type="int"):
    types = {"int": "i4", "uint": "u4", "ushort": "u2", "uchar": "u1", "short": "i2"}
    v = torus_vertices().astype(order + "f4")
    body = v.tobytes()
    for row in rows:
        body += np.array([len(row)], order + types[count_type]).tobytes()
        body += np.array(row, order + types[index_type]).tobytes()
    fmt = "binary_little_endian" if order == "<" else "binary_big_endian"
    path.write_bytes(header(fmt, v, rows, count_type, index_type) + body)
    return path


def write_ascii(path, rows):
    v = torus_vertices().astype(np.float32)
    text = "".join(f"{x!r} {y!r} {z!r}\n" for x, y, z in v.tolist())
    text += "".join(f"{len(row)} " + " ".join(map(str, row)) + "\n" for row in rows)
    path.write_bytes(header("ascii", v, rows, "int", "int") + text.encode())
    return path


def write_triangles(path, triangles):
    """The equivalent binary triangle PLY: the same vertices, the triangles in order."""
    v = torus_vertices().astype("<f4")
    face = np.zeros(len(triangles), [("n", "u1"), ("i", "<i4", (3,))])
    face["n"], face["i"] = 3, triangles
    path.write_bytes(header("binary_little_endian", v, [], "", "", faces=len(triangles))
                     + v.tobytes() + face.tobytes())
    return path


def test_the_strip_kernel_decodes_as_gl_triangle_strip_does():
    rows = [[0, 1, 2, 3, 4, -1, 5, 6, 7], [8, 9, 10, 10, 11, 12, 13], [14, 15]]
    items = np.array([k for r in rows for k in r], np.int64)
    row_start = np.cumsum([0] + [len(r) for r in rows]).astype(np.int64)
    got = strip_triangles(items, row_start).reshape(-1, 3)
    np.testing.assert_array_equal(got, reference_triangles(rows))
    assert got.tolist()[:3] == [[0, 1, 2], [2, 1, 3], [2, 3, 4]]  # odd ones turned over
    assert [5, 6, 7] in got.tolist()       # -1 starts a new strip, with even parity again
    assert not any(len(set(t)) < 3 for t in got.tolist())  # joints left out


@pytest.fixture(scope="module")
def triangle_ply(tmp_path_factory):
    return write_triangles(tmp_path_factory.mktemp("ply") / "torus.ply",
                           reference_triangles(restarted()))


@pytest.mark.parametrize("encoding", ["binary-le-restart", "binary-be-bands", "ascii-restart",
                                      "ascii-joined", "binary-le-joined-ushort"])
def test_a_ply_of_triangle_strips_renders_as_its_triangles(tmp_path, triangle_ply,
                                                           encoding):
    if encoding == "binary-le-restart":
        rows = restarted()
        path = write_binary(tmp_path / "s.ply", rows)
    elif encoding == "binary-be-bands":
        rows = [band(i) for i in range(N_AROUND)]  # a row per strip
        path = write_binary(tmp_path / "s.ply", rows, ">", "ushort", "uint")
    elif encoding == "ascii-restart":
        rows = restarted()
        path = write_ascii(tmp_path / "s.ply", rows)
    elif encoding == "ascii-joined":
        rows = joined()
        path = write_ascii(tmp_path / "s.ply", rows)
    else:
        rows = [band(i) for i in range(N_AROUND)]
        path = write_binary(tmp_path / "s.ply", rows, "<", "uchar", "ushort")
    strips = load_scene(str(path))
    triangles = load_scene(str(triangle_ply))
    want = reference_triangles(rows)
    assert strips.n_faces == len(want) == 2 * N_AROUND * N_TUBE
    np.testing.assert_array_equal(strips.poly_vert.reshape(-1, 3), want)
    np.testing.assert_array_equal(strips.positions, triangles.positions)
    # one winding all round: closed and consistently oriented, faces turned outwards
    assert is_closed_oriented(strips.poly_start, strips.poly_vert, strips.positions)
    assert strips.closed
    centroid = strips.positions[strips.poly_vert].reshape(-1, 3, 3).mean(axis=1)
    ring = centroid * [1, 1, 0]
    tube_centre = 2.0 * ring / np.linalg.norm(ring, axis=1, keepdims=True)
    outward = np.einsum("ij,ij->i", strips.unit_normals(), centroid - tube_centre) > 0
    assert outward.all()
    for view in ("isometric", "twopoints"):
        opts = RenderOptions(view=view, size=(160, 120))
        a, b = render(strips, opts).rgba, render(triangles, opts).rgba
        assert np.any(a[..., :3] != 255)
        if encoding.endswith("restart"):
            np.testing.assert_array_equal(a, b)  # the same triangles in the same order
        else:
            assert np.mean(np.any(a != b, axis=2)) < 0.002  # ties of a new order only


def test_trimesh_would_have_read_a_point_cloud(tmp_path):
    """The reason for our reader: trimesh takes the strips for no faces at all."""
    import trimesh

    path = write_binary(tmp_path / "s.ply", restarted())
    loaded = trimesh.load(path, process=False)
    assert not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0


@pytest.mark.parametrize("cut", [10, 200])
def test_a_cut_strip_ply_is_a_one_line_error(capfdbinary, tmp_path, cut):
    for path in (write_binary(tmp_path / "b.ply", restarted()),
                 write_ascii(tmp_path / "a.ply", restarted())):
        data = path.read_bytes()
        path.write_bytes(data[:-cut])
        code = main([str(path), "-o", str(tmp_path / "x.png")])
        err = capfdbinary.readouterr().err.decode()
        assert code == 1, err
        assert len(err.strip().splitlines()) == 1 and str(path) in err
        assert "Traceback" not in err
        assert not (tmp_path / "x.png").exists()

"""The drawing's edges in object space (renderer/hsr/edges.py): visible and hidden pieces of the
creases, boundaries and contours, their polylines (renderer/kernels/polylines.py), and what
the SVG, PDF, SWF and PNG draw of them (--hidden-lines, --lines-only)."""
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scenes_for_tests import cube_scene, scene_from
from vrender.renderer import pipeline
from vrender.renderer.export import Need
from vrender.renderer.hsr.edges import scene_edges
from vrender.renderer.kernels.polylines import dashes, polylines
from vrender.renderer.options import render_options
from vrender.renderer.shading import hidden_lines, outline
from vrender.renderer.stages import project

SVG_NS = "{http://www.w3.org/2000/svg}"


def edge_work(scene, **options):
    o = render_options(format="svg", size=(300, 300), **options)
    w = pipeline.prepare(scene, o, front_to_back=True)
    w = pipeline.run(w, pipeline.stages(w, Need.FRAGMENTS))
    return w


def pieces_by_edge(scene, **options):
    """{scene edge (sorted vertex pair): [(hidden, length)]} of a view's pieces."""
    w = edge_work(scene, **options)
    seg = hidden_lines.segments(w.setup, w.polys, w.workstation)
    edges = scene_edges(w.scene, outline.smooth_joints(w.scene, None).vid)
    out = {}
    for e, xy, h in zip(seg.edge, seg.xy, seg.hidden):
        key = tuple(sorted((int(edges.a[e]), int(edges.b[e]))))
        out.setdefault(key, []).append((bool(h), float(np.hypot(*(xy[1] - xy[0])))))
    return w, out


def far_corner(w, scene) -> int:
    """The cube's vertex farthest from the eye (smallest NPC depth)."""
    h = np.column_stack([scene.positions, np.ones(8)]) @ w.viewing.clip_from_world.T
    return int(np.argmin(h[:, 2] / h[:, 3]))


def test_isometric_cube_hides_exactly_the_three_edges_at_its_far_corner():
    cube = cube_scene()
    w, pieces = pieces_by_edge(cube, view="isometric")
    far = far_corner(w, cube)
    assert len(pieces) == 12
    for key, parts in pieces.items():
        kinds = {h for h, _ in parts}
        # each edge wholly visible or wholly hidden, in one piece
        assert len(parts) == 1, (key, parts)
        assert kinds == {far in key}, (key, parts, far)


def test_edges_within_the_crease_angle_are_not_drawn():
    # two triangles folded by 30 degrees: the fold is drawn only with a crease below 30
    a = np.radians(30)
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, np.sin(a)]], float)
    s = scene_from(v, [(0, 1, 2), (1, 3, 2)])
    for crease, drawn in ((45, False), (20, True)):
        w = edge_work(s, view="orthoz", crease=crease, shading="flat")
        seg = hidden_lines.segments(w.setup, w.polys, w.workstation)
        edges = scene_edges(w.scene, outline.smooth_joints(w.scene, crease).vid)
        keys = {tuple(sorted((int(edges.a[e]), int(edges.b[e])))) for e in seg.edge}
        assert ((1, 2) in keys) is drawn
        assert {(0, 1), (0, 2), (1, 3), (2, 3)} <= keys  # the boundary


def _random_soup(seed: int, n: int):
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-1, 1, (n, 3))
    v = (centres[:, None, :] + rng.normal(0, 0.45, (n, 3, 3))).reshape(-1, 3)
    return scene_from(v, [(3 * i, 3 * i + 1, 3 * i + 2) for i in range(n)], name="soup")


def _oracle_hidden(points, own, tris, eps_xy=1e-4, eps_z=1e-7):
    """(P,) hidden, (P,) sure: a point (device x, y, NPC z) is hidden when some triangle
    (T, 3, 3) covers it in projection and is nearer at it, by ray casting against every
    triangle but its own (``own``, (P,) the face the point's edge bounds); ``sure`` is False
    where a triangle's edge or plane passes within the epsilons
    (the classification there is a tie)."""
    p = points[:, None, :]
    a, b, c = tris[None, :, 0], tris[None, :, 1], tris[None, :, 2]

    def side(u, v):
        e = v - u
        length = np.hypot(e[..., 0], e[..., 1])
        return (e[..., 0] * (p[..., 1] - u[..., 1]) - e[..., 1] * (p[..., 0] - u[..., 0])) \
            / np.where(length > 0, length, 1)

    s = np.stack([side(a, b), side(b, c), side(c, a)])
    orient = np.sign(((b - a)[..., 0] * (c - a)[..., 1] - (b - a)[..., 1] * (c - a)[..., 0]))
    s = s * orient
    inside = (s > eps_xy).all(axis=0)
    near_edge = (np.abs(s) <= eps_xy).any(axis=0) & (s > -eps_xy).all(axis=0)
    # the triangle's depth at the point (barycentric in the plane)
    d = (b - a)[..., 0] * (c - a)[..., 1] - (b - a)[..., 1] * (c - a)[..., 0]
    d = np.where(d == 0, np.inf, d)
    wb = ((p - a)[..., 0] * (c - a)[..., 1] - (p - a)[..., 1] * (c - a)[..., 0]) / d
    wc = ((b - a)[..., 0] * (p - a)[..., 1] - (b - a)[..., 1] * (p - a)[..., 0]) / d
    z = a[..., 2] + wb * (b - a)[..., 2] + wc * (c - a)[..., 2]
    gap = z - p[..., 2]
    other = np.arange(tris.shape[0])[None, :] != own[:, None]
    hidden = (inside & (gap > eps_z) & other).any(axis=1)
    tie = ((near_edge & (gap > eps_z)) | ((inside | near_edge) & (np.abs(gap) <= eps_z)))
    tie &= other
    return hidden, ~tie.any(axis=1)


hidden_checked: list = []


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 10_000), hsr=st.sampled_from(["depthsort", "bsp"]),
       view=st.sampled_from(["isometric", "orthox", "dimetric"]))
def test_edge_pieces_agree_with_ray_casting_against_every_face(seed, hsr, view):
    soup = _random_soup(seed, 12)
    w = edge_work(soup, view=view, hsr=hsr, cull=False)
    seg = hidden_lines.segments(w.setup, w.polys, w.workstation)
    # every face of the scene in device coordinates, straight from the view's matrices
    h = np.column_stack([soup.positions, np.ones(len(soup.positions))]) \
        @ w.viewing.clip_from_world.T
    npc = h[:, :3] / h[:, 3:]
    dev = np.column_stack([w.workstation.apply(npc[:, :2]), npc[:, 2]])
    tris = dev[soup.poly_vert.reshape(-1, 3)]
    # the pieces' ends in 3D: back along their scene edge (a straight line in device space)
    edges = scene_edges(w.scene, outline.smooth_joints(w.scene, None).vid)
    ea, eb = dev[edges.a[seg.edge]], dev[edges.b[seg.edge]]
    d2 = ((eb - ea)[:, :2] ** 2).sum(axis=1)
    checked = 0
    for u in (0.1, 0.3, 0.5, 0.7, 0.9):
        xy = seg.xy[:, 0] + u * (seg.xy[:, 1] - seg.xy[:, 0])
        t = ((xy - ea[:, :2]) * (eb - ea)[:, :2]).sum(axis=1) / d2
        pts = ea + t[:, None] * (eb - ea)
        hidden, sure = _oracle_hidden(pts, edges.f0[seg.edge], tris)
        assert np.array_equal(hidden[sure], seg.hidden[sure])
        checked += int(sure.sum())
    assert checked > 100
    hidden_checked.append(int(seg.hidden.sum()))
    # and the pieces of each edge cover it whole (but for rounding pieces under
    # TOL.edge_piece, a thousandth of a pixel, at its ends)
    length = np.hypot(*(seg.xy[:, 1] - seg.xy[:, 0]).T)
    total = np.bincount(seg.edge, weights=length, minlength=edges.n_edges)
    ends = np.hypot(*(eb - ea)[:, :2].T)
    assert np.allclose(total[seg.edge], ends, rtol=0, atol=1e-2)


def test_the_oracle_checked_hidden_pieces_too():
    # the soups overlap: the test above compared hidden pieces, not only visible ones
    test_edge_pieces_agree_with_ray_casting_against_every_face()
    assert sum(hidden_checked) > 10


def test_polylines_chain_pieces_through_points_where_two_meet():
    square = np.array([[[0, 0], [1, 0]], [[1, 0], [1, 1]], [[1, 1], [0, 1]], [[0, 1], [0, 0]]],
                      float)
    xy, start = polylines(square)
    assert len(start) == 2 and len(xy) == 5  # one closed loop
    # a T: three lines end at the corner; collinear pieces are one straight line
    tee = np.array([[[0, 0], [1, 0]], [[1, 0], [2, 0]], [[1, 0], [1, 1]], [[2, 0], [3, 0]]],
                   float)
    xy, start = polylines(tee)
    lines = sorted(sorted(map(tuple, xy[a:b].tolist())) for a, b in zip(start[:-1], start[1:]))
    assert lines == [[(0.0, 0.0), (1.0, 0.0)], [(1.0, 0.0), (1.0, 1.0)],
                     [(1.0, 0.0), (3.0, 0.0)]]


def test_dashes_follow_the_pattern_along_a_polyline():
    xy = np.array([[0, 0], [10, 0], [10, 8]], float)
    d, s = dashes(xy, np.array([0, 3]), 3.0, 2.0)
    lengths = [float(np.hypot(*(d[b - 1] - d[a]))) for a, b in zip(s[:-1], s[1:])]
    # 18 pixels: dashes at 0-3, 5-8, 10-13 (split at the corner: 10 is the corner), 15-18
    assert np.allclose(lengths, [3, 3, 3, 3])
    assert np.allclose(d[s[2]], [10, 0])


# ---- the files ------------------------------------------------------------------------------

def render_file(tmp_path, name, *args):
    from vrender.cli.main import main

    path = tmp_path / name
    assert main([*map(str, args), "-q", "-o", str(path)]) in (0, None)
    return path


def svg_paths(path):
    return list(ET.parse(path).getroot().iter(f"{SVG_NS}path"))


def test_svg_hidden_lines_dashed_are_the_cube_far_corner_edges(tmp_path):
    from vrender.renderer.load import load_scene  # noqa: F401

    cube = tmp_path / "cube.obj"
    v = cube_scene().positions
    faces = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (2, 3, 7, 6), (1, 2, 6, 5), (0, 4, 7, 3)]
    cube.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in v)
                    + "".join("f " + " ".join(str(i + 1) for i in f) + "\n" for f in faces))
    path = render_file(tmp_path, "cube.svg", cube, "--view", "isometric", "--hidden-lines",
                       "dashed")
    dashed = [p for p in svg_paths(path) if p.get("stroke-dasharray")]
    assert len(dashed) == 1
    # three polylines of one step each (a move and one line), meeting at the far corner
    data = dashed[0].get("d")
    moves = re.findall(r"M(-?\d+) (-?\d+)l(-?\d+) (-?\d+)(?= M|$)", data)
    assert len(moves) == 3 and len(re.findall("M", data)) == 3, data
    ends = [{(int(x), int(y)), (int(x) + int(dx), int(y) + int(dy))} for x, y, dx, dy in moves]
    assert len(ends[0] & ends[1] & ends[2]) == 1
    solid = [p for p in svg_paths(path) if p.get("fill") == "none"
             and not p.get("stroke-dasharray")]
    assert len(solid) == 1


@pytest.mark.parametrize("fmt", ["svg", "pdf", "swf"])
def test_lines_only_has_no_filled_path(tmp_path, fmt):
    path = render_file(tmp_path, f"house.{fmt}", "house", "--lines-only")
    if fmt == "svg":
        paths = svg_paths(path)
        assert paths and all(p.get("fill") == "none" for p in paths)
    elif fmt == "pdf":
        import zlib

        data = path.read_bytes()
        stream = data[data.index(b"stream\n") + 7:data.index(b"\nendstream")]
        ops = zlib.decompress(stream).decode()
        assert " S Q" in ops
        # the background rectangle is the one fill
        assert re.findall(r"(?<![a-zA-Z])[fB]\*?(?![a-zA-Z])", ops) == ["f"]
        assert " re f" in ops
    else:
        from yaswfp.swfparser import parsefile

        shapes = [t for t in parsefile(str(path)).tags if t.name == "DefineShape3"]
        assert shapes
        assert all(len(s.Shapes.FillStyles.FillStyles) == 0 for s in shapes)


def test_png_lines_only_is_the_outlines_over_the_background(tmp_path):
    from PIL import Image

    plain = np.asarray(Image.open(render_file(tmp_path, "a.png", "house")))
    lines = np.asarray(Image.open(render_file(tmp_path, "b.png", "house", "--lines-only")))
    dark = lines[..., :3].sum(axis=2) < 3 * 128
    # the line pixels are the picture's line pixels; everything else is the background
    assert dark.sum() > 1000
    assert np.array_equal(lines[dark], plain[dark])
    assert np.all(lines[~dark][:, :3] > 128)
    assert (lines[~dark][:, :3].sum(axis=1) == 765).mean() > 0.95


def test_an_edge_seen_along_the_cut_between_two_pieces_of_an_occluder_is_hidden():
    """A square made of two triangles stands in front of a far triangle whose long edge (a
    boundary) lies exactly behind the square's diagonal cut: the cut is no line of the
    drawing, and the far edge is hidden along all of it, not drawn through the square."""
    near = [(0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]
    far = [(0, 0, 0), (1, 0, 0), (1, 1, 0)]
    v = np.array(near + far, float)
    scene = scene_from(v, [(0, 1, 2), (0, 2, 3), (4, 5, 6)])
    _, pieces = pieces_by_edge(scene, view="orthoz", cull=False)
    diagonal = pieces[(4, 6)]
    assert diagonal and all(h for h, _ in diagonal), diagonal
    assert (0, 2) not in pieces      # the near square's cut, within the crease angle


def test_a_box_seen_along_an_axis_is_outlined_by_its_front_faces_edges():
    """Looking down z, a box's four side faces are seen edge-on: their edges with the front
    face are the outline of the picture, drawn whole and visible (a contour), and the back
    face's edges behind them are hidden."""
    cube = cube_scene()
    w, pieces = pieces_by_edge(cube, view="orthoz")
    h = np.column_stack([cube.positions, np.ones(8)]) @ w.viewing.clip_from_world.T
    depth = h[:, 2] / h[:, 3]
    near = set(np.flatnonzero(depth > np.median(depth)).tolist())
    outline_edges = [k for k in pieces if set(k) <= near]
    assert len(outline_edges) == 4
    for key in outline_edges:
        assert not any(hidden for hidden, _ in pieces[key]), (key, pieces[key])
        assert sum(length for _, length in pieces[key]) > 50


def test_the_jewels_outline_is_drawn_where_its_faces_are_seen_edge_on():
    """In the isometric view the jewel's green solid shows faces exactly edge-on along its
    outline: every outline pixel of the picture (lines only) lies within 2 pixels of a
    visible piece of the drawing's edges."""
    from vrender.renderer.load import load_scene

    jewel = load_scene("jewel")
    options = dict(view="isometric", lines_only=True)
    w = edge_work(jewel, **options)
    seg = hidden_lines.segments(w.setup, w.polys, w.workstation)
    shown = pipeline.render(jewel, render_options(size=(300, 300), **options)).rgba
    ink = shown[..., :3].astype(int).sum(axis=2) < 3 * 128
    drawn = np.zeros_like(ink)
    for (a, b), hidden in zip(seg.xy, seg.hidden):
        if hidden:
            continue
        for t in np.linspace(0, 1, int(np.hypot(*(b - a)) * 4) + 2):
            x, y = (a + t * (b - a)).astype(int)
            drawn[max(y - 2, 0):y + 3, max(x - 2, 0):x + 3] = True
    assert ink.sum() > 500
    assert (ink & ~drawn).sum() <= 0.002 * ink.sum()

"""The scene operations of §10.8 (renderer/model/operations.py): cells (Script 10.8.4), selection,
exploded views (Script 10.8.6), orthogonal projection onto any plane (§10.8.1), sections."""
import json

import numpy as np
import pytest
import trimesh
from hypothesis import given
from hypothesis import strategies as st

import vrender
from vrender.cli.main import main
from vrender.renderer import pipeline
from vrender.renderer.model import operations
from vrender.renderer.errors import OptionError, RenderError
from vrender.renderer.load import load_scene
from vrender.renderer.options import RenderOptions
from vrender.renderer.stages.view import resolve, standard_view

from scenes_for_tests import box, scene_from

HOUSE = load_scene("house")
JEWEL = load_scene("jewel")


def run(capfdbinary, *args):
    code = main([str(a) for a in args])
    out, err = capfdbinary.readouterr()
    return code, out, err.decode(errors="replace")


def one_line_error(err: str, code: int, expected: int) -> bool:
    return code == expected and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def corners(scene, f):
    return scene.positions[scene.poly_vert[scene.poly_start[f]:scene.poly_start[f + 1]]]


# ---- cells (Script 10.8.4): the cells themselves in tests/test_cells.py -----------------

def test_render_cells_lists_parts_and_cells_with_their_counts(capfdbinary):
    code, out, _ = run(capfdbinary, "cells", "house")
    text = out.decode()
    assert code == 0
    assert text.splitlines()[0] == ("scene house: 5 parts, 161 convex cells (0 bodies, "
                                    "161 polygons), 161 faces")
    assert "  ground: 140 faces, 140 cells (0 bodies, 140 polygons): ground/0 .. ground/139" \
        in text
    code, out, _ = run(capfdbinary, "cells", "jewel", "--json")
    info = json.loads(out)
    assert (info["cells"], info["bodies"]) == (3, 3)
    assert info["parts"][2]["cells"] == [{"name": "convex3/0", "kind": "body", "faces": 42}]
    code, out, _ = run(capfdbinary, "cells", "house", "--only", "side*", "--all")
    assert "side0/6  polygon, 1 face" in out.decode() and "front" not in out.decode()


# ---- selection -------------------------------------------------------------------------------

def test_only_and_exclude_select_parts_and_cells_by_glob_patterns():
    sides = operations.select(HOUSE, ("side*",), None)
    assert sides.part_names == ("side0", "side1") and sides.n_faces == 14
    np.testing.assert_array_equal(sides.source_face, np.arange(7, 21))
    walls = operations.select(HOUSE, None, ("ground",))
    assert walls.part_names == ("front", "back", "side0", "side1") and walls.n_faces == 21
    some = operations.select(HOUSE, ("ground/1?", "back"), ("ground/13",))
    assert some.part_names == ("back", "ground") and some.n_faces == 1 + 9
    for f in range(some.n_faces):
        np.testing.assert_array_equal(corners(some, f), corners(HOUSE, some.source_face[f]))


def test_a_render_of_selected_parts_shows_only_their_faces():
    picture = vrender.render(HOUSE, only="front,side0", size="160x120")
    seen = np.unique(picture.face_id[picture.face_id >= 0])
    part = np.searchsorted(HOUSE.part_start, seen, side="right") - 1
    assert set(np.asarray(HOUSE.part_names)[part]) == {"front", "side0"}


def test_a_pattern_matching_nothing_and_an_empty_selection_are_errors(capfdbinary, tmp_path):
    out = tmp_path / "x.png"
    code, _, err = run(capfdbinary, "house", "--only", "roof", "-o", out)
    assert one_line_error(err, code, 1) and "--only 'roof' matches no part or cell" in err
    code, _, err = run(capfdbinary, "house", "--exclude", "*", "-o", out)
    assert one_line_error(err, code, 1) and "leave nothing of house" in err
    assert not out.exists()


# ---- exploded views (Script 10.8.6) --------------------------------------------------------

@given(st.sampled_from(["nodes", "cells", "polygons"]), st.sampled_from(["house", "jewel"]),
       st.tuples(*[st.floats(1.0, 4.0)] * 3))
def test_exploded_parts_move_by_s_minus_1_times_their_centre_and_keep_their_shape(
        what, name, factors):
    scene = {"house": HOUSE, "jewel": JEWEL}[name]
    exploded = operations.explode(scene, factors, what)
    group = operations.groups(scene, what)
    s = np.array(factors)
    assert exploded.n_faces == scene.n_faces
    np.testing.assert_array_equal(exploded.face_sizes, scene.face_sizes)
    for g in np.unique(group):
        faces = np.flatnonzero(group == g)
        pts = np.vstack([corners(scene, f) for f in faces])
        centre = (pts.min(axis=0) + pts.max(axis=0)) / 2
        t = s * centre - centre
        for f in faces:
            # exactly the part's points moved by t: the same shape, in the same order
            np.testing.assert_array_equal(corners(exploded, f), corners(scene, f) + t)


def test_exploded_polygons_share_no_vertex_and_factor_one_changes_nothing():
    apart = operations.explode(JEWEL, (1.2, 1.2, 1.2), "polygons")
    assert len(np.unique(apart.poly_vert)) == len(apart.poly_vert)
    assert not apart.closed  # loose polygons: drawn two-sided
    assert operations.explode(JEWEL, (1.2, 1.2, 1.2), "cells").closed  # closed bodies
    assert operations.explode(JEWEL, (1.0, 1.0, 1.0), "cells") is JEWEL


def test_every_backend_draws_the_same_exploded_view():
    pictures = {hsr: vrender.render(HOUSE, explode="1.5", hsr=hsr, size="160x120",
                                    view="isometric")
                for hsr in ("zbuffer", "depthsort", "bsp")}
    base = pictures["zbuffer"].face_id
    assert (base >= 0).mean() > 0.2
    for hsr in ("depthsort", "bsp"):
        assert (pictures[hsr].face_id == base).mean() > 0.99


def test_the_derived_scene_and_its_bsp_tree_are_built_once_for_many_views():
    scene = load_scene("jewel")
    runs = pipeline.STAGE_RUNS["bsp"]
    for view in ("isometric", "trimetric", "cabinet"):
        vrender.render(scene, view=view, explode="1.5", hsr="bsp", size="40x30")
    derived = [v for k, v in scene.cache.items() if isinstance(k, tuple) and
               k[0] is operations.derived_scene]
    assert len(derived) == 1 and pipeline.STAGE_RUNS["bsp"] == runs + 3
    assert len([k for k in derived[0].cache if isinstance(k, tuple)
                and k[0] is pipeline.scene_tree]) == 1


def test_an_explosion_beyond_the_coordinate_limit_is_an_error(capfdbinary, tmp_path):
    code, _, err = run(capfdbinary, "house", "--explode", "1e160", "-o", tmp_path / "x.png")
    assert one_line_error(err, code, 1) and "use smaller factors" in err


@pytest.mark.parametrize("args, message", [
    (("--explode", "0.5,1,1"), "each factor must be at least 1"),
    (("--explode", "1,2"), "has 2 numbers"),
    (("--explode", "a"), "is not sx,sy,sz"),
    (("--explode-parts", "cells"), "give --explode too"),
    (("--explode", "2", "--explode-parts", "wings"), "'wings' is not one of"),
])
def test_bad_explode_values_are_one_line_usage_errors(capfdbinary, tmp_path, args, message):
    code, _, err = run(capfdbinary, "house", *args, "-o", tmp_path / "x.png")
    assert one_line_error(err, code, 2) and message in err, err


# ---- orthogonal projection onto any plane (§10.8.1) ----------------------------------------

def test_onto_the_plane_x_0_is_the_orthox_view(capfdbinary, tmp_path):
    a, b = tmp_path / "onto.png", tmp_path / "orthox.png"
    assert run(capfdbinary, "house", "--onto", "1,0,0,0", "-o", a)[0] == 0
    assert run(capfdbinary, "house", "--view", "orthox", "-o", b)[0] == 0
    assert a.read_bytes() == b.read_bytes()
    vm = RenderOptions(onto=(0, 0, 1, 0)).view_model
    oz = standard_view("orthoz")
    assert (vm.vpn, vm.vuv, vm.prp, vm.window) == (oz.vpn, oz.vuv, oz.prp, oz.window)


unit = st.floats(-1.0, 1.0)


@given(st.tuples(unit, unit, unit).filter(lambda n: np.linalg.norm(n) > 0.05),
       st.floats(-10, 10), st.tuples(unit, unit, unit), st.tuples(unit, unit, unit),
       st.floats(-5, 5))
def test_a_projection_onto_any_plane_keeps_the_length_of_segments_parallel_to_it(
        normal, d, p, direction, along):
    vm = RenderOptions(onto=normal + (d,)).view_model
    n = np.array(normal) / np.linalg.norm(normal)
    assert np.linalg.norm(np.cross(vm.vuv, vm.vpn)) > 0  # VUV x VPN != 0
    np.testing.assert_allclose(vm.dop_world(), -n, atol=1e-12)  # orthogonal: DOP = -VPN
    viewing = resolve(vm, np.array([[-20.0] * 3, [20.0] * 3]))
    m = viewing.clip_from_world

    def screen(x):
        h = m @ np.append(x, 1.0)
        return h[:2] / h[3]

    t = np.array(direction) - np.dot(direction, n) * n  # parallel to the plane
    q = np.array(p)
    # the window is 2 wide over NPC's 2: a length on the plane is the same length on screen
    assert np.linalg.norm(screen(q + t) - screen(q)) == pytest.approx(np.linalg.norm(t),
                                                                      abs=1e-9)
    # a segment along the normal is seen end-on
    assert np.linalg.norm(screen(q + along * n) - screen(q)) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("args", [("--view", "isometric"), ("--view", "orthoy"),
                                  ("--eye", "30,20,10"), ("--vpn", "1,1,1")])
def test_onto_with_another_view_is_a_one_line_usage_error(capfdbinary, tmp_path, args):
    code, _, err = run(capfdbinary, "house", "--onto", "1,1,1,0", *args,
                       "-o", tmp_path / "x.png")
    assert one_line_error(err, code, 2) and "--onto builds its own view model" in err


@pytest.mark.parametrize("option", ["--onto", "--section"])
@pytest.mark.parametrize("value, message", [("0,0,0,1", "a, b and c are all zero"),
                                            ("1,2,3", "has 3 numbers, expected 4"),
                                            ("1,nan,0,0", "finite")])
def test_bad_planes_are_one_line_usage_errors(capfdbinary, tmp_path, option, value, message):
    code, _, err = run(capfdbinary, "house", option, value, "-o", tmp_path / "x.png")
    assert one_line_error(err, code, 2) and message in err, err


# ---- sections ------------------------------------------------------------------------------

planes = st.tuples(unit, unit, unit).filter(lambda n: np.linalg.norm(n) > 0.05)


@given(st.sampled_from(["house", "jewel"]), planes, st.floats(0.0, 1.0))
def test_a_section_keeps_only_the_half_space_and_what_lies_wholly_in_it(name, normal, where):
    scene = {"house": HOUSE, "jewel": JEWEL}[name]
    n = np.array(normal)
    lo, hi = scene.bounds()
    # a plane through a point of the scene's box, so that it cuts
    d = -float(n @ (lo + where * (hi - lo)))
    value = scene.positions[scene.poly_vert] @ n + d
    size = float(np.linalg.norm(hi - lo))
    # a corner within a rounding of the plane is on it: the clipper sums the plane's terms in
    # its own order and may put it a hair on either side
    on = 1e-12 * size
    if (value > on).all():
        with pytest.raises(RenderError, match="leaves nothing"):
            operations.section(scene, tuple(n) + (d,))
        return
    if (value > -on).all():
        # the plane only touches the scene (through a corner of its box): what is kept has
        # no area, or a rounding's worth, so either answer is right
        try:
            operations.section(scene, tuple(n) + (d,))
        except RenderError as e:
            assert "leaves nothing" in str(e)
        return
    cut = operations.section(scene, tuple(n) + (d,))
    if (value <= on).all():
        # nothing to cut away, but for corners on the plane itself
        if (value < -on).all():
            assert cut is scene
        return
    assert (cut.positions[cut.poly_vert] @ n + d <= on).all()
    assert not cut.closed  # cut faces are left open
    corner_face = np.repeat(np.arange(scene.n_faces), scene.face_sizes)
    # faces wholly inside, not touching the plane (a corner on it may be cut a hair)
    inside = np.ones(scene.n_faces, bool)
    np.logical_and.at(inside, corner_face, value < -on)
    kept = {int(f): k for k, f in enumerate(cut.source_face)}
    for f in np.flatnonzero(inside):
        np.testing.assert_array_equal(corners(cut, kept[f]), corners(scene, f))
    # the cut pieces lie in their faces' planes, with the faces' materials
    normals = scene.unit_normals()
    for k, f in enumerate(cut.source_face):
        assert cut.face_material[k] == scene.face_material[f]
        offsets = (corners(cut, k) - corners(scene, f)[0]) @ normals[f]
        assert np.abs(offsets).max() <= 1e-9 * size


def test_a_section_never_draws_a_point_on_the_removed_side():
    """Seen from above with the window mapped literally, world x is the picture's column:
    nothing of the house is drawn right of the plane x = 7, which the whole house is not."""
    # prp above the window centre: an orthogonal projection
    top = dict(vpn=(0, 0, 1), vuv=(0, 1, 0), prp=(7, 5, 1), window=(-1, -1, 15, 11),
               frame="window", size="320x240", view="orthoz")
    column_of_plane = (7 + 1) / 16 * 320
    for hsr in ("zbuffer", "depthsort", "bsp"):
        whole = vrender.render(HOUSE, hsr=hsr, **top)
        cut = vrender.render(HOUSE, section="1,0,0,-7", hsr=hsr, **top)
        drawn_whole = np.nonzero((whole.face_id >= 0).any(axis=0))[0]
        drawn_cut = np.nonzero((cut.face_id >= 0).any(axis=0))[0]
        assert drawn_whole.max() > column_of_plane + 100
        assert drawn_cut.max() <= column_of_plane + 1
        assert drawn_cut.min() == drawn_whole.min()


def test_a_sectioned_closed_mesh_is_open_and_drawn_two_sided():
    scene = vrender.load(trimesh.creation.box())
    assert scene.closed
    cut = operations.section(scene, (0.0, 0.0, 1.0, 0.0))
    assert not cut.closed and cut.bounds()[1][2] == 0.0
    picture = vrender.render(scene, section="0,0,1,0", view="isometric", size="80x60")
    assert picture.stats["cull"]["back_face_culling"] is False


def test_a_section_carries_vertex_colours_to_the_cut(models):
    scene = vrender.load(models / "khronos-box-vertex-colors/BoxVertexColors.glb")
    cut = operations.section(operations.turn_up(scene, "+y"),
                                                    (0.0, 0.0, 1.0, 0.0))
    assert cut.vertex_colors is not None and len(cut.vertex_colors) == cut.n_vertices
    assert cut.vertex_colors.dtype == np.float32
    assert np.isfinite(cut.vertex_colors).all()


def test_a_section_removing_everything_is_an_error(capfdbinary, tmp_path):
    code, _, err = run(capfdbinary, "house", "--section", "0,0,1,100", "-o",
                       tmp_path / "x.png")
    assert one_line_error(err, code, 1) and "leaves nothing of house" in err


def test_operations_reach_every_output_path():
    """render, fragments and ordered all see the derived scene (the pipeline applies it)."""
    opts = RenderOptions(hsr="bsp", size=(80, 60), only=("ground",))
    work = pipeline.ordered(HOUSE, opts)
    assert work.scene.part_names == ("ground",) and work.polys.n_faces <= 140
    frags = pipeline.fragments(HOUSE, opts)
    assert set(np.unique(frags.face)) <= set(range(140))
    with pytest.raises(OptionError):
        RenderOptions(explode_parts="nodes")

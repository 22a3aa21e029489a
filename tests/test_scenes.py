"""Built-in scenes: the house of Scripts 10.8.1-10.8.2 and the jewels of Script 10.3.1."""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from vrender.scenes import BUILTIN, build, builtin_names

GOLD, WHITE, BLUE = (0.73, 0.6, 0.1), (1.0, 1.0, 1.0), (0.0, 0.0, 1.0)


# ------------------------------------------------------------------ helpers

def faces_of(scene, part=None):
    """[(k, (n, 3) corner points)] of every face, or only of the named part."""
    starts = scene.poly_start
    lo, hi = 0, scene.n_faces
    if part is not None:
        k = scene.part_names.index(part)
        lo, hi = scene.part_start[k], scene.part_start[k + 1]
    return [(f, scene.positions[scene.poly_vert[starts[f]:starts[f + 1]]]) for f in range(lo, hi)]


def newell(p):
    q = np.roll(p, -1, axis=0)
    return 0.5 * np.array([np.sum((p[:, 1] - q[:, 1]) * (p[:, 2] + q[:, 2])),
                           np.sum((p[:, 2] - q[:, 2]) * (p[:, 0] + q[:, 0])),
                           np.sum((p[:, 0] - q[:, 0]) * (p[:, 1] + q[:, 1]))])


def area(p):
    return float(np.linalg.norm(newell(p)))


def contains(poly, point, normal):
    """Point strictly inside a convex planar polygon (CCW about normal)."""
    q = np.roll(poly, -1, axis=0)
    side = np.cross(q - poly, point - poly) @ normal
    return bool(np.all(side > 1e-9))


def part_extent(scene, part):
    pts = np.vstack([p for _, p in faces_of(scene, part)])
    return pts.min(axis=0), pts.max(axis=0)


@pytest.fixture(scope="module")
def house():
    return build("house")


# ------------------------------------------------------------------ registry

def test_builtin_names_include_house_and_jewels():
    assert {"house", "jewel", "convex1", "convex2", "convex3"} <= set(builtin_names())
    assert builtin_names() == sorted(BUILTIN)


def test_build_is_case_insensitive():
    assert build("HoUsE").n_faces == build("house").n_faces


def test_build_unknown_name_is_key_error():
    with pytest.raises(KeyError, match="built-ins"):
        build("no-such-scene")


def test_builtin_scenes_do_not_import_trimesh():
    code = ("import sys; from vrender.scenes import build; build('house'); build('jewel'); "
            "print('trimesh' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


# ------------------------------------------------------------------ house

def test_house_parts_in_order(house):
    assert house.part_names == ("front", "back", "side0", "side1", "ground")


def test_house_is_an_open_surface(house):
    assert house.closed is False


def test_house_materials_are_gold_white_blue(house):
    assert [m.diffuse for m in house.materials] == [GOLD, WHITE, BLUE]


def test_front_wall_at_x14_spanning_y0_10_z0_7(house):
    lo, hi = part_extent(house, "front")
    np.testing.assert_allclose(lo, [14, 0, 0], atol=1e-12)
    np.testing.assert_allclose(hi, [14, 10, 7], atol=1e-12)


def test_back_wall_at_x0_spanning_y0_10_z0_7(house):
    lo, hi = part_extent(house, "back")
    np.testing.assert_allclose(lo, [0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(hi, [0, 10, 7], atol=1e-12)


@pytest.mark.parametrize("part, y", [("side0", 0.0), ("side1", 10.0)])
def test_side_walls_at_y0_and_y10_spanning_x0_14_z0_7(house, part, y):
    lo, hi = part_extent(house, part)
    np.testing.assert_allclose(lo, [0, y, 0], atol=1e-12)
    np.testing.assert_allclose(hi, [14, y, 7], atol=1e-12)


def test_ground_at_z0_spanning_14_by_10(house):
    lo, hi = part_extent(house, "ground")
    np.testing.assert_allclose(lo, [0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(hi, [14, 10, 0], atol=1e-12)


def test_front_wall_area_is_70_minus_door_minus_window(house):
    door, window = 2 * 5, 3 * 3  # door 3..5 x 0..5, window 6..9 x 2..5 (Script 10.8.1)
    total = sum(area(p) for _, p in faces_of(house, "front"))
    assert total == pytest.approx(70 - door - window)


@pytest.mark.parametrize("part", ["side0", "side1"])
def test_side_wall_area_is_98_minus_two_windows(house, part):
    windows = 2 * (2 * 3)  # 3..5 x 2..5 and 8..10 x 2..5
    total = sum(area(p) for _, p in faces_of(house, part))
    assert total == pytest.approx(98 - windows)


def test_back_wall_area_is_70(house):
    assert sum(area(p) for _, p in faces_of(house, "back")) == pytest.approx(70)


def _wall_coverage(house, part, to3d, width, height):
    """How many cells of a wall cover each point of a fine grid on it; the grid steps are
    irrational so that no sample lands on a cell edge."""
    faces = [p for _, p in faces_of(house, part)]
    normals = [newell(p) for p in faces]
    cover = {}
    for u in np.arange(math.sqrt(2) / 40, width, math.sqrt(2) / 7):
        for v in np.arange(math.sqrt(3) / 40, height, math.sqrt(3) / 7):
            x = to3d(u, v)
            cover[(u, v)] = sum(contains(p, x, n) for p, n in zip(faces, normals))
    return cover


def test_front_wall_cells_tile_it_except_door_and_window(house):
    cover = _wall_coverage(house, "front", lambda u, v: np.array([14.0, u, v]), 10, 7)
    for (u, v), n in cover.items():
        in_door = 3 < u < 5 and v < 5
        in_window = 6 < u < 9 and 2 < v < 5
        # the slanted edges (5,5)-(5.5,7) and (6,5)-(5.5,7) only pass between cells
        assert n == (0 if in_door or in_window else 1), (u, v)


def test_side_wall_cells_tile_it_except_two_windows(house):
    cover = _wall_coverage(house, "side0", lambda u, v: np.array([u, 0.0, v]), 14, 7)
    for (u, v), n in cover.items():
        in_window = (3 < u < 5 or 8 < u < 10) and 2 < v < 5
        assert n == (0 if in_window else 1), (u, v)


def test_wall_faces_face_the_way_the_script_turns_them(house):
    expected = {"front": (1, 0, 0), "back": (1, 0, 0), "side0": (0, -1, 0), "side1": (0, -1, 0),
                "ground": (0, 0, 1)}
    for part, direction in expected.items():
        for _, p in faces_of(house, part):
            n = newell(p)
            np.testing.assert_allclose(n / np.linalg.norm(n), direction, atol=1e-12)


def test_ground_has_140_unit_squares(house):
    squares = faces_of(house, "ground")
    assert len(squares) == 140
    assert all(len(p) == 4 and area(p) == pytest.approx(1.0) for _, p in squares)


def test_ground_has_70_white_and_70_blue_squares(house):
    colors = [house.materials[house.face_material[f]].diffuse for f, _ in faces_of(house, "ground")]
    assert colors.count(WHITE) == 70 and colors.count(BLUE) == 70


def test_ground_square_at_origin_is_white(house):
    for f, p in faces_of(house, "ground"):
        if np.allclose(p.min(axis=0), 0):
            assert house.materials[house.face_material[f]].diffuse == WHITE
            return
    pytest.fail("no ground square at [0,1]^2")


def test_ground_is_white_where_floor_x_plus_floor_y_is_even(house):
    for f, p in faces_of(house, "ground"):
        i, j = np.floor(p[:, :2].min(axis=0)).astype(int)
        want = WHITE if (i + j) % 2 == 0 else BLUE
        assert house.materials[house.face_material[f]].diffuse == want


def test_gold_on_walls_only(house):
    for part in ("front", "back", "side0", "side1"):
        assert {house.materials[house.face_material[f]].diffuse
                for f, _ in faces_of(house, part)} == {GOLD}
    assert GOLD not in {house.materials[house.face_material[f]].diffuse
                        for f, _ in faces_of(house, "ground")}


def test_house_cells_are_convex_hulls(house):
    for _, p in faces_of(house):
        n = newell(p)
        q, r = np.roll(p, -1, axis=0), np.roll(p, -2, axis=0)
        turns = np.cross(q - p, r - q) @ n
        assert np.all(turns > 0)  # strictly convex, CCW: no collinear points kept


# ------------------------------------------------------------------ jewels

def rot(i, j, a):
    m = np.eye(3)
    i, j = i - 1, j - 1
    m[i, i] = m[j, j] = math.cos(a)
    m[i, j], m[j, i] = -math.sin(a), math.sin(a)
    return m


JEWEL_ROTATIONS = [rot(2, 3, math.pi / 4), rot(3, 1, math.pi / 4), rot(1, 2, math.pi / 4)]


def inside_by_definition(level, points):
    """Membership straight from Script 10.3.1: p in R P iff R^-1 p in P."""
    if level == 1:
        return np.all(np.abs(points) <= 0.5, axis=1)
    ok = np.ones(len(points), bool)
    for r in JEWEL_ROTATIONS:
        ok &= inside_by_definition(level - 1, points @ r)  # rows: R^T p = R^-1 p
    return ok


def face_planes(scene):
    normals, offsets = [], []
    for _, p in faces_of(scene):
        n = newell(p)
        n /= np.linalg.norm(n)
        normals.append(n)
        offsets.append(n @ p.mean(axis=0))
    return np.array(normals), np.array(offsets)


def signed_volume(scene):
    total = 0.0
    for _, p in faces_of(scene):
        for k in range(1, len(p) - 1):
            total += np.dot(p[0], np.cross(p[k], p[k + 1])) / 6.0
    return total


@pytest.fixture(scope="module", params=[1, 2, 3], ids=["convex1", "convex2", "convex3"])
def solid(request):
    return request.param, build(f"convex{request.param}")


def test_convex_solid_is_closed_and_consistently_oriented(solid):
    assert solid[1].closed


def test_convex_solid_faces_are_planar_and_convex(solid):
    for _, p in faces_of(solid[1]):
        n = newell(p)
        n /= np.linalg.norm(n)
        assert np.ptp(p @ n) < 1e-9
        q, r = np.roll(p, -1, axis=0), np.roll(p, -2, axis=0)
        assert np.all(np.cross(q - p, r - q) @ n > 0)


def test_convex_solid_is_convex_with_outward_faces(solid):
    normals, offsets = face_planes(solid[1])
    dist = solid[1].positions @ normals.T - offsets
    assert dist.max() < 1e-9
    assert signed_volume(solid[1]) > 0


def test_convex_solid_satisfies_euler_formula(solid):
    s = solid[1]
    edges = set()
    for _, idx in ((f, s.poly_vert[s.poly_start[f]:s.poly_start[f + 1]]) for f in range(s.n_faces)):
        for a, b in zip(idx, np.roll(idx, -1)):
            edges.add((min(a, b), max(a, b)))
    assert s.n_vertices - len(edges) + s.n_faces == 2


def test_convex_solid_matches_script_membership(solid):
    level, s = solid
    rng = np.random.default_rng(7)
    pts = rng.uniform(-0.75, 0.75, size=(20000, 3))
    normals, offsets = face_planes(s)
    dist = pts @ normals.T - offsets
    near = np.abs(dist).min(axis=1) < 1e-6
    ours = np.all(dist <= 0, axis=1)
    assert np.array_equal(ours[~near], inside_by_definition(level, pts)[~near])


def test_every_face_of_convex_solid_is_a_real_facet(solid):
    """Just outside each face centroid is outside the solid, just inside is inside, by the
    script's definition: so the face count is the count of the solid's facets."""
    level, s = solid
    normals, _ = face_planes(s)
    centres = np.array([p.mean(axis=0) for _, p in faces_of(s)])
    assert not inside_by_definition(level, centres + 1e-6 * normals).any()
    assert inside_by_definition(level, centres - 1e-6 * normals).all()
    # and no two faces share a plane
    _, offsets = face_planes(s)
    planes = np.round(np.column_stack([normals, offsets]), 6)
    assert len(np.unique(planes, axis=0)) == s.n_faces


def test_convex_solid_volume_matches_sampled_volume(solid):
    level, s = solid
    g = (np.arange(60) + 0.5) / 60 - 0.5  # the unit cube contains all three solids
    pts = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    sampled = inside_by_definition(level, pts).mean()
    assert signed_volume(s) == pytest.approx(sampled, abs=0.02)


def test_jewel_volumes_decrease():
    volumes = [signed_volume(build(f"convex{k}")) for k in (1, 2, 3)]
    assert volumes[0] == pytest.approx(1.0)
    assert volumes[0] > volumes[1] > volumes[2] > 0


def test_jewel_scene_has_three_parts_side_by_side_not_touching():
    s = build("jewel")
    assert s.part_names == ("convex1", "convex2", "convex3")
    boxes = [part_extent(s, name) for name in s.part_names]
    for (_, hi), (lo, _) in zip(boxes, boxes[1:]):
        assert lo[0] > hi[0] + 0.1
    for lo, hi in boxes:
        np.testing.assert_allclose(lo[1:], -0.5, atol=1e-9)


def test_jewel_parts_have_different_colours():
    s = build("jewel")
    colours = []
    for k in range(3):
        mats = {s.face_material[f] for f in range(s.part_start[k], s.part_start[k + 1])}
        assert len(mats) == 1
        colours.append(s.materials[mats.pop()].diffuse)
    assert len(set(colours)) == 3


def test_jewel_scene_is_closed():
    assert build("jewel").closed


# ------------------------------------------------------------------ render info

def test_house_info_reports_counts_bounds_materials_and_topology(house):
    from vrender.renderer.info import format_info, scene_info

    info = scene_info(house)
    assert info["faces"] == house.n_faces and info["vertices"] == house.n_vertices
    # 4-point cells of Script 10.8.1 (front once, side twice), the back wall, 140 squares
    quads = 5 + 2 * 6 + 1 + 140
    assert info["polygons"] == {4: quads, 5: 1, 6: 2}
    assert info["bounds"]["size"] == [14.0, 10.0, 7.0]
    assert [m["name"] for m in info["materials"]] == ["gold", "white", "blue"]
    assert [m["faces"] for m in info["materials"]] == [21, 70, 70]
    assert info["closed"] is False and info["topology"]["boundary"] > 0
    text = format_info(info)
    assert "closed and consistently oriented: no" in text and "ground: 140 faces" in text


def test_jewel_info_says_closed():
    from vrender.renderer.info import format_info, scene_info

    info = scene_info(build("jewel"))
    assert info["closed"] and info["topology"] == {**info["topology"], "boundary": 0,
                                                   "non_manifold": 0, "misoriented": 0}
    assert "closed and consistently oriented: yes" in format_info(info)

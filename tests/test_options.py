"""The options object (SPEC §8): declared once, built the same way from the command line and
from Python, checked before any work; the stage list it builds; the exporter registry; the
Python API; scene caches that follow their geometry."""
import numpy as np
import pytest
import trimesh
from PIL import Image

import vrender
from vrender.cli.main import image, main
from vrender.renderer import export, pipeline
from vrender.renderer.errors import OptionError, RenderError
from vrender.renderer.options import BY_NAME, OPTIONS, RENDER, HSR, RenderOptions, Shading
from vrender.renderer.pipeline import STAGE_RUNS, render

from scenes_for_tests import cube_scene


def run(capfdbinary, *args):
    code = main([str(a) for a in args])
    out, err = capfdbinary.readouterr()
    return code, out, err.decode(errors="replace")


# ---- declared once --------------------------------------------------------------------------

def test_every_command_line_option_is_declared_once_and_maps_onto_the_options_object():
    params = [p for p in image.params if p.name not in ("scene", "help")]
    names = [p.name for p in params]
    assert sorted(names) == sorted(o.name for o in OPTIONS)
    assert len(set(names)) == len(names)
    for p in params:
        o = BY_NAME[p.name]
        assert o.flag in p.opts
        assert (o.negative in p.secondary_opts) if o.negative else not p.secondary_opts
    fields = [f for f in RenderOptions.__dataclass_fields__
              if f not in ("view_model", "explicit", "asked_transparent")]
    assert sorted(fields) == sorted(o.name for o in OPTIONS if o.scope == RENDER)


def test_declared_defaults_are_what_an_empty_options_object_holds():
    empty = RenderOptions()
    for o in OPTIONS:
        if o.scope == RENDER and o.default is not None:
            assert getattr(empty, o.name) == o.convert(o.default), o.name


def test_text_and_typed_values_give_the_same_options():
    a = RenderOptions(size="320x240", background="cmy(0,1,1)", hsr="zbuffer", vpn="1,1,1",
                      depth_bits="24", ssaa="2", shading="FLAT".lower())
    b = RenderOptions(size=(320, 240), background=(1, 0, 0), hsr=HSR.ZBUFFER, vpn=[1, 1, 1],
                      depth_bits=24, ssaa=2, shading=Shading.FLAT)
    assert a == b
    assert a.hsr is HSR.ZBUFFER and a.hsr == "zbuffer" and a.depth_bits == 24
    assert RenderOptions(hsr="bsp").hsr is HSR.BSP
    assert a.background == (1.0, 0.0, 0.0, 1.0)


def test_options_are_frozen():
    o = RenderOptions()
    with pytest.raises(AttributeError):
        o.hsr = "bsp"


@pytest.mark.parametrize("key,flag,value", [
    ("shading", "--shading", "phong-ish"),
    ("hsr", "--hsr", "raytrace"),
    ("frame", "--frame", "stretch"),
    ("format", "--format", "gif89"),
    ("size", "--size", "0x600"),
    ("fov", "--fov", "180"),
    ("depth_bits", "--depth-bits", "16"),
])
def test_render_options_refuse_a_bad_value_with_the_command_lines_message(
        capfdbinary, tmp_path, key, flag, value):
    with pytest.raises(OptionError) as caught:
        RenderOptions(**{key: value})
    code, _, err = run(capfdbinary, "house", flag, value, "-o", tmp_path / "x.png")
    assert code == 2
    assert err.strip() == f"render: usage error: {caught.value}; see 'render --help'"


def test_unknown_option_names_are_refused():
    with pytest.raises(OptionError, match="unknown option shadng"):
        vrender.options(shadng="flat")


def test_a_conflict_fails_before_any_scene_is_read_or_stage_runs(capfdbinary, tmp_path,
                                                                 monkeypatch):
    from vrender.renderer import load

    def no_loading(spec):
        raise AssertionError("the scene was read")

    monkeypatch.setattr(load, "load_scene", no_loading)
    before = sum(STAGE_RUNS.values())
    out = tmp_path / "x.jpg"
    code, _, err = run(capfdbinary, "house", "--transparent", "--stats", "-o", out)
    assert code == 2, err
    assert "JPEG cannot hold a transparent background" in err
    assert len(err.strip().splitlines()) == 1 and "stats" not in err
    assert sum(STAGE_RUNS.values()) == before
    assert not out.exists()
    with pytest.raises(OptionError, match="transparent"):
        RenderOptions(format="jpeg", transparent=True)


# ---- the stage list -------------------------------------------------------------------------

@pytest.mark.parametrize("hsr,expected", [
    ("zbuffer", "parts -> world -> view -> clip -> project -> cull -> device -> raster "
                "-> shade"),
    ("depthsort", "parts -> world -> view -> clip -> project -> cull -> depthsort -> device "
                  "-> raster -> shade"),
    ("bsp", "parts -> bsp -> view -> clip -> project -> cull -> device -> raster -> shade"),
])
def test_stats_list_the_stages_each_backend_ran(capfdbinary, tmp_path, hsr, expected):
    code, _, err = run(capfdbinary, "house", "--hsr", hsr, "--size", "60x40", "--stats",
                       "-o", tmp_path / "s.png")
    assert code == 0, err
    line = next(ln for ln in err.splitlines() if ln.strip().startswith("stages "))
    assert line.strip() == "stages " + expected
    for stage in expected.split(" -> "):
        assert any(ln.strip().startswith(stage + " ") and ln.strip().endswith(" ms")
                   for ln in err.splitlines()), stage


def test_stages_that_would_do_nothing_are_left_out():
    # one part: no hierarchical culling stage
    r = render(cube_scene(), RenderOptions(size=(40, 40)))
    assert r.stats["stages"] == ["world", "view", "clip", "project", "cull", "device",
                                 "raster", "shade"]


def test_every_stage_of_the_list_ran_once():
    before = STAGE_RUNS.copy()
    r = render(cube_scene(), RenderOptions(size=(40, 40), hsr="depthsort"))
    ran = STAGE_RUNS - before
    assert dict(ran) == {name: 1 for name in r.stats["stages"]}


# ---- the exporter registry ------------------------------------------------------------------

def test_the_registry_gives_formats_extensions_and_default_backends():
    for name in ("png", "jpeg", "webp", "tiff", "bmp"):
        e = export.get(name)
        assert e.needs is export.Need.RASTER and e.default_hsr == "zbuffer"
        for ext in e.extensions:
            assert export.for_path(f"a/b{ext.upper()}") is e
    assert export.for_path("x.xyz") is None
    assert BY_NAME["format"].choices == export.names()
    assert not export.get("jpeg").alpha and export.get("png").alpha


def test_the_command_lines_format_choices_come_from_the_registry(capfdbinary):
    code, out, _ = run(capfdbinary, "--help")
    assert "[" + "|".join(export.names()) + "]" in out.decode()


# ---- the Python API -------------------------------------------------------------------------

def test_the_api_and_the_command_give_the_same_picture(capfdbinary, tmp_path):
    box = trimesh.creation.box()
    picture = vrender.render(vrender.load(box), view="cabinet")
    assert isinstance(picture, np.ndarray) and picture.shape == (600, 800, 4)
    path = tmp_path / "box.stl"
    box.export(path)
    out = tmp_path / "box.png"
    code, _, err = run(capfdbinary, path, "--view", "cabinet", "-o", out)
    assert code == 0, err
    assert np.array_equal(np.asarray(Image.open(out).convert("RGBA")), picture)
    picture.save(tmp_path / "api.png")
    assert (tmp_path / "api.png").read_bytes() == out.read_bytes()
    data = vrender.export(path, tmp_path / "exported.png", view="cabinet")
    assert data == out.read_bytes() == (tmp_path / "exported.png").read_bytes()


def test_the_api_takes_the_command_lines_names_and_checks():
    p = vrender.render("house", view="Cabinet", size="64x48", hsr="bsp", hsr_budget=2,
                       background="hsv(240,1,1)")
    assert p.shape == (48, 64, 4) and tuple(p[0, 0, :3]) == (0, 0, 255)
    assert p.stats["stages"][1] == "bsp"
    with pytest.raises(OptionError, match="Invalid value for '--ssaa'"):
        vrender.render("house", ssaa=9)
    with pytest.raises(OptionError, match="saves as png"):
        p.save("x.wrl")


def test_a_trimesh_scene_keeps_its_nodes():
    scene = trimesh.Scene()
    scene.add_geometry(trimesh.creation.box(), node_name="a")
    scene.add_geometry(trimesh.creation.box(), node_name="b",
                       transform=trimesh.transformations.translation_matrix((3, 0, 0)))
    s = vrender.load(scene)
    assert s.part_names == ("a", "b") and s.n_faces == 24
    assert s.bounds()[1][0] == pytest.approx(3.5)
    with pytest.raises(RenderError, match="not a trimesh"):
        vrender.load(42)


# ---- scene caches ---------------------------------------------------------------------------

def test_a_transformed_scene_gets_new_bounds_normals_and_bsp_tree():
    scene = cube_scene()
    opts = RenderOptions(size=(40, 40), hsr="bsp")
    render(scene, opts)
    tree = pipeline.bsp_tree(scene, np.zeros((scene.n_vertices, 0)), (), 0)
    bounds, normals = scene.bounds().copy(), scene.unit_normals().copy()
    # a quarter turn about z and a shift: what was cached of the old geometry must not stay
    turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    moved = scene.replace(positions=scene.positions @ turn.T + (5.0, 0.0, 0.0))
    assert moved.cache == {}
    np.testing.assert_allclose(moved.bounds(), [[4, 0, 0], [5, 1, 1]], atol=1e-12)
    assert not np.allclose(moved.bounds(), bounds)
    np.testing.assert_allclose(moved.unit_normals(), normals @ turn.T, atol=1e-12)
    render(moved, opts)
    moved_tree = pipeline.bsp_tree(moved, np.zeros((moved.n_vertices, 0)), (), 0)
    assert moved_tree is not tree
    np.testing.assert_allclose(moved_tree.polys.xyzw[:, :3].min(axis=0), [4, 0, 0],
                               atol=1e-12)
    # and the original scene still has its own
    assert pipeline.bsp_tree(scene, np.zeros((scene.n_vertices, 0)), (), 0) is tree

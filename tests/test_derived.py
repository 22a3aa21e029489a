"""What is computed from a scene once and kept with it (renderer/model/derived.py), and made
ahead on a thread of its own."""
import threading

import numpy as np
import pytest

from vrender.renderer import pipeline
from vrender.renderer.model.derived import ahead, derived, known
from vrender.renderer.model.scene import coincident_vertices
from vrender.renderer.options import RenderOptions
from vrender.renderer.stages.view import STANDARD_VIEWS

from scenes_for_tests import scene_from, uv_sphere

MADE_ON: list = []


@derived
def _thread_name(scene):
    MADE_ON.append(threading.current_thread().name)
    return threading.current_thread().name


@derived
def _refused_off_the_main_thread(scene):
    if threading.current_thread() is not threading.main_thread():
        raise RuntimeError("not here")
    return "made here"


@derived
def _always_refused(scene):
    raise ValueError(f"refused on {threading.current_thread().name}")


def _small_scene():
    v, f = uv_sphere(4, 8)
    return scene_from(v, f)


def test_a_value_made_ahead_is_made_on_another_thread_once():
    scene = _small_scene()
    MADE_ON.clear()
    ahead(scene, _thread_name)
    assert known(scene, _thread_name)
    ahead(scene, _thread_name)  # on its way already: not started again
    assert _thread_name(scene) == "vrender-ahead"
    assert _thread_name(scene) == "vrender-ahead"
    assert MADE_ON == ["vrender-ahead"]


def test_a_value_kept_already_is_not_made_ahead_again():
    scene = _small_scene()
    MADE_ON.clear()
    assert _thread_name(scene) == threading.current_thread().name
    ahead(scene, _thread_name)
    assert _thread_name(scene) == threading.current_thread().name
    assert len(MADE_ON) == 1


def test_what_fails_ahead_is_made_again_where_it_is_read():
    scene = _small_scene()
    ahead(scene, _refused_off_the_main_thread)
    assert _refused_off_the_main_thread(scene) == "made here"


def test_an_error_ahead_is_raised_on_the_thread_that_reads_it():
    scene = _small_scene()
    ahead(scene, _always_refused)
    with pytest.raises(ValueError, match="refused on MainThread"):
        _always_refused(scene)
    with pytest.raises(ValueError, match="refused on MainThread"):
        _always_refused(scene)  # nothing wrong was kept


def _split_sphere():
    """A closed sphere whose faces each have vertices of their own (as glTF exporters
    write them): closed only once the vertices at one place are merged."""
    v, f = uv_sphere(100, 100)
    corners = np.concatenate([list(face) for face in f])
    ends = np.cumsum([len(face) for face in f])
    faces = [range(e - len(face), e) for e, face in zip(ends, f)]
    return v[corners], faces


def test_a_large_outlined_picture_hashes_its_vertices_ahead_to_the_same_bytes(monkeypatch):
    """A raster picture with outlines of a scene of many points starts the coincident-vertex
    hash on its own thread while closedness is decided; the test of split vertices waits for
    it instead of hashing again, and the picture is the same bytes as with the hash made in
    place."""
    from vrender.renderer.kernels import geometry

    v, f = _split_sphere()
    opts = RenderOptions(view=STANDARD_VIEWS["isometric"], size=(320, 240))
    started, hashed = [], []
    real_ahead, real_hash = pipeline.ahead, geometry.coincident_ids
    monkeypatch.setattr(pipeline, "ahead", lambda *a: (started.append(a[1]), real_ahead(*a)))
    monkeypatch.setattr(geometry, "coincident_ids",
                        lambda *a: (hashed.append(1), real_hash(*a))[1])
    monkeypatch.setattr(pipeline, "AHEAD_POINTS", 1 << 40)
    in_place = pipeline.render(scene_from(v, f), opts)
    assert started == [] and len(hashed) == 1
    monkeypatch.setattr(pipeline, "AHEAD_POINTS", 1000)
    scene = scene_from(v, f)
    made_ahead = pipeline.render(scene, opts)
    assert started == [coincident_vertices] and len(hashed) == 2
    assert scene.closed and made_ahead.stats == in_place.stats | {
        "seconds": made_ahead.stats["seconds"]}
    assert np.array_equal(made_ahead.rgba, in_place.rgba)
    ids, n = coincident_vertices(scene)
    assert n < len(v)


def test_no_picture_without_outlines_hashes_ahead(monkeypatch):
    v, f = uv_sphere(40, 40)
    started = []
    monkeypatch.setattr(pipeline, "ahead", lambda *a: started.append(a[1]))
    monkeypatch.setattr(pipeline, "AHEAD_POINTS", 10)
    for opts in (RenderOptions(size=(64, 48), edges=False),
                 RenderOptions(size=(64, 48), line_color=(0.0, 0.0, 0.0, 0.0)),
                 RenderOptions(size=(64, 48), shading="gouraud")):
        pipeline.render(scene_from(v, f), opts)
    assert started == []

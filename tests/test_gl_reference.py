"""An independent reference for the lighting: Mesa's fixed-function OpenGL pipeline
(../shared/clients/gl_reference.py, PyOpenGL over OSMesa) renders the same sphere under the
same lights with Gouraud shading, and ours must agree.

The GL model differs from VRML's in ways the scene description compensates for (the script's
docstring lists them): a light's ambient colour is passed as ambientIntensity x color and the
material's as ambientIntensity x diffuseColor; GL's global ambient is 0; the attenuation's
constant term is 1, so GL's 1/(a0 + a1 d + a2 d^2) equals VRML's 1/max(that, 1); specular
uses the half vector with a local viewer (the VRML form, exponent 128 x shininess). GL lights
each vertex in eye space and we in world space: the same angles.

Tolerance: over the pixels both pictures cover, one pixel in from either silhouette, the mean
difference is at most 1 level of 255 and 99.5 % of the pixels are within 3 levels (the two
rasterisers round and interpolate differently by a level or two).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from vrender.renderer.pipeline import RenderOptions, render
from vrender.renderer.model.scene import Light, Material, make_scene
from vrender.renderer.stages.view import look_at

from scenes_for_tests import uv_sphere

pytestmark = pytest.mark.client
SCRIPT = Path(__file__).resolve().parents[2] / "shared" / "clients" / "gl_reference.py"
SIZE = 200
EYE, TARGET, UP, FOV = (3.0, -2.0, 2.5), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 32.0
MATERIAL = Material(diffuse=(0.8, 0.5, 0.3), ambient_intensity=0.25, specular=(0.6, 0.6, 0.6),
                    shininess=0.15)
CASES = {
    "directional": [Light(kind="directional", direction=(-1.0, 0.5, -0.8), intensity=0.9,
                          ambient_intensity=0.3, color=(1.0, 0.95, 0.9))],
    "point": [Light(kind="point", location=(2.0, -3.0, 2.0), attenuation=(1.0, 0.05, 0.02),
                    color=(0.9, 0.9, 1.0), ambient_intensity=0.2),
              Light(kind="directional", direction=(1.0, 1.0, 0.2), intensity=0.4,
                    color=(1.0, 0.6, 0.6))],
}


def sphere():
    v, f = uv_sphere(32, 64)
    tris = []
    for face in f:
        tris += [(face[0], face[k], face[k + 1]) for k in range(1, len(face) - 1)]
    return v, np.asarray(tris)


def gl_scene(v, tris, lights) -> dict:
    m = MATERIAL
    out = {"mesh": {"vertices": v.tolist(), "faces": tris.tolist(),
                    "normals": (v / np.linalg.norm(v, axis=1, keepdims=True)).tolist()},
           "size": [SIZE, SIZE], "background": [1, 1, 1],
           "camera": {"eye": list(EYE), "target": list(TARGET), "up": list(UP), "fov": FOV},
           "near": 0.5, "far": 20.0, "shading": "smooth", "local_viewer": True,
           "material": {"diffuse": list(m.diffuse),
                        "ambient": [m.ambient_intensity * c for c in m.diffuse],
                        "specular": list(m.specular), "emission": list(m.emissive),
                        "shininess": 128 * m.shininess},
           "lights": []}
    for light in lights:
        c = np.asarray(light.color) * light.intensity
        entry = {"type": light.kind, "color": c.tolist(),
                 "ambient": (np.asarray(light.color) * light.ambient_intensity).tolist()}
        if light.kind == "directional":
            entry["direction"] = list(light.direction)
        else:
            entry["location"] = list(light.location)
            entry["attenuation"] = list(light.attenuation)
        out["lights"].append(entry)
    return out


@pytest.fixture(scope="module")
def references(tmp_path_factory):
    """Both GL pictures, rendered by one process each."""
    if not SCRIPT.exists():
        pytest.fail(f"the GL reference script is missing: {SCRIPT}")
    v, tris = sphere()
    folder = tmp_path_factory.mktemp("gl")
    out = {}
    env = {**os.environ, "PYOPENGL_PLATFORM": "osmesa"}
    for name, lights in CASES.items():
        spec = folder / f"{name}.json"
        spec.write_text(json.dumps(gl_scene(v, tris, lights)))
        png = folder / f"{name}.png"
        p = subprocess.run([sys.executable, str(SCRIPT), str(spec), str(png)],
                           capture_output=True, text=True, env=env, timeout=120)
        assert p.returncode == 0, p.stderr[-2000:]
        out[name] = np.asarray(Image.open(png).convert("RGB")).astype(int)
    return out


def ours(lights) -> np.ndarray:
    v, tris = sphere()
    start = np.arange(0, 3 * len(tris) + 1, 3)
    scene = make_scene("sphere", v, start, tris.reshape(-1), None, (MATERIAL,),
                       vertex_normals=v / np.linalg.norm(v, axis=1, keepdims=True),
                       lights=tuple(lights), closed=True)
    view = look_at(EYE, TARGET, UP, FOV)
    return render(scene, RenderOptions(view=view, frame="window", size=(SIZE, SIZE),
                                       shading="gouraud")).rgba[..., :3].astype(int)


def interior(rgb):
    covered = (rgb < 250).any(axis=2)
    inner = covered.copy()
    for axis in (0, 1):
        for shift in (1, -1):
            inner &= np.roll(covered, shift, axis)
    return inner


@pytest.mark.parametrize("name", list(CASES))
def test_gouraud_lighting_agrees_with_mesa_fixed_function_gl(references, name):
    gl = references[name]
    me = ours(CASES[name])
    both = interior(gl) & interior(me)
    assert both.sum() > 0.3 * (interior(gl).sum())
    delta = np.abs(gl - me).max(axis=2)[both]
    assert delta.mean() <= 1.0, delta.mean()
    assert (delta <= 3).mean() >= 0.995, np.percentile(delta, [50, 99, 99.9, 100])
    # the silhouettes agree too: the same camera
    cover_gl, cover_me = (gl < 250).any(axis=2), (me < 250).any(axis=2)
    assert (cover_gl ^ cover_me).sum() / cover_gl.sum() < 0.02

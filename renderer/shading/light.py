"""The lights of a render (§10.7.1): the scene's own, those of the command line and of a light
file, and the headlight; and the table the illumination kernels read.

Lights follow VRML97's nodes (``scene.Light``): DirectionalLight, PointLight and SpotLight
with on, intensity, ambientIntensity, color, location, direction, radius, attenuation,
beamWidth and cutOffAngle, in world coordinates. On the command line a light is its kind and
``field=value`` words, with VRML's field names or their snake_case twins:

    point location=10,15,20 color=red attenuation=1,0.05,0
    spot location=20,20,20 direction=0,0,-1 color=hsv(240,1,1) beamWidth=11.25deg cutOffAngle=45deg
    directional direction=-1,-1,-1 intensity=0.6

Colours take every form the options do (a name, #rrggbb, r,g,b, cmy(c,m,y), hsv(h,s,v)),
angles are radians or degrees with a ``deg`` suffix. A light file holds ``[[light]]`` tables
(TOML) or a ``{"lights": [...]}`` list (JSON) of the same fields, ``kind`` among them.

The headlight is a directional light that moves with the viewer (VRML's NavigationInfo
headlight), used when a render has no other light. It does not shine exactly along the line
of sight as VRML's does: it comes from ``HEADLIGHT_ELEVATION`` above and ``HEADLIGHT_AZIMUTH``
to the left of the viewer, because a light along the line of sight lights every face that
makes the same angle with it alike, and in an isometric view the three visible faces of a box
(the walls and the ground of the house) all do. Its intensity is ``HEADLIGHT_INTENSITY`` with
an ambientIntensity of 1, so that a face turned to it shows its diffuse colour exactly
(0.8 + the default material ambientIntensity 0.2) and a face turned away a fifth of it.

This module does not import numba: the command line's option parsers use it.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import RenderError
from ..model.scene import Light

HEADLIGHT_ELEVATION = math.radians(20.0)
HEADLIGHT_AZIMUTH = math.radians(15.0)
HEADLIGHT_INTENSITY = 0.8

KINDS = {"directional": "directional", "dir": "directional",
         "directionallight": "directional", "point": "point", "pointlight": "point",
         "spot": "spot", "spotlight": "spot"}

#: field name (lower case, VRML or snake_case) -> Light attribute
FIELDS = {"on": "on", "intensity": "intensity", "ambientintensity": "ambient_intensity",
          "ambient_intensity": "ambient_intensity", "color": "color", "colour": "color",
          "location": "location", "direction": "direction", "radius": "radius",
          "attenuation": "attenuation", "beamwidth": "beam_width", "beam_width": "beam_width",
          "cutoffangle": "cut_off_angle", "cut_off_angle": "cut_off_angle"}

#: the fields each kind of node has (VRML97)
KIND_FIELDS = {
    "directional": {"on", "intensity", "ambient_intensity", "color", "direction"},
    "point": {"on", "intensity", "ambient_intensity", "color", "location", "radius",
              "attenuation"},
    "spot": {"on", "intensity", "ambient_intensity", "color", "location", "radius",
             "attenuation", "direction", "beam_width", "cut_off_angle"},
}

#: light kinds as the kernels number them
DIRECTIONAL, POINT, SPOT = 0, 1, 2
KIND_CODES = {"directional": DIRECTIONAL, "point": POINT, "spot": SPOT}

#: columns of the light table (``light_table``)
COLUMNS = ("kind", "r", "g", "b", "ar", "ag", "ab", "lx", "ly", "lz", "dx", "dy", "dz",
           "radius", "a0", "a1", "a2", "beam", "cutoff")


@dataclass(frozen=True)
class LightFile:
    """A light file, read and checked when the options were made."""

    path: str
    lights: tuple

    def __str__(self) -> str:
        return self.path


_WORD = re.compile(r"[^\s=]+=(?:\([^)]*\)|[^\s]*)|\S+")


def parse_light(value) -> Light:
    """A Light from its command-line text ('point location=1,2,3 color=red') or a Light.

    Raises ValueError with the problem in the user's words.
    """
    if isinstance(value, Light):
        return light_from_fields(value.kind, {}, base=value)
    if isinstance(value, dict):
        fields = dict(value)
        kind = fields.pop("kind", None)
        if kind is None:
            raise ValueError("a light needs a kind (directional, point or spot)")
        return light_from_fields(kind, fields)
    if not isinstance(value, str) or not value.strip():
        raise ValueError(f"{value!r} is not a light (e.g. 'point location=10,15,20')")
    words = _WORD.findall(value.strip())
    kind, fields = words[0], {}
    for word in words[1:]:
        if "=" not in word:
            raise ValueError(f"'{word}' in '{value}' is not field=value")
        key, text = word.split("=", 1)
        fields[key] = text
    return light_from_fields(kind, fields)


def light_from_fields(kind, fields: dict, base: Light | None = None) -> Light:
    """A checked Light of ``kind`` with the given fields (text or values) over the VRML
    defaults (or over ``base``)."""
    k = KINDS.get(str(kind).lower())
    if k is None:
        raise ValueError(f"'{kind}' is not a light kind (directional, point or spot)")
    out = {} if base is None else {f: getattr(base, f) for f in KIND_FIELDS[k]}
    for key, raw in fields.items():
        name = FIELDS.get(str(key).lower())
        if name is None or name not in KIND_FIELDS[k]:
            allowed = ", ".join(sorted(_vrml_name(f) for f in KIND_FIELDS[k]))
            raise ValueError(f"a {k} light has no field '{key}' (its fields: {allowed})")
        out[name] = _field_value(name, raw)
    light = Light(kind=k, **out)
    _check(light)
    return light


def _vrml_name(attr: str) -> str:
    return {"ambient_intensity": "ambientIntensity", "beam_width": "beamWidth",
            "cut_off_angle": "cutOffAngle"}.get(attr, attr)


def _field_value(name: str, raw):
    from ..parse import colour, flag, number, vector

    label = _vrml_name(name)
    try:
        if name == "on":
            return flag(raw)
        if name == "color":
            return colour(raw)[:3]
        if name in ("location", "direction", "attenuation"):
            return vector(3)(raw)
        if name in ("beam_width", "cut_off_angle"):
            return _angle(raw)
        return float(number()(raw))
    except ValueError as e:
        raise ValueError(f"{label}: {e}") from None


def _angle(raw) -> float:
    """Radians, or degrees with a 'deg' suffix."""
    if isinstance(raw, str):
        text = raw.strip().lower()
        for suffix in ("deg", "°"):
            if text.endswith(suffix):
                return math.radians(float(text[:-len(suffix)]))
        return float(text)
    if isinstance(raw, bool) or not isinstance(raw, (int, float)):
        raise ValueError(f"{raw!r} is not an angle")
    return float(raw)


def _check(light: Light) -> None:
    """VRML97's ranges for the light's fields."""
    def within(label, x, lo, hi, lo_open=False):
        if not math.isfinite(x) or x < lo or x > hi or (lo_open and x == lo):
            raise ValueError(f"{label} = {x:g} is outside {'(' if lo_open else '['}{lo:g}, "
                             f"{hi:g}]")

    within("intensity", light.intensity, 0.0, 1.0)
    within("ambientIntensity", light.ambient_intensity, 0.0, 1.0)
    for c in light.color:
        within("color", c, 0.0, 1.0)
    if light.kind != "directional":
        within("radius", light.radius, 0.0, math.inf)
        if min(light.attenuation) < 0:
            raise ValueError(f"attenuation {light.attenuation} has a negative coefficient")
    if light.kind != "point" and not np.linalg.norm(light.direction) > 0:
        raise ValueError("direction must not be the zero vector")
    if light.kind == "spot":
        within("beamWidth", light.beam_width, 0.0, math.pi / 2, lo_open=True)
        within("cutOffAngle", light.cut_off_angle, 0.0, math.pi / 2, lo_open=True)


def read_light_file(path) -> LightFile:
    """Read and check a TOML or JSON light file; RenderError naming the file otherwise."""
    from ..parse import read_table

    p = Path(path)
    data = read_table(p, "light file")
    items = data.get("light", data.get("lights")) if isinstance(data, dict) else data
    if isinstance(items, dict):
        items = [items]
    if not isinstance(items, list) or not items:
        raise RenderError(f"{p}: a light file holds [[light]] tables (TOML) or a \"lights\" "
                          "list (JSON)")
    lights = []
    for i, item in enumerate(items, 1):
        if not isinstance(item, dict):
            raise RenderError(f"{p}: light {i} is not a table of fields")
        try:
            lights.append(parse_light(item))
        except ValueError as e:
            raise RenderError(f"{p}: light {i}: {e}") from None
    return LightFile(str(p), tuple(lights))


def headlight(view_model) -> Light:
    """The headlight of a view (see the module's docstring), in world coordinates."""
    towards_eye = -np.asarray(view_model.dop_world(), float)
    up = np.asarray(view_model.uvn()[1], float)
    up = up - (up @ towards_eye) * towards_eye
    if not np.linalg.norm(up) > 1e-12:  # the line of sight along the up vector
        up = np.asarray(view_model.uvn()[0], float)
        up = up - (up @ towards_eye) * towards_eye
    up /= np.linalg.norm(up)
    right = np.cross(up, towards_eye)
    ce, se = math.cos(HEADLIGHT_ELEVATION), math.sin(HEADLIGHT_ELEVATION)
    ca, sa = math.cos(HEADLIGHT_AZIMUTH), math.sin(HEADLIGHT_AZIMUTH)
    to_light = ce * (ca * towards_eye - sa * right) + se * up
    return Light(kind="directional", intensity=HEADLIGHT_INTENSITY, ambient_intensity=1.0,
                 direction=tuple(float(x) for x in -to_light))


def render_lights(scene_lights, options) -> tuple:
    """The lights of one render: the scene's, the options' (--light, --light-file) and the
    headlight where it is asked for, or where there is no other light and it is not refused."""
    lights = list(scene_lights) + list(options.lights or ())
    if options.light_file is not None:
        lights += list(options.light_file.lights)
    want = options.headlight if options.headlight is not None else not lights
    if want:
        lights.append(headlight(options.view_model))
    return tuple(lights)


def light_table(lights) -> np.ndarray:
    """(L, 19) float64 of the lights that are on, columns ``COLUMNS``: kind, colour x
    intensity, colour x ambientIntensity, location, unit direction, radius, attenuation (all
    zero taken as 1 0 0), beamWidth and cutOffAngle (beamWidth beyond cutOffAngle taken as
    cutOffAngle, VRML97)."""
    rows = []
    for light in lights:
        if not light.on:
            continue
        c = np.asarray(light.color, float)
        d = np.asarray(light.direction, float)
        n = np.linalg.norm(d)
        d = d / n if n > 0 else np.array([0.0, 0.0, -1.0])
        att = np.asarray(light.attenuation, float)
        if not att.any():
            att = np.array([1.0, 0.0, 0.0])
        cutoff = float(light.cut_off_angle)
        rows.append([KIND_CODES[light.kind], *(c * light.intensity),
                     *(c * light.ambient_intensity), *light.location, *d, light.radius,
                     *att, min(float(light.beam_width), cutoff), cutoff])
    return np.asarray(rows, np.float64).reshape(-1, len(COLUMNS))

"""Built-in scenes, by name (matched case-insensitively).

``BUILTIN`` maps each lower-case name to a function of no arguments returning a Scene. The
scenes are made on demand, from plain Python and numpy: building one never imports trimesh.
"""
from __future__ import annotations

from functools import partial


def _house():
    from .house import house

    return house()


def _convex(level):
    from .jewel import convex

    return convex(level)


def _jewel():
    from .jewel import jewel_scene

    return jewel_scene()


def _scene(module, function, *args):
    import importlib

    return getattr(importlib.import_module(f"{__name__}.{module}"), function)(*args)


BUILTIN: dict = {
    "house": _house,
    "jewel": _jewel,
    "convex1": partial(_convex, 1),
    "convex2": partial(_convex, 2),
    "convex3": partial(_convex, 3),
    "rgbcube": partial(_scene, "colours", "rgb_cube"),
    "cmycube": partial(_scene, "colours", "cmy_cube"),
    "hsvprism": partial(_scene, "colours", "hsv_prism"),
    "spheres": partial(_scene, "smooth", "spheres"),
    "torus": partial(_scene, "smooth", "torus"),
    "lights": partial(_scene, "lighting", "lit_cube", "point"),
    "lights-directional": partial(_scene, "lighting", "lit_cube", "directional"),
    "lights-spot": partial(_scene, "lighting", "lit_cube", "spot"),
    "spots": partial(_scene, "lighting", "spots"),
    "textured": partial(_scene, "textured", "textured"),
    "texturedhouse": partial(_scene, "textured", "textured_house"),
}


def builtin_names() -> list[str]:
    """Names of the built-in scenes, sorted."""
    return sorted(BUILTIN)


def build(name: str):
    """The built-in scene called ``name`` (any case); KeyError when there is none."""
    try:
        factory = BUILTIN[name.lower()]
    except KeyError:
        raise KeyError(f"no built-in scene {name!r} (built-ins: {', '.join(builtin_names())})") \
            from None
    return factory()

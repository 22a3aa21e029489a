"""Options that the others make do nothing (SPEC §3 and §8: never silently ignored).

Each rule names an option (the *target*), says when the options given with it leave it
without effect, and why, in the line the command prints. ``check`` raises
``InertOption`` for the first rule that holds; ``RenderOptions`` calls it when it is made,
after the view model is resolved, so a command, a view file, a manifest and the Python API
refuse the same combinations before a scene is read. A batch manifest whose product axes
make an option do nothing in some of its jobs only (``seed`` with ``hsr = ["zbuffer",
"bsp"]``) leaves it out of those jobs instead (``jobs.py``).

Combinations that depend on the scene (``--texture`` on a glTF file, or on a file whose
materials all name a texture) are refused where the scene is known
(``operations.textured``). The pairs the tests go through, option by option, are in
``tests/test_options_inert.py``.

This module imports neither numba nor the pipeline.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from .errors import InertOption
from .enums import Need
from .export import spoken


@dataclass(frozen=True)
class Rule:
    """``target`` does nothing when ``holds(o)``; ``why(o)`` says so in one line."""

    target: str
    holds: Callable
    why: Callable


def _raster(o) -> bool:
    """A picture of pixels (PNG, JPEG, ...)."""
    return o.exporter.needs is Need.RASTER


def _vector(o) -> bool:
    """A vector picture (SVG, PDF, SWF)."""
    return o.exporter.needs in (Need.FRAGMENTS, Need.ORDERED)


def _world(o) -> bool:
    """A 3D file holding the scene itself (VRML, X3D)."""
    return o.exporter.needs is Need.WORLD


def _backend(o) -> str:
    return o.backend.value if o.backend is not None else "none"


def _framing(o) -> str:
    return o.framing.value


def _shading(o) -> str:
    return o.shading.value


def _clips(o, plane: str) -> bool:
    return o.clip.value in (plane, "both")


def _camera_keys_of_view_file(o) -> set:
    if not o.view_file:
        return set()
    return set(o.view_file_values()) & {"fov", "fov_axis"}


def _fov_given(o, name: str) -> bool:
    return o.given(name) or name in _camera_keys_of_view_file(o)


def _plane_unused(o, plane: str) -> str:
    if _world(o):
        return (f"--{plane} cannot be expressed in {_a(o)} file (its viewpoints have no "
                "front and back planes)")
    return (f"--{plane} places the {plane} clipping plane, which clips only with --clip "
            f"{plane} or both: add that, or drop --{plane}")


def _lines_given(o) -> list:
    return [n for n in ("line_color", "line_width") if o.given(n)]


RULES: tuple[Rule, ...] = (
    # the picture
    Rule("background",
         lambda o: o.given("transparent") and o.asked_transparent and o.given("background"),
         lambda o: "--transparent makes the background transparent, so --background would "
                   "do nothing: give one of them (--background also takes 'transparent' or "
                   "a colour with alpha)"),
    Rule("margin", lambda o: o.given("margin") and _framing(o) == "window",
         lambda o: "--margin surrounds a fitted picture; with the view model's window mapped "
                   "literally (" + ("a camera frames by its field of view" if o.is_camera
                                    and not o.given("frame") else "--frame window")
                   + ") it does nothing: drop --margin, or give --frame fit"),
    # hidden surfaces
    Rule("hsr_budget",
         lambda o: o.given("hsr_budget") and _raster(o) and _backend(o) == "zbuffer",
         lambda o: "--hsr-budget scales the work limits of depthsort and bsp; the z-buffer "
                   "has none, so it would do nothing: drop it, or give --hsr depthsort or bsp"),
    Rule("seed", lambda o: o.given("seed") and not _world(o) and _backend(o) != "bsp",
         lambda o: f"--seed chooses the BSP tree's root; with --hsr {_backend(o)} there is "
                   "no tree, so it would do nothing: drop it, or give --hsr bsp"),
    Rule("depth_bits",
         lambda o: o.given("depth_bits") and _raster(o) and _backend(o) != "zbuffer",
         lambda o: f"--depth-bits sets the z-buffer's depth; --hsr {_backend(o)} paints in "
                   "order without one, so it would do nothing: drop it, or give --hsr "
                   "zbuffer"),
    # the view model
    Rule("fov", lambda o: o.is_camera and _framing(o) == "fit" and _fov_given(o, "fov"),
         lambda o: "fov sets the camera's window, which a fitted picture does not use "
                   "(--frame fit; an orbit's frames hold the scene's bounding sphere unless "
                   "--frame window is given): drop the field of view, or give --frame "
                   "window"),
    Rule("fov_axis",
         lambda o: o.is_camera and _framing(o) == "fit" and _fov_given(o, "fov_axis"),
         lambda o: "fov-axis says what the camera's field of view spans, which a fitted "
                   "picture does not use (--frame fit; an orbit's frames hold the scene's "
                   "bounding sphere unless --frame window is given): drop it, or give "
                   "--frame window"),
    Rule("window",
         lambda o: o.given("window") and o.view_model.is_perspective
         and _framing(o) == "fit",
         lambda o: "--window of a perspective only chooses the part of the view plane that "
                   "is shown, and a fitted picture shows the whole scene, so it would do "
                   "nothing: give --frame window to map it literally, or drop it"),
    Rule("vrp",
         lambda o: o.given("vrp") and not o.view_model.is_perspective
         and _framing(o) == "fit" and o.clip.value == "none",
         lambda o: "--vrp of a parallel projection only moves the picture, which fitting "
                   "centres again, so it would do nothing: give --frame window (the window "
                   "is about vrp) or --clip, or drop it"),
    Rule("front", lambda o: o.given("front") and not _clips(o, "front"),
         lambda o: _plane_unused(o, "front")),
    Rule("back", lambda o: o.given("back") and not _clips(o, "back"),
         lambda o: _plane_unused(o, "back")),
    # outlines and shading
    Rule("line_color", lambda o: "line_color" in _lines_given(o) and o.edges is False,
         lambda o: "--no-edges draws no outlines, so --line-color would do nothing"
                   + (" (in a vector file a line option draws them)" if _vector(o) else "")
                   + ": give one of them"),
    Rule("line_width", lambda o: "line_width" in _lines_given(o) and o.edges is False,
         lambda o: "--no-edges draws no outlines, so --line-width would do nothing"
                   + (" (in a vector file a line option draws them)" if _vector(o) else "")
                   + ": give one of them"),
    Rule("line_color",
         lambda o: "line_color" in _lines_given(o) and o.edges is None and _raster(o)
         and _shading(o) in ("gouraud", "phong"),
         lambda o: f"outlines are off by default with {_shading(o)} shading, so --line-color "
                   "would do nothing: add --edges, or drop it"),
    Rule("line_width",
         lambda o: "line_width" in _lines_given(o) and o.edges is None and _raster(o)
         and _shading(o) in ("gouraud", "phong"),
         lambda o: f"outlines are off by default with {_shading(o)} shading, so --line-width "
                   "would do nothing: add --edges, or drop it"),
    Rule("hidden_line_color",
         lambda o: o.given("hidden_line_color") and o.hidden_lines == "none",
         lambda o: "--hidden-line-color colours the hidden lines, which are drawn only with "
                   "--hidden-lines dashed or solid: add that, or drop it"),
    Rule("lines_only",
         lambda o: o.lines_only and o.edges is False and o.hidden_lines == "none",
         lambda o: "--lines-only with --no-edges and no --hidden-lines would draw nothing: "
                   "drop --no-edges, or add --hidden-lines"),
    Rule("vector_textures", lambda o: o.vector_textures is not None and (
        o.lines_only or o.fill is not None),
         lambda o: ("--lines-only draws no fills" if o.lines_only else
                    "--fill gives every polygon one colour")
         + ", so --vector-textures would do nothing: drop one of them"),
    Rule("vector_textures",
         lambda o: o.vector_textures == "image" and str(o.vector) == "painter",
         lambda o: "--vector painter draws a textured face in its texture's mean colour "
                   "(images are drawn over the visible fragments): drop --vector-textures "
                   "image, or --vector painter"),
    Rule("fill", lambda o: o.lines_only and o.fill is not None,
         lambda o: "--lines-only draws no fills, so --fill would do nothing: give one of "
                   "them"),
    Rule("crease",
         lambda o: o.given("crease") and _shading(o) == "flat" and o.edges is False,
         lambda o: "--crease makes smooth normals and the creases --edges draws; flat "
                   "shading without edges uses neither, so it would do nothing"),
    Rule("edges", lambda o: o.edges is False and _world(o),
         lambda o: f"{_a(o)[0].upper() + _a(o)[1:]} file has no edge lines unless --edges asks for "
                   "them, so --no-edges would do nothing"),
    Rule("line_color", lambda o: o.given("line_color") and o.edges is None and _world(o),
         lambda o: f"{_a(o)[0].upper() + _a(o)[1:]} file has no edge lines unless --edges asks for "
                   "them, so --line-color would do nothing: add --edges, or drop it"),
    Rule("specular", lambda o: o.given("specular") and _world(o),
         lambda o: f"--specular cannot apply to {_a(o)} file: a 3D browser lights it with "
                   "VRML's own specular term"),
    Rule("vrml_ortho", lambda o: o.vrml_ortho and o.view_model.is_perspective,
         lambda o: f"--vrml-ortho adds the OrthoViewpoint of a parallel view; view "
                   f"{o.view_model.name} is a perspective, so it would do nothing"),
    # one fill colour for every polygon of a vector output (Script 10.8.7's FILLCOLOR)
    *(Rule(name, (lambda n: lambda o: o.fill is not None and _set(o, n))(name),
           (lambda n: lambda o: f"--fill gives every polygon one colour, so {o.flag_text(n)} "
                                "(which shapes the shaded colours) would do nothing: give "
                                "one of them")(name))
      for name in ("shading", "lights", "light_file", "headlight", "specular", "texture")),
)


def _set(o, name: str) -> bool:
    """Whether option ``name`` was given a value that does something by itself."""
    value = getattr(o, name, None)
    if name == "lights":
        return bool(value)
    if name == "headlight":
        return value is not None
    return o.given(name) and value is not None


def _a(o) -> str:
    return spoken(o.exporter.name)


def inert(o) -> list:
    """The rules that hold for the options ``o``: the options given that do nothing."""
    return [r for r in RULES if r.holds(o)]


def check(o) -> None:
    """Raise InertOption (a usage error) for the first option the others make do nothing."""
    for rule in RULES:
        if rule.holds(o):
            raise InertOption(rule.target, rule.why(o))

"""The options of a render, declared once.

Every option a render takes is one :class:`Option` in ``OPTIONS``: its name (the keyword of
:class:`RenderOptions`, the key in a manifest or a view file), its command-line flag, its
parser, default and help. The command line (``cli/main.py``), view files, batch manifests and
the Python API (``vrender.render(scene, **options)``) all build a :class:`RenderOptions` from
these declarations, so a value is checked the same way and refused with the same one-line
message wherever it comes from, and a new option is added here and nowhere else.

:class:`RenderOptions` is frozen and typed: enumerations instead of free strings, tuples of
floats for vectors and colours. It is validated once, when it is made (conflicts included),
before any scene is read or any kernel runs.

This module imports neither numba nor the pipeline: ``render --help`` reads it.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from enum import Enum
from typing import Any, Callable

from . import export
from .enums import (ClipPlanes, FovAxis, Frame, HSR, Projection, Shading,  # noqa: F401
                    Specular, Vector)
from .errors import InertOption, OptionError, RenderError
from .parse import (COLOUR_NAMES, choice, colour, enum_choice, flag, folder,  # noqa: F401
                    number, number_list, path, size, text, vector)
from .runtime.memory import check_size
from .stages.view import CAMERA_KIND, STANDARD_VIEWS, ViewModel

def light_spec(value):
    """One light: 'KIND field=value ...' (VRML field names) or a scene.Light."""
    from .shading.light import parse_light

    return parse_light(value)


light_spec.metavar = "LIGHT"


def light_file(value):
    """A TOML or JSON light file, read and checked now (a LightFile)."""
    from .shading.light import read_light_file

    return read_light_file(path(value))


light_file.metavar = "FILE"


def texture_file(value):
    """An image file, read and decoded now (a ``load.texture_file.TextureFile``)."""
    from .load.texture_file import TextureFile, read_texture_file

    if isinstance(value, TextureFile):
        return value
    return read_texture_file(path(value))


texture_file.metavar = "FILE"
#: a manifest's relative value of this option is relative to the manifest
texture_file.takes_path = True


def view_name(value):
    """A standard view model by name (any case), or a ViewModel object (Python API); several
    names separated by commas ('isometric,cabinet', or a list) are the views of the frames of
    one movie, as a tuple (``RenderOptions.frames``)."""
    if isinstance(value, ViewModel):
        return value
    if isinstance(value, str) and "," in value:
        value = [v.strip() for v in value.split(",")]
    if isinstance(value, (list, tuple)):
        views = tuple(view_name(v) for v in value)
        if len(views) == 1:
            return views[0]
        if not views or any(isinstance(v, tuple) for v in views):
            raise ValueError(f"{value!r} is not a list of view names")
        return views
    return _VIEW_CHOICE(value)


_VIEW_CHOICE = choice(tuple(STANDARD_VIEWS), case_sensitive=False)
view_name.choices = _VIEW_CHOICE.choices
view_name.metavar = _VIEW_CHOICE.metavar


def format_name(value):
    """A format of the exporter registry, as it is when the value is read."""
    return choice(export.names())(value.lower() if isinstance(value, str) else value)


_FORMAT_CHOICE = choice(export.names())
format_name.choices = _FORMAT_CHOICE.choices
format_name.metavar = _FORMAT_CHOICE.metavar


# ---- parsers of the scene operations (§10.8, renderer/model/operations.py) ----------------------

UP_AXES = ("auto", "+x", "-x", "+y", "-y", "+z", "-z")


def up_axis(value) -> str:
    """auto, or a signed axis: '+y', '-z' ('y' is '+y'), any case."""
    text = str(value).strip().lower() if isinstance(value, str) else None
    if text in ("x", "y", "z"):
        text = "+" + text
    if text not in UP_AXES:
        raise ValueError(f"'{value}' is not one of {', '.join(UP_AXES)}")
    return text


up_axis.choices = UP_AXES
up_axis.metavar = "[" + "|".join(UP_AXES) + "]"


def explode_factors(value) -> tuple:
    """Script 10.8.6's scaling coefficients sx,sy,sz, each >= 1 (one number for all three)."""
    single = isinstance(value, (int, float)) and not isinstance(value, bool)
    try:
        numbers = [float(value)] if single else number_list(value)
    except ValueError:
        raise ValueError(f"'{value}' is not sx,sy,sz (numbers separated by commas)") from None
    if len(numbers) == 1:
        numbers = numbers * 3
    if len(numbers) != 3:
        raise ValueError(f"'{_shown(value)}' has {len(numbers)} numbers, expected sx,sy,sz "
                         "or one factor for all three")
    if not all(math.isfinite(x) for x in numbers):
        raise ValueError(f"'{_shown(value)}': factors must be finite")
    if min(numbers) < 1.0:
        raise ValueError(f"'{_shown(value)}': each factor must be at least 1 (1 leaves the "
                         "parts where they are along that axis)")
    return tuple(numbers)


explode_factors.metavar = "SX,SY,SZ"


def _shown(value) -> str:
    if isinstance(value, str):
        return value
    try:
        return ",".join(f"{x:g}" for x in number_list(value))
    except ValueError:
        return repr(value)


_FOUR = vector(4)


def plane(value) -> tuple:
    """The plane a x + b y + c z + d = 0 as 'a,b,c,d', with (a, b, c) not zero."""
    coefficients = _FOUR(value)
    if not any(coefficients[:3]):
        raise ValueError(f"'{_shown(value)}': a, b and c are all zero, which is no plane")
    return coefficients


plane.metavar = "A,B,C,D"


def patterns(value) -> tuple:
    """Glob patterns of part or cell names: 'front,side*' or a list of texts."""
    if isinstance(value, str):
        items = [p.strip() for p in value.split(",")]
    elif isinstance(value, (list, tuple)) and all(isinstance(p, str) for p in value):
        items = [p.strip() for p in value]
    else:
        raise ValueError(f"{value!r} is not names or glob patterns separated by commas")
    if not items or any(not p for p in items):
        raise ValueError(f"'{_shown(value) if isinstance(value, str) else value}' has an "
                         "empty name")
    return tuple(items)


patterns.metavar = "NAME,..."


# ---- the declarations ---------------------------------------------------------------------

RENDER = "render"     # a field of RenderOptions
COMMAND = "command"   # belongs to one run of the command (where to write, what to print)


@dataclass(frozen=True)
class Option:
    """One option: ``name`` is the RenderOptions field and the manifest / view-file key,
    ``flag`` the long command-line flag. ``default`` None means "not given" (the render
    then decides from the scene or the format). ``negative`` is the flag of an on/off pair
    (--cull/--no-cull); ``is_flag`` a flag without a value."""

    name: str
    flag: str
    parse: Callable
    default: Any
    help: str
    group: str
    scope: str = RENDER
    short: str | None = None
    is_flag: bool = False
    negative: str | None = None
    show_default: bool = True
    #: the default the help shows when ``default`` is None because "not given" matters
    #: (the render then applies this one itself)
    shown: str | None = None
    multiple: bool = False

    @property
    def metavar(self) -> str:
        return getattr(self.parse, "metavar", "VALUE")

    @property
    def choices(self) -> tuple | None:
        return getattr(self.parse, "choices", None)

    def convert(self, value):
        """The typed value, or OptionError with the message the command line prints."""
        if value is None:
            return None
        try:
            if self.multiple:
                values = [value] if isinstance(value, str) or not isinstance(
                    value, (list, tuple)) else list(value)
                return tuple(self.parse(v) for v in values)
            return self.parse(value)
        except ValueError as e:
            raise OptionError(f"Invalid value for '{self.flag}': {e}") from None

    def default_text(self) -> str | None:
        """The default as the help shows it, or None when there is nothing to show."""
        if self.shown is not None:
            return self.shown
        if not self.show_default or self.default is None or self.is_flag or self.multiple:
            return None
        d = self.default
        if isinstance(d, tuple) and self.parse is size:
            return f"{d[0]}x{d[1]}"
        if isinstance(d, tuple):
            return ",".join(f"{x:g}" for x in d)
        return str(d)


_SEPTUPLE_HELP = "(overrides that field of --view or --view-file)"

OPTIONS: tuple[Option, ...] = (
    # where the picture goes
    Option("output", "--output", path, None, "Output file (the format from its extension), "
           "or '-' for standard output.", "output", scope=COMMAND, short="-o",
           show_default=False),
    Option("format", "--format", format_name, None, "Output format, overriding the "
           "extension (needed with '-o -').", "output", show_default=False),
    Option("force", "--force", flag, False, "Write a binary format ('-o -') to a terminal "
           "all the same.", "output", scope=COMMAND, is_flag=True),
    Option("depfile", "--depfile", path, None, "Also write a make dependency file (gcc -MD "
           "format) naming every file the render read: OUT: scene.obj scene.mtl ... (written "
           "after OUT; in a manifest a template such as \"{output}.d\").", "output",
           scope=COMMAND),
    # where the scene comes from when it is '-' (standard input)
    Option("input_format", "--input-format", choice(("obj", "ply", "stl", "off", "glb",
                                                       "gltf")), None,
           "The format of a scene read from standard input (SCENE '-').", "scene",
           scope=COMMAND, show_default=False),
    Option("input_dir", "--input-dir", folder, None, "The folder the relative files of a scene "
           "from standard input come from (an OBJ's .mtl and textures, a glTF's buffers and "
           "images); without it such a scene is refused.", "scene", scope=COMMAND),
    # the view model (§10.1-10.2)
    Option("view", "--view", view_name, None, "Standard view model of Script 10.2.1 "
           "(see 'render views'); several, separated by commas, are the frames of a movie.",
           "view", shown="isometric"),
    Option("view_file", "--view-file", path, None, "TOML or JSON file with a view model "
           "(vrp, vpn, vuv, prp, window, front, back, projection) or eye/target/up/fov.",
           "view"),
    Option("vrp", "--vrp", vector(3), None, f"View reference point (WC3) {_SEPTUPLE_HELP}.",
           "view"),
    Option("vpn", "--vpn", vector(3), None, "View plane normal (WC3).", "view"),
    Option("vuv", "--vuv", vector(3), None, "View up vector (WC3).", "view"),
    Option("prp", "--prp", vector(3), None, "Projection reference point (VRC).", "view"),
    Option("window", "--window", vector(4), None, "Window umin,vmin,umax,vmax (VRC).", "view"),
    Option("front", "--front", number(), None, "Front plane n = FRONT (VRC).", "view"),
    Option("back", "--back", number(), None, "Back plane n = BACK (VRC).", "view"),
    Option("projection", "--projection", enum_choice(Projection), None,
           "Projection type of a custom view model.", "view"),
    # the camera form
    Option("eye", "--eye", vector(3), None, "Perspective from this eye point (WC3) ... "
           "(the camera form; not with --view or the septuple)", "camera"),
    Option("target", "--target", vector(3), None, "... looking at this point ...",
           "camera", shown="0,0,0"),
    Option("up", "--up", vector(3), None, "... with this up vector ...", "camera",
           shown="0,0,1"),
    Option("fov", "--fov", number(0, 180, True, True), None,
           "... and this field of view (deg), across the image's height (or width: "
           "--fov-axis).", "camera", shown="40"),
    Option("fov_axis", "--fov-axis", enum_choice(FovAxis), None,
           "The image axis --fov spans.", "camera", shown="vertical"),
    # hidden surfaces
    Option("hsr", "--hsr", enum_choice(HSR), None, "Hidden-surface removal backend "
           "[default: zbuffer for pictures].", "hsr", show_default=False),
    Option("hsr_budget", "--hsr-budget", number(0, None, lo_open=True), 1.0,
           "Scale the work the depthsort and bsp backends may do before they give up on a "
           "scene (2 allows twice as much).", "hsr"),
    Option("seed", "--seed", number(integer=True), 0,
           "Seed of the BSP root choice (reproducible).", "hsr"),
    Option("cull", "--cull", flag, None, "Back-face culling [default: on for closed, "
           "consistently oriented meshes].", "hsr", negative="--no-cull", show_default=False),
    Option("clip", "--clip", enum_choice(ClipPlanes), ClipPlanes.NONE,
           "Clip at the view model's front and/or back planes.", "view"),
    # the picture
    Option("size", "--size", size, (800, 600), "Image size in pixels.", "picture"),
    Option("frame", "--frame", enum_choice(Frame), None,
           "fit: the whole scene fills the image (the default for --view and the septuple); "
           "window: map the view model's window to the viewport literally. A camera (--eye) "
           "frames by its field of view over the whole image unless --frame fit is given.",
           "picture", show_default=False),
    Option("margin", "--margin", number(0, 0.45), 0.05,
           "Margin around a fitted picture, as a fraction of the image.", "picture"),
    Option("background", "--background", colour, (1.0, 1.0, 1.0, 1.0),
           "Background colour: a name, #rrggbb, r,g,b, cmy(...), hsv(...) or "
           "'transparent'.", "picture", show_default=False),
    Option("transparent", "--transparent", flag, False,
           "Transparent background (PNG alpha).", "picture", is_flag=True),
    Option("ssaa", "--ssaa", number(1, 8, integer=True), 1,
           "Supersampling factor per axis (antialiasing).", "picture"),
    Option("depth_bits", "--depth-bits", choice((24, 32)), 32,
           "z-buffer: 32 = float32, 24 = 24-bit integers.", "picture"),
    Option("threads", "--threads", number(1, 1024, integer=True), None,
           "Threads a render's kernels use, at most as many as numba has (NUMBA_NUM_THREADS, "
           "the machine's cores by default); the picture does not depend on it [default: "
           "all of them].", "picture", show_default=False),
    # shading
    Option("shading", "--shading", enum_choice(Shading), Shading.AUTO,
           "auto: flat, or Gouraud where the scene gives normals or colours per vertex "
           "(or --crease is given); phong lights every pixel.", "shading"),
    Option("headlight", "--headlight", flag, None, "A directional light from the viewer "
           "[default: on when the scene and the options bring no lights].", "shading",
           negative="--no-headlight", show_default=False),
    Option("lights", "--light", light_spec, (), "A light, e.g. 'point location=10,15,20 "
           "color=red' or 'spot location=0,0,9 direction=0,0,-1 cutOffAngle=30deg' "
           "(VRML fields; repeatable; added to the scene's own).", "shading",
           multiple=True),
    Option("light_file", "--light-file", light_file, None, "TOML or JSON file of lights "
           "([[light]] tables with the --light fields).", "shading"),
    Option("crease", "--crease", number(0, 180), None, "Crease angle in degrees: normals "
           "are averaged over faces meeting at less, split across sharper edges (VRML "
           "creaseAngle); also the angle beyond which --edges draws an edge [default: the "
           "file's normals; 45 for normals made here].", "shading", show_default=False),
    Option("specular", "--specular", enum_choice(Specular), Specular.HALFWAY,
           "Specular highlight: halfway (VRML's (N.H)^n) or reflection (eq. 10.10's "
           "(R.V)^n).", "shading"),
    Option("edges", "--edges", flag, None, "Outline visible edges: creases, silhouettes and "
           "boundaries [default: on with flat shading; in VRML and X3D off, and on adds the "
           "crease and boundary edges as lines].", "shading", negative="--no-edges",
           show_default=False),
    Option("line_color", "--line-color", colour, (0.0, 0.0, 0.0, 1.0),
           "Colour of outlines (--edges; the vector outputs' strokes).", "shading"),
    Option("line_width", "--line-width", number(0, None, lo_open=True), 1.0,
           "Width of outlines in pixels.", "shading"),
    Option("hidden_lines", "--hidden-lines", choice(("none", "dashed", "solid")), "none",
           "Draw the hidden parts of the outlined edges too: dashed (the engineering "
           "drawing's convention) or solid.", "shading"),
    Option("hidden_line_color", "--hidden-line-color", colour, (0.6, 0.6, 0.6, 1.0),
           "Colour of hidden lines (--hidden-lines).", "shading", show_default=False),
    Option("lines_only", "--lines-only", flag, False, "Draw only the lines: the faces still "
           "hide what is behind them but are not drawn (a hidden-line drawing).", "shading",
           is_flag=True),
    # what the command prints
    Option("stats", "--stats", flag, False, "Print the stages run, timings per stage and "
           "counts on stderr.", "run", scope=COMMAND, is_flag=True),
    Option("quiet", "--quiet", flag, False, "No warnings or progress on stderr.", "run",
           scope=COMMAND, short="-q", is_flag=True),
    Option("debug", "--debug", flag, False, "Show a traceback on errors.", "run",
           scope=COMMAND, is_flag=True),
    # operations on the scene before the pipeline (§10.8, renderer/model/operations.py)
    Option("up_axis", "--up-axis", up_axis, None, "The scene's up direction, turned onto +z "
           "before viewing (a rotation); auto: +y for glTF, OBJ, PLY, OFF, +z for STL and "
           "the built-in scenes (see 'render info').  [default: auto]", "scene",
           show_default=False),
    Option("explode", "--explode", explode_factors, None, "Exploded view (Script 10.8.6): "
           "move every part by (s - 1) times its box centre, per axis; each factor >= 1.",
           "scene"),
    Option("explode_parts", "--explode-parts", choice(("nodes", "cells", "polygons")), None,
           "What --explode moves: scene-graph nodes or OBJ groups, convex cells, or single "
           "polygons (see 'render cells').  [default: nodes]", "scene", show_default=False),
    Option("only", "--only", patterns, None, "Render only the parts or cells whose names "
           "match these glob patterns (see 'render cells').", "scene"),
    Option("exclude", "--exclude", patterns, None, "Leave out the parts or cells whose names "
           "match these glob patterns.", "scene"),
    Option("onto", "--onto", plane, None, "Orthogonal projection onto the plane "
           "ax+by+cz+d=0 (§10.8.1): VPN = DOP = (a,b,c), fitted; instead of --view.", "view"),
    Option("section", "--section", plane, None, "Section: keep the half-space "
           "ax+by+cz+d <= 0 (world coordinates, z up), cut faces left open.", "scene"),
    Option("texture", "--texture", texture_file, None, "An image as the diffuse texture of "
           "every material that names none (OBJ, PLY, OFF, STL; on their texture "
           "coordinates, or VRML's default mapping without them); never replaces a "
           "texture the file names; not for glTF, whose materials say their own.", "scene"),
    # vector and 3D outputs (renderer/export/vector.py, renderer/export/)
    Option("vector", "--vector", enum_choice(Vector), None, "SVG, PDF, SWF: 'fragments' "
           "draws only the exact visible fragments (front to back with the apparent "
           "boundary, the smallest file); 'painter' every surviving polygon back to front, "
           "which translucent fills need [default: fragments, painter when a fill is "
           "translucent].", "vector", show_default=False),
    Option("vector_textures", "--vector-textures", choice(("image", "mean")), None,
           "SVG, PDF, SWF: 'image' draws a textured face with its texture (an image of its "
           "texels clipped to its visible fragments, multiplied by its light); 'mean' fills "
           "it with its texture's mean colour over the face, for small files [default: "
           "image].", "vector", show_default=False),
    Option("fill", "--fill", colour, None, "One fill colour (with alpha) for every polygon of "
           "a vector output instead of the shaded colours (FILLCOLOR of Script 10.8.7).",
           "vector", show_default=False),
    Option("frame_rate", "--frame-rate", number(1 / 256, 120), None,
           "Frames per second of a movie or an animation (SWF, GIF, APNG; several --view "
           "names or an orbit make its frames) [default: 12].", "output",
           show_default=False),
    Option("swf_compress", "--swf-compress", flag, True, "zlib-compress a SWF movie (CWS); "
           "--no-swf-compress writes it plain (FWS).", "vector", negative="--no-swf-compress",
           show_default=False),
    Option("vrml_ortho", "--vrml-ortho", flag, False, "Add the exact X3D OrthoViewpoint of "
           "a parallel view to a .wrl file: Castle-based browsers honour it, strict VRML97 "
           "readers (Coin3D) reject the file; without it the parallel view is approximated "
           "by a distant Viewpoint with a narrow field of view.", "vector", is_flag=True),
    Option("embed_textures", "--embed-textures", flag, False, "VRML, X3D: hold the textures "
           "in the file as PixelTextures (one self-contained file) instead of writing their "
           "images into a folder beside it (OUT_textures/; with '-o -' they are always "
           "held in the file).", "vector", is_flag=True),
)

BY_NAME: dict[str, Option] = {o.name: o for o in OPTIONS}
VIEW_KEYS = tuple(o.name for o in OPTIONS if o.group in ("view", "camera")
                  and o.name not in ("view_file", "clip", "onto"))
SEPTUPLE_KEYS = ("vrp", "vpn", "vuv", "prp", "window", "front", "back", "projection")
CAMERA_KEYS = ("eye", "target", "up", "fov", "fov_axis")
#: what a view file may hold: the septuple (on a standard ``base`` view, or whole), or the
#: camera form; and a name
VIEW_FILE_KEYS = SEPTUPLE_KEYS + CAMERA_KEYS + ("base", "name")
#: and the scene's up axis (SPEC §2), which the option given on top overrides
VIEW_FILE_KEYS += ("up_axis",)

# ---- the options object --------------------------------------------------------------------

class _RenderOptions:
    """Everything one render is asked to do, typed and checked (see ``OPTIONS``).

    Made from keywords with the options' names; values may be typed already or given as
    text / TOML / JSON values (``size="320x240"``, ``hsr="bsp"``, ``background="cmy(0,1,1)"``).
    ``view`` is a standard view name or a ``ViewModel``. An option left out (or None) takes
    its declared default. Raises OptionError (a usage error) for a bad value or a conflict,
    InertOption for an option the others make do nothing (``inert.py``), RenderError for a
    view file that cannot be read. ``view_model`` is derived: the view model the view
    options resolve to.
    """

    def __post_init__(self):
        if self.explicit is None:
            # the options given, before defaults fill the others in (``given``)
            object.__setattr__(self, "explicit", frozenset(
                o.name for o in RENDER_OPTIONS if getattr(self, o.name) is not None))
        for option in RENDER_OPTIONS:
            value = getattr(self, option.name)
            converted = option.convert(option.default if value is None else value)
            object.__setattr__(self, option.name, converted)
        if self.asked_transparent is None:
            # --transparent as asked, before a transparent background also sets it
            object.__setattr__(self, "asked_transparent", bool(self.transparent))
        _check_alpha(self)
        if self.transparent and self.background[3] == 1.0:
            object.__setattr__(self, "background", self.background[:3] + (0.0,))
        object.__setattr__(self, "transparent", self.background[3] < 1.0)
        _check_conflicts(self)
        _up_axis_of_view_file(self)
        check_size(*self.size, self.ssaa)
        if self.view_model is None:
            object.__setattr__(self, "view_model", _resolve_view(self))
        from . import inert

        inert.check(self)

    def flag_text(self, name: str) -> str:
        """The command line's flag of option ``name`` (with its negative, if it has one)."""
        option = BY_NAME[name]
        return f"{option.flag}/{option.negative}" if option.negative else option.flag

    def view_file_values(self) -> dict:
        """The typed values of ``--view-file`` (empty without one)."""
        return _view_file(self.view_file) if self.view_file else {}

    @property
    def exporter(self) -> "export.Exporter":
        """The output format's exporter (PNG when no format was named)."""
        return export.get(self.format or "png")

    @property
    def is_camera(self) -> bool:
        """True for the camera form (eye, target, up, field of view), from the command line
        or a view file."""
        return self.view_model.kind == CAMERA_KIND

    @property
    def framing(self) -> Frame:
        """How the picture is framed: as asked, else by the field of view for a camera
        (its window, which has the image's aspect, onto the whole image) and by fitting the
        scene for the standard views and the septuple (SPEC §3)."""
        if self.frame is not None:
            return self.frame
        return Frame.WINDOW if self.is_camera else Frame.FIT

    @property
    def backend(self) -> HSR | None:
        """The hidden-surface backend: as asked, or the output format's default (SPEC §8);
        None for a 3D file, which holds the scene itself."""
        return self.hsr or self.exporter.default_hsr

    def replace(self, **changes) -> "RenderOptions":
        """A copy with some options changed (checked again; the view model is derived again
        unless ``view_model`` itself is given)."""
        changes.setdefault("view_model", None)
        if "transparent" in changes:
            changes.setdefault("asked_transparent", None)
        else:
            changes.setdefault("asked_transparent", self.asked_transparent)
        changes.setdefault("explicit", self.explicit | {
            k for k, v in changes.items() if v is not None and k in BY_NAME})
        return dataclasses.replace(self, **changes)

    def frames(self) -> list:
        """One RenderOptions per frame of the output: one per view of a list of views
        (``--view a,b,c``, the frames of a movie), else just these options."""
        if not isinstance(self.view, tuple):
            return [self]
        return [self.replace(view=v) for v in self.view]

    def given(self, name: str) -> bool:
        """Whether option ``name`` was given (not left to its default)."""
        return name in self.explicit

    def as_dict(self) -> dict:
        """The options as plain values (enumerations as their names, a view model as its
        fields), for reports and the keys of caches."""
        out = {}
        for option in RENDER_OPTIONS:
            v = getattr(self, option.name)
            out[option.name] = v.value if isinstance(v, Enum) else (
                v.describe() if isinstance(v, ViewModel) else v)
        return out


RENDER_OPTIONS = tuple(o for o in OPTIONS if o.scope == RENDER)
#: the command line's names where they differ from the options' (``--light`` is ``lights``),
#: taken as well by the Python API and manifests
ALIASES: dict[str, str] = {o.flag[2:].replace("-", "_"): o.name for o in RENDER_OPTIONS
                           if o.flag[2:].replace("-", "_") != o.name}

RenderOptions = dataclasses.make_dataclass(
    "RenderOptions",
    [(o.name, Any, dataclasses.field(default=None)) for o in RENDER_OPTIONS]
    + [("view_model", Any, dataclasses.field(default=None, compare=False, repr=False))]
    + [("explicit", Any, dataclasses.field(default=None, compare=False, repr=False))]
    + [("asked_transparent", Any, dataclasses.field(default=None, compare=False,
                                                     repr=False))],
    bases=(_RenderOptions,), frozen=True)
RenderOptions.__module__ = __name__
RenderOptions.__doc__ = _RenderOptions.__doc__


def render_options(source: str = "", **values) -> RenderOptions:
    """RenderOptions from keywords, refusing names that are not options; ``source`` (a file,
    a manifest table) prefixes the message of an error."""
    for alias, name in ALIASES.items():
        if alias in values:
            if name in values:
                raise OptionError(f"{source + ': ' if source else ''}give {alias} or {name}, "
                                  "not both")
            values[name] = values.pop(alias)
    unknown = sorted(k for k in values if k not in BY_NAME or BY_NAME[k].scope != RENDER)
    if unknown:
        known = ", ".join(sorted(o.name for o in RENDER_OPTIONS))
        raise OptionError(f"{source + ': ' if source else ''}unknown option"
                          f"{'s' if len(unknown) > 1 else ''} {', '.join(unknown)} "
                          f"(options: {known})")
    try:
        return RenderOptions(**values)
    except InertOption as e:
        if source:
            raise InertOption(e.option, f"{source}: {e}") from None
        raise
    except OptionError as e:
        if source:
            raise OptionError(f"{source}: {e}") from None
        raise


def _check_conflicts(o: RenderOptions) -> None:
    """Options that cannot go together, refused before any work (no option is ever silently
    ignored)."""
    custom = [k for k in SEPTUPLE_KEYS if getattr(o, k) is not None]
    if o.eye is not None and (o.view_file or custom):
        raise OptionError("--eye cannot be combined with --view-file or "
                          "--vrp/--vpn/--vuv/--prp/--window/--front/--back")
    if o.eye is not None and o.view is not None:
        raise OptionError("--view cannot be combined with --eye (the camera form); "
                          "give one of them")
    if o.view_file and o.view is not None:
        raise OptionError("--view cannot be combined with --view-file (a view file may "
                          "start from a standard view with 'base = NAME')")
    if o.eye is None and not o.view_file:
        lonely = [BY_NAME[k].flag for k in CAMERA_KEYS[1:] if getattr(o, k) is not None]
        if lonely:
            one = len(lonely) == 1
            raise OptionError(f"{', '.join(lonely)} belong{'s' if one else ''} to the camera "
                              f"form and need{'s' if one else ''} --eye (--eye E --target T "
                              "--up U --fov F)")
    _check_scene_operations(o, custom)
    exporter = o.exporter
    if o.frame_rate is not None and not exporter.multi_frame:
        raise OptionError(f"--frame-rate needs an animation format, not "
                          f"{exporter.name.upper()} (one of: "
                          f"{', '.join(n for n, e in export.EXPORTERS.items() if e.multi_frame)})")
    check_format(o)


def check_format(o: RenderOptions) -> None:
    """Options the output format cannot honour (its exporter's ``refuses``), refused with
    the line the command prints; several views only in a movie."""
    exporter = o.exporter
    name = exporter.name.upper()
    if isinstance(o.view, tuple):
        if not exporter.multi_frame:
            movies = ", ".join(n.upper() for n, e in export.EXPORTERS.items() if e.multi_frame)
            raise OptionError(f"{name} holds one picture; several views "
                              f"(--view {','.join(map(str, o.view))}) are the frames of a "
                              f"movie: write {movies}")
        if o.eye is not None or o.view_file:
            raise OptionError("several --view names cannot be combined with --eye or "
                              "--view-file")
    for refusal in exporter.refuses:
        wrong = [f"--{n.replace('_', '-')}" for n in refusal.options if refusal.when(o, n)]
        if wrong:
            raise OptionError(refusal.message.format(flags=" and ".join(wrong),
                                                     a=export.spoken(name)))
    if (exporter.needs in (export.Need.FRAGMENTS, export.Need.ORDERED)
            and o.vector is Vector.FRAGMENTS and o.fill is not None and o.fill[3] < 1.0):
        raise OptionError("a translucent --fill needs --vector painter: the visible "
                          "fragments leave out what would show through it")


def _check_alpha(o: RenderOptions) -> None:
    """A transparent background in a format without alpha is refused, naming what asked
    for it: --transparent, or a --background with alpha (before the two are made one)."""
    exporter = o.exporter
    asked = [fix for fix, on in (("drop --transparent", o.transparent),
                                 ("give --background an opaque colour", o.background[3] < 1.0))
             if on]
    if asked and not exporter.alpha:
        raise OptionError(f"{exporter.name.upper()} cannot hold a transparent background; "
                          f"use PNG, WebP or TIFF, or {' and '.join(asked)}")


def _check_scene_operations(o: RenderOptions, custom: list) -> None:
    """--onto makes its own view model; --explode-parts says what --explode moves."""
    if o.onto is not None:
        given = [f for f, on in (("--view", o.view is not None),
                                 ("--view-file", bool(o.view_file)),
                                 ("--eye", o.eye is not None)) if on]
        given += ["--" + k for k in custom]
        if given:
            raise OptionError(f"--onto builds its own view model (§10.8.1); it cannot be "
                              f"combined with {', '.join(given)}")
    if o.explode_parts is not None and o.explode is None:
        raise OptionError("--explode-parts says what --explode moves; give --explode too")


def _up_axis_of_view_file(o: RenderOptions) -> None:
    """A view file may name the scene's up axis (key up_axis); the option given wins."""
    if o.view_file and o.up_axis is None:
        value = _view_file(o.view_file).get("up_axis")
        if value is not None:
            object.__setattr__(o, "up_axis", value)


def _view_file(path) -> dict:
    """The typed values of a view file: its keys checked against ``VIEW_FILE_KEYS`` and its
    values by the options' own parsers (usage errors naming the file); a file that cannot be
    read or parsed is a RenderError."""
    from .stages import view as view_mod

    raw = view_mod.read_view_file(path)
    data = {str(k).lower().replace("-", "_"): v for k, v in raw.items()}
    unknown = sorted(k for k in data if k not in VIEW_FILE_KEYS)
    if unknown:
        raise OptionError(f"{path}: unknown key{'s' if len(unknown) > 1 else ''} "
                          f"{', '.join(repr(k) for k in unknown)} in the view file (it may "
                          f"hold: {', '.join(VIEW_FILE_KEYS)})")
    septuple = [k for k in SEPTUPLE_KEYS + ("base",) if k in data]
    if "eye" in data and septuple:
        raise OptionError(f"{path}: 'eye' (the camera form) cannot be combined with "
                          f"{', '.join(septuple)} in a view file")
    if "eye" not in data:
        lonely = [k for k in CAMERA_KEYS[1:] if k in data]
        if lonely:
            raise OptionError(f"{path}: {', '.join(lonely)} belong to the camera form and "
                              "need 'eye'")
    out = {}
    for key, value in data.items():
        if key in ("base", "name"):
            out[key] = str(value)
            continue
        try:
            out[key] = BY_NAME[key].convert(value)
        except OptionError as e:
            raise OptionError(f"{path}: {str(e).replace(BY_NAME[key].flag, key)}") from None
    return out


def _resolve_view(o: RenderOptions) -> ViewModel:
    """The view model the view options describe (§10.1): the camera form, or a standard
    view or a view file with the septuple's fields given one by one on top."""
    from .stages import view as view_mod

    if o.onto is not None:
        return view_mod.onto_plane(o.onto)
    data = _view_file(o.view_file) if o.view_file else {}
    name = data.pop("name", None)
    data.pop("up_axis", None)  # the scene's, not the view model's (_up_axis_of_view_file)
    custom = {k: getattr(o, k) for k in SEPTUPLE_KEYS if getattr(o, k) is not None}
    if "projection" in custom:
        custom["projection"] = custom["projection"].value
    if o.eye is not None or "eye" in data:
        if custom:
            raise OptionError(f"{', '.join(BY_NAME[k].flag for k in custom)} cannot be "
                              f"combined with the camera form of {o.view_file}")
        cam = {k: getattr(o, k) if getattr(o, k) is not None else data.get(k)
               for k in CAMERA_KEYS}
        width, height = o.size
        return view_mod.camera(cam["eye"], cam["target"], cam["up"], cam["fov"],
                               aspect=width / height,
                               fov_axis=(cam["fov_axis"] or FovAxis.VERTICAL).value,
                               name=name or "camera")
    if data:
        if "projection" in data:
            data["projection"] = data["projection"].value
        try:
            return view_mod.view_from_mapping({**data, **custom},
                                              name=name or _stem(o.view_file))
        except RenderError as e:
            raise RenderError(f"{o.view_file}: {e}") from None
    # several views: the first frame's (each frame has its own options, ``frames``)
    view = o.view[0] if isinstance(o.view, tuple) else o.view
    base = view if isinstance(view, ViewModel) else \
        view_mod.standard_view(view or BY_NAME["view"].shown)
    return view_mod.with_fields(base, **custom) if custom else base


def _stem(path) -> str:
    from pathlib import Path

    return Path(str(path)).stem

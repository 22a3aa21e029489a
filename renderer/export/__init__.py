"""The exporter registry: every output format, what it needs from the pipeline, how it writes.

Each format is one :class:`Exporter` in ``EXPORTERS``. What it needs decides where the
pipeline stops (``pipeline.stages``):

- ``Need.RASTER``: a picture, from the raster and shade stages (PNG and the other Pillow
  formats);
- ``Need.FRAGMENTS``: the exact visible fragments in device coordinates, front to back with
  the apparent boundary (Script 10.3.7), for the smallest vector files;
- ``Need.ORDERED``: the visible-side polygons in device coordinates, back to front (the
  painter's order of an object-space backend);
- ``Need.WORLD``: the world scene itself and the view model (3D formats).

The command line's ``--format`` choices, the lookup of a format by extension
(``format_for``), a format's default hidden-surface backend and the options it refuses all
come from here; a new format is an entry here and a module beside this one with
``write(products, options, exporter) -> bytes`` (``products`` is a list: one per frame of a
movie, one for a plain picture). The writer module is imported only when something is
written in its format.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ..enums import HSR, Need, Vector  # noqa: F401  (Need: the exporters' needs, named here too)
from ..errors import OptionError


@dataclass(frozen=True)
class Refusal:
    """Options a format cannot honour: refused when ``when(o, name)`` holds for any of
    ``options``, with ``message`` (``{flags}``: the flags given, joined by "and"; ``{a}``: "a
    PNG", "an SVG"...)."""

    options: tuple
    message: str
    when: Callable = staticmethod(lambda o, name: o.given(name))


def _set(o, name) -> bool:
    """Whether option ``name`` asks for something (given, or on)."""
    if name in ("vector", "fill", "hsr", "vector_textures"):
        return getattr(o, name) is not None
    if name == "hidden_lines":
        return str(o.hidden_lines) != "none"
    if name in ("vrml_ortho", "lines_only"):
        return bool(getattr(o, name))
    return o.given(name)


_3D_ONLY = Refusal(("embed_textures",), "--embed-textures applies to VRML and X3D files only, "
                  "not to {a} file", lambda o, name: bool(o.embed_textures))
#: a picture of pixels: the options that shape vector or 3D outputs
PICTURE_REFUSES = (
    _3D_ONLY,
    Refusal(("vector", "fill", "vector_textures", "vrml_ortho", "swf_compress"),
            "{flags} cannot apply to {a} picture (they shape vector or 3D outputs: SVG, PDF, "
            "SWF, VRML, X3D)", _set),
)
_NO_SAMPLES = Refusal(("ssaa",), "{flags} cannot apply to {a} file: it has no samples to "
                      "average", lambda o, name: o.ssaa > 1)
_SWF_ONLY = Refusal(("swf_compress",), "--swf-compress / --no-swf-compress apply to SWF files "
                    "only, not to {a} file")
_WRL_ONLY = Refusal(("vrml_ortho",), "--vrml-ortho applies to .wrl files only ({a} file has "
                    "no viewpoint)", _set)
#: the drawing's edges are the visible fragments'; a painter strokes every polygon instead
_FRAGMENTS_ONLY = Refusal(
    ("hidden_lines", "lines_only"), "{flags} draw the exact edges of the visible fragments; "
    "--vector painter strokes every polygon instead: drop one of them",
    lambda o, name: o.vector is Vector.PAINTER and _set(o, name))
_OBJECT_SPACE = (
    Refusal(("hsr",), "--hsr zbuffer draws pixels; {a} file is drawn from an object-space "
            "backend: --hsr bsp or --hsr depthsort", lambda o, name: o.hsr is HSR.ZBUFFER),
    Refusal(("depth_bits",), "--depth-bits cannot apply to {a} file (there is no z-buffer)"),
)
#: a vector drawing: no samples, no z-buffer; SWF takes --swf-compress
VECTOR_REFUSES = (_3D_ONLY, _NO_SAMPLES, _SWF_ONLY, _WRL_ONLY, _FRAGMENTS_ONLY) + _OBJECT_SPACE
SWF_REFUSES = (_3D_ONLY, _NO_SAMPLES, _WRL_ONLY, _FRAGMENTS_ONLY) + _OBJECT_SPACE


def _world_refuses(viewpoint: str) -> tuple:
    """A 3D file holds the scene itself: nothing that shapes a picture applies to it."""
    return (_NO_SAMPLES, _SWF_ONLY) + ((Refusal(
        ("vrml_ortho",), "--vrml-ortho applies to .wrl files only ({a} file " + viewpoint + ")",
        _set),) if viewpoint else ()) + (
        # VRML's lines have no width (the edges' colour is --line-color's)
        Refusal(("vector", "fill", "vector_textures", "line_width", "hidden_lines",
                 "lines_only", "hsr", "hsr_budget", "seed", "depth_bits"),
                "{flags} cannot apply to {a} file, which holds the scene itself, not a picture",
                _set),
        Refusal(("clip",), "--clip cannot be expressed in {a} file (its viewpoints have no "
                "front and back planes)", lambda o, name: o.clip.value != "none"),
    )


@dataclass(frozen=True)
class Exporter:
    """One output format.

    name : the ``--format`` value; extensions : file extensions, lower case, with the dot;
    needs : what the pipeline must deliver; module : the writer module in this package;
    alpha : whether a transparent background survives; multi_frame : whether several views
    or an animation make one file; text : whether the file is text a terminal can show
    (``-o -`` writes it to a terminal; a binary format needs --force there); description :
    one line for the help; default_hsr : the backend when none is asked for; refuses : the
    options it cannot honour.
    """

    name: str
    extensions: tuple
    needs: Need
    module: str
    alpha: bool = True
    multi_frame: bool = False
    text: bool = False
    description: str = ""
    #: the backend when --hsr is not given (SPEC §8); None for a 3D file, which needs none
    default_hsr: HSR | None = None
    #: the options this format cannot honour, refused when a RenderOptions is made
    refuses: tuple = ()

    def encode(self, products: list, options) -> bytes:
        """The file's bytes for the frames ``products`` (what ``needs`` names)."""
        if len(products) != 1 and not self.multi_frame:
            from ..errors import RenderError

            raise RenderError(f"{self.name.upper()} holds one picture, not {len(products)}")
        writer = importlib.import_module(f"{__name__}.{self.module}")
        return writer.write(products, options, self)


# a picture defaults to the z-buffer; a vector file to depth-sort, which splits polygons only
# in cycles (a BSP tree cuts a mesh along its planes, which costs the fragments more work and
# the file more bytes: bench/README.md "Vector outputs")
_PICTURE = dict(default_hsr=HSR.ZBUFFER, refuses=PICTURE_REFUSES)
_VECTOR = dict(default_hsr=HSR.DEPTHSORT, refuses=VECTOR_REFUSES)

EXPORTERS: dict[str, Exporter] = {e.name: e for e in (
    Exporter("png", (".png",), Need.RASTER, "png", description="PNG picture", **_PICTURE),
    Exporter("jpeg", (".jpg", ".jpeg"), Need.RASTER, "png", alpha=False,
             description="JPEG picture", **_PICTURE),
    Exporter("webp", (".webp",), Need.RASTER, "png", description="WebP picture (lossless)",
             **_PICTURE),
    Exporter("tiff", (".tif", ".tiff"), Need.RASTER, "png", description="TIFF picture", **_PICTURE),
    Exporter("bmp", (".bmp",), Need.RASTER, "png", alpha=False, description="BMP picture",
             **_PICTURE),
    # vector pictures (--vector fragments|painter decides between FRAGMENTS and ORDERED)
    Exporter("svg", (".svg",), Need.FRAGMENTS, "svg", text=True,
             description="SVG vector picture", **_VECTOR),
    Exporter("pdf", (".pdf",), Need.FRAGMENTS, "pdf", description="one-page PDF vector picture",
             **_VECTOR),
    Exporter("swf", (".swf",), Need.FRAGMENTS, "swf", alpha=False, multi_frame=True,
             description="SWF (Flash) movie, one frame per view", default_hsr=HSR.DEPTHSORT,
             refuses=SWF_REFUSES),
    # the scene itself
    Exporter("vrml", (".wrl",), Need.WORLD, "vrml", text=True, description="VRML97 scene",
             refuses=_world_refuses("")),
    Exporter("x3d", (".x3d",), Need.WORLD, "x3d", text=True,
             description="X3D scene (XML encoding)",
             refuses=_world_refuses("always holds the exact OrthoViewpoint")),
    Exporter("x3dv", (".x3dv",), Need.WORLD, "x3d", text=True,
             description="X3D scene (classic encoding)",
             refuses=_world_refuses("always holds the exact OrthoViewpoint")),
    Exporter("apng", (".apng",), Need.RASTER, "animated", multi_frame=True,
             description="animated PNG, one frame per view or orbit step", **_PICTURE),
    Exporter("gif", (".gif",), Need.RASTER, "animated", alpha=False, multi_frame=True,
             description="animated GIF (256 colours a frame)", **_PICTURE),
)}


def names() -> tuple[str, ...]:
    return tuple(EXPORTERS)


def raster_names() -> tuple[str, ...]:
    return tuple(n for n, e in EXPORTERS.items() if e.needs is Need.RASTER)


def get(name: str) -> Exporter:
    """The exporter of a format name; KeyError when there is none."""
    return EXPORTERS[name.lower()]


def extensions() -> dict[str, str]:
    """Extension (lower case, with the dot) -> format name."""
    return {ext: e.name for e in EXPORTERS.values() for ext in e.extensions}


def spoken(name: str) -> str:
    """'a' or 'an' before a format's name as it is spoken letter by letter (an SVG, a PDF)."""
    name = name.upper()
    return ("an " if name[0] in "AEFHILMNORSX" else "a ") + name


def format_for(path, format: str | None = None, hint: str = "use --format",
               shown=None) -> Exporter:
    """The exporter of ``format`` when one is named, else the one ``path``'s extension asks
    for; an OptionError naming ``shown`` (the path as the user wrote it), the known
    extensions and ``hint`` when neither says."""
    if format:
        return get(format)
    exporter = for_path(path)
    if exporter is None:
        known = ", ".join(sorted(extensions()))
        raise OptionError(f"cannot tell the format of '{shown or path}' from its extension "
                          f"(known: {known}); {hint}")
    return exporter


def for_path(path) -> Exporter | None:
    """The exporter a file name's extension asks for, or None."""
    name = extensions().get(Path(str(path)).suffix.lower())
    return EXPORTERS[name] if name else None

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

The command line's ``--format`` choices, the lookup of a format by extension and the default
hidden-surface backend of a format all come from here; a new format is an entry here and a
module beside this one with ``write(products, options, exporter) -> bytes`` (``products`` is
a list: one per frame of a movie, one for a plain picture). The writer module is imported only
when something is written in its format.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from enum import Enum
from pathlib import Path


class Need(str, Enum):
    RASTER = "raster"
    FRAGMENTS = "fragments"
    ORDERED = "ordered"
    WORLD = "world"


@dataclass(frozen=True)
class Exporter:
    """One output format.

    name : the ``--format`` value; extensions : file extensions, lower case, with the dot;
    needs : what the pipeline must deliver; module : the writer module in this package;
    alpha : whether a transparent background survives; multi_frame : whether several views
    or an animation make one file; text : whether the file is text a terminal can show
    (``-o -`` writes it to a terminal; a binary format needs --force there); description :
    one line for the help.
    """

    name: str
    extensions: tuple
    needs: Need
    module: str
    alpha: bool = True
    multi_frame: bool = False
    text: bool = False
    description: str = ""

    @property
    def default_hsr(self) -> str | None:
        """A picture defaults to the z-buffer; a vector file to an object-space backend,
        which can give it polygons in order or exact fragments (SPEC §8): depth-sort, which
        splits polygons only in cycles (a BSP tree cuts a mesh along its planes, which costs
        the fragments more work and the file more bytes: bench/README.md "Vector outputs");
        a 3D file needs none."""
        if self.needs is Need.RASTER:
            return "zbuffer"
        if self.needs in (Need.FRAGMENTS, Need.ORDERED):
            return "depthsort"
        return None

    def encode(self, products: list, options) -> bytes:
        """The file's bytes for the frames ``products`` (what ``needs`` names)."""
        if len(products) != 1 and not self.multi_frame:
            from ..errors import RenderError

            raise RenderError(f"{self.name.upper()} holds one picture, not {len(products)}")
        writer = importlib.import_module(f"{__name__}.{self.module}")
        return writer.write(products, options, self)


EXPORTERS: dict[str, Exporter] = {e.name: e for e in (
    Exporter("png", (".png",), Need.RASTER, "png", description="PNG picture"),
    Exporter("jpeg", (".jpg", ".jpeg"), Need.RASTER, "png", alpha=False,
             description="JPEG picture"),
    Exporter("webp", (".webp",), Need.RASTER, "png", description="WebP picture (lossless)"),
    Exporter("tiff", (".tif", ".tiff"), Need.RASTER, "png", description="TIFF picture"),
    Exporter("bmp", (".bmp",), Need.RASTER, "png", alpha=False, description="BMP picture"),
    # vector pictures (--vector fragments|painter decides between FRAGMENTS and ORDERED)
    Exporter("svg", (".svg",), Need.FRAGMENTS, "svg", text=True,
             description="SVG vector picture"),
    Exporter("pdf", (".pdf",), Need.FRAGMENTS, "pdf", description="one-page PDF vector picture"),
    Exporter("swf", (".swf",), Need.FRAGMENTS, "swf", alpha=False, multi_frame=True,
             description="SWF (Flash) movie, one frame per view"),
    # the scene itself
    Exporter("vrml", (".wrl",), Need.WORLD, "vrml", text=True, description="VRML97 scene"),
    Exporter("x3d", (".x3d",), Need.WORLD, "x3d", text=True,
             description="X3D scene (XML encoding)"),
    Exporter("x3dv", (".x3dv",), Need.WORLD, "x3d", text=True,
             description="X3D scene (classic encoding)"),
    Exporter("apng", (".apng",), Need.RASTER, "animated", multi_frame=True,
             description="animated PNG, one frame per view or orbit step"),
    Exporter("gif", (".gif",), Need.RASTER, "animated", alpha=False, multi_frame=True,
             description="animated GIF (256 colours a frame)"),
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


def for_path(path) -> Exporter | None:
    """The exporter a file name's extension asks for, or None."""
    name = extensions().get(Path(str(path)).suffix.lower())
    return EXPORTERS[name] if name else None

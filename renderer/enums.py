"""The enumerations of a render's options: backends, shadings, frames, projections.

They sit on the ground floor of the house, so that every stage can name a backend or a
shading without reaching up into the options table.
"""
from __future__ import annotations

from enum import Enum


class Choice(str, Enum):
    """An enumeration whose members compare equal to their names (``HSR.BSP == 'bsp'``)."""

    def __str__(self) -> str:
        return self.value

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(m.value for m in cls)


class HSR(Choice):
    """Hidden-surface removal backends (§10.3.3-10.3.6)."""

    ZBUFFER = "zbuffer"
    DEPTHSORT = "depthsort"
    BSP = "bsp"


class Shading(Choice):
    AUTO = "auto"
    FLAT = "flat"
    GOURAUD = "gouraud"
    PHONG = "phong"


class Specular(Choice):
    """The specular term: VRML's half vector, or the reflection vector of eq. 10.10."""

    HALFWAY = "halfway"
    REFLECTION = "reflection"


class Frame(Choice):
    """fit: the projected scene fills the image; window: the view model's window is mapped
    onto the viewport literally (PHIGS)."""

    FIT = "fit"
    WINDOW = "window"


class FovAxis(Choice):
    """The image axis a camera's field of view spans."""

    VERTICAL = "vertical"
    HORIZONTAL = "horizontal"


class ClipPlanes(Choice):
    """Which of the view model's front and back planes clip."""

    NONE = "none"
    FRONT = "front"
    BACK = "back"
    BOTH = "both"


class Projection(Choice):
    PARALLEL = "parallel"
    PERSPECTIVE = "perspective"


class Vector(Choice):
    """What a vector output draws: the exact visible fragments, or every polygon back to
    front (a painter's picture)."""

    FRAGMENTS = "fragments"
    PAINTER = "painter"


class Need(str, Enum):
    """What an output format needs from the pipeline: a picture of pixels, the visible
    fragments (§10.3.7), the polygons back to front, or the scene itself (a 3D file)."""

    RASTER = "raster"
    FRAGMENTS = "fragments"
    ORDERED = "ordered"
    WORLD = "world"

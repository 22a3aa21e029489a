"""Click parameter types for the command line: sizes, vectors, colours."""
from __future__ import annotations

import re

import click

COLOUR_NAMES = {
    "white": (1.0, 1.0, 1.0), "black": (0.0, 0.0, 0.0), "red": (1.0, 0.0, 0.0),
    "green": (0.0, 1.0, 0.0), "blue": (0.0, 0.0, 1.0), "cyan": (0.0, 1.0, 1.0),
    "magenta": (1.0, 0.0, 1.0), "yellow": (1.0, 1.0, 0.0), "gold": (0.73, 0.6, 0.1),
    "gray": (0.5, 0.5, 0.5), "grey": (0.5, 0.5, 0.5),
}


class Size(click.ParamType):
    """WIDTHxHEIGHT in pixels, both positive."""

    name = "WxH"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        m = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", str(value))
        if not m:
            self.fail(f"'{value}' is not WIDTHxHEIGHT, e.g. 800x600", param, ctx)
        w, h = int(m.group(1)), int(m.group(2))
        if w <= 0 or h <= 0:
            self.fail(f"'{value}': width and height must be positive", param, ctx)
        return w, h


class Vector(click.ParamType):
    """n comma-separated finite numbers."""

    def __init__(self, n: int):
        self.n = n
        self.name = ",".join(["N"] * n)

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        parts = [p for p in re.split(r"[,\s]+", str(value).strip()) if p]
        try:
            numbers = tuple(float(p) for p in parts)
        except ValueError:
            self.fail(f"'{value}' is not {self.n} numbers separated by commas", param, ctx)
        if len(numbers) != self.n:
            self.fail(f"'{value}' has {len(numbers)} numbers, expected {self.n}", param, ctx)
        if not all(abs(x) < float("inf") and x == x for x in numbers):
            self.fail(f"'{value}': numbers must be finite", param, ctx)
        return numbers


class Colour(click.ParamType):
    """A colour: a name, #rrggbb[aa], 'r,g,b[,a]' in 0..1, rgb(...), cmy(...), hsv(...),
    or 'transparent'."""

    name = "COLOUR"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        text = str(value).strip().lower()
        if text in ("transparent", "none"):
            return (1.0, 1.0, 1.0, 0.0)
        if text in COLOUR_NAMES:
            return COLOUR_NAMES[text] + (1.0,)
        m = re.fullmatch(r"#([0-9a-f]{6})([0-9a-f]{2})?", text)
        if m:
            h = m.group(1) + (m.group(2) or "ff")
            return tuple(int(h[i:i + 2], 16) / 255.0 for i in range(0, 8, 2))
        m = re.fullmatch(r"(rgb|cmy|hsv)\((.*)\)", text)
        model = m.group(1) if m else "rgb"
        body = m.group(2) if m else text
        try:
            numbers = [float(p) for p in re.split(r"[,\s]+", body.strip()) if p]
        except ValueError:
            numbers = []
        if len(numbers) not in (3, 4) or not all(0.0 <= x <= (360.0 if model == "hsv" and
                                                             i == 0 else 1.0)
                                                 for i, x in enumerate(numbers)):
            self.fail(f"'{value}' is not a colour (a name, #rrggbb, r,g,b in 0..1, "
                      "cmy(c,m,y) or hsv(h,s,v))", param, ctx)
        alpha = numbers[3] if len(numbers) == 4 else 1.0
        c = numbers[:3]
        if model == "cmy":
            c = [1.0 - x for x in c]
        elif model == "hsv":
            import colorsys

            c = list(colorsys.hsv_to_rgb((c[0] % 360.0) / 360.0, c[1], c[2]))
        return (c[0], c[1], c[2], alpha)

"""The option value parsers: text from a command line, or a TOML / JSON / Python value.

Each takes the raw value and returns the typed one, or raises ValueError with the problem in
the words the user will read. The options table (``options.py``), light files and view
files use the same parsers, so a value is checked the same way wherever it comes from.
"""
from __future__ import annotations

import colorsys
import json
import math
import re
from enum import Enum
from pathlib import Path
from typing import Callable

from .errors import RenderError


_NUMBER_SPLIT = re.compile(r"[,\s]+")


def number_list(value) -> list:
    if isinstance(value, str):
        parts = [p for p in _NUMBER_SPLIT.split(value.strip()) if p]
        try:
            return [float(p) for p in parts]
        except ValueError:
            raise ValueError(f"'{value}' is not numbers separated by commas") from None
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
        seq = value.tolist() if hasattr(value, "tolist") else list(value)
        out = []
        for x in seq:
            if isinstance(x, bool) or not isinstance(x, (int, float)):
                raise ValueError(f"{value!r} is not a list of numbers")
            out.append(float(x))
        return out
    raise ValueError(f"{value!r} is not a list of numbers")


def vector(n: int) -> Callable:
    """n finite numbers: 'x,y,z' or [x, y, z]."""
    def parse(value) -> tuple:
        try:
            numbers = number_list(value)
        except ValueError as e:
            if isinstance(value, str):
                raise ValueError(f"'{value}' is not {n} numbers separated by commas") from None
            raise e
        if len(numbers) != n:
            shown = value if isinstance(value, str) else ",".join(f"{x:g}" for x in numbers)
            raise ValueError(f"'{shown}' has {len(numbers)} numbers, expected {n}")
        if not all(math.isfinite(x) for x in numbers):
            raise ValueError(f"'{value}': numbers must be finite")
        return tuple(numbers)
    parse.metavar = ",".join(["N"] * n)
    return parse


def size(value) -> tuple:
    """WIDTHxHEIGHT in pixels: '800x600' or [800, 600]."""
    if isinstance(value, str):
        m = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", value)
        if not m:
            raise ValueError(f"'{value}' is not WIDTHxHEIGHT, e.g. 800x600")
        w, h = int(m.group(1)), int(m.group(2))
    else:
        try:
            w, h = (int(v) for v in value)
        except (TypeError, ValueError):
            raise ValueError(f"{value!r} is not WIDTHxHEIGHT, e.g. 800x600") from None
    if w <= 0 or h <= 0:
        raise ValueError(f"'{value}': width and height must be positive")
    return w, h


size.metavar = "WxH"

COLOUR_NAMES = {
    "white": (1.0, 1.0, 1.0), "black": (0.0, 0.0, 0.0), "red": (1.0, 0.0, 0.0),
    "green": (0.0, 1.0, 0.0), "blue": (0.0, 0.0, 1.0), "cyan": (0.0, 1.0, 1.0),
    "magenta": (1.0, 0.0, 1.0), "yellow": (1.0, 1.0, 0.0), "gold": (0.73, 0.6, 0.1),
    "gray": (0.5, 0.5, 0.5), "grey": (0.5, 0.5, 0.5),
}


def colour(value) -> tuple:
    """(r, g, b, a) in 0..1 from a name, #rrggbb[aa], 'r,g,b[,a]' in 0..1, rgb(...),
    cmy(c,m,y) or hsv(h,s,v) (§10.5), 'transparent', or a list of 3 or 4 numbers."""
    if not isinstance(value, str):
        try:
            numbers = number_list(value)
        except ValueError:
            numbers = []
        return _rgba(value, "rgb", numbers)
    text = value.strip().lower()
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
    try:
        numbers = number_list(m.group(2) if m else text)
    except ValueError:
        numbers = []
    return _rgba(value, model, numbers)


colour.metavar = "COLOUR"


def _rgba(value, model: str, numbers: list) -> tuple:
    in_range = all(0.0 <= x <= (360.0 if model == "hsv" and i == 0 else 1.0)
                   for i, x in enumerate(numbers))
    if len(numbers) not in (3, 4) or not in_range:
        raise ValueError(f"'{value}' is not a colour (a name, #rrggbb, r,g,b in 0..1, "
                         "cmy(c,m,y) or hsv(h,s,v))")
    alpha = numbers[3] if len(numbers) == 4 else 1.0
    c = numbers[:3]
    if model == "cmy":
        c = [1.0 - x for x in c]
    elif model == "hsv":
        c = list(colorsys.hsv_to_rgb((c[0] % 360.0) / 360.0, c[1], c[2]))
    return (float(c[0]), float(c[1]), float(c[2]), float(alpha))


def number(lo=None, hi=None, lo_open=False, hi_open=False, integer=False) -> Callable:
    """A float (or int) in a range, each end open or closed."""
    def parse(value):
        if isinstance(value, bool):
            raise ValueError(f"{value!r} is not a number")
        try:
            x = (int(value) if not isinstance(value, float) or value == int(value) else None) \
                if integer else float(value)
        except (TypeError, ValueError, OverflowError):
            x = None
        if x is None or (not integer and not math.isfinite(x)):
            raise ValueError(f"'{value}' is not {'an integer' if integer else 'a number'}")
        below = lo is not None and (x <= lo if lo_open else x < lo)
        above = hi is not None and (x >= hi if hi_open else x > hi)
        if below or above:
            raise ValueError(f"{x:g} is not in the range {_range_text(lo, hi, lo_open, hi_open)}")
        return x
    parse.metavar = "INTEGER" if integer else "FLOAT"
    parse.range_text = _range_text(lo, hi, lo_open, hi_open) if (lo, hi) != (None, None) \
        else ""
    return parse


def _range_text(lo, hi, lo_open, hi_open) -> str:
    if hi is None:
        return f"x{'>' if lo_open else '>='}{lo:g}"
    if lo is None:
        return f"x{'<' if hi_open else '<='}{hi:g}"
    return f"{lo:g}{'<' if lo_open else '<='}x{'<' if hi_open else '<='}{hi:g}"


def choice(names: tuple, enum=None, case_sensitive: bool = True) -> Callable:
    """One of ``names`` (an enumeration member when ``enum`` is given); the names may be
    numbers, matched by their text ('24' is 24)."""
    def parse(value):
        text = str(value.value if isinstance(value, Enum) else value)
        for name in names:
            if text == str(name) or (not case_sensitive and text.lower() == str(name).lower()):
                return enum(name) if enum else name
        shown = ", ".join(f"'{n}'" for n in names)
        raise ValueError(f"'{text}' is not one of {shown}")
    parse.choices = tuple(str(n) for n in names)
    parse.metavar = "[" + "|".join(parse.choices) + "]"
    return parse


def enum_choice(enum) -> Callable:
    return choice(enum.names(), enum)


def text(value) -> str:
    if not isinstance(value, str) or not value:
        raise ValueError(f"{value!r} is not a non-empty text")
    return value


text.metavar = "TEXT"


def path(value) -> str:
    if hasattr(value, "__fspath__"):
        value = str(value)
    return text(value)


path.metavar = "FILE"


def folder(value) -> str:
    """A folder's path (checked when it is used)."""
    return path(value)


folder.metavar = "DIR"


def flag(value) -> bool:
    if isinstance(value, bool):
        return value
    if isinstance(value, str) and value.lower() in ("true", "yes", "on", "1"):
        return True
    if isinstance(value, str) and value.lower() in ("false", "no", "off", "0"):
        return False
    raise ValueError(f"{value!r} is not true or false")


flag.metavar = "BOOLEAN"


def read_table(path, kind: str = "", error=RenderError, toml_only: bool = False):
    """The data of a TOML file, or of a JSON one by its ``.json`` suffix (unless
    ``toml_only``): what a light file, a view file and a manifest are read with. ``error``
    (one line naming the file and the ``kind`` of file) when it cannot be read or parsed."""
    import tomllib

    p = Path(path)
    label = f" {kind}" if kind else ""
    try:
        raw = p.read_bytes()
    except OSError as e:
        raise error(f"{p}: cannot read{label} ({e.strerror})") from None
    try:
        if p.suffix.lower() == ".json" and not toml_only:
            return json.loads(raw.decode("utf-8"))
        return tomllib.loads(raw.decode("utf-8"))
    except (ValueError, UnicodeDecodeError) as e:
        what = f"a valid{label}" if kind else "valid TOML"
        raise error(f"{p}: not {what} ({str(e).splitlines()[0]})") from None

"""Make dependency files: what a render read, in the format of gcc's ``-MD``.

``out.png: scene.obj scene.mtl tex1.jpg`` tells make (``-include out.d``) or ninja
(``depfile = out.d``) to remake ``out.png`` when any of the files it was made from changes.
The files are those the render read: the scene file, its material libraries and textures,
a glTF's buffers and images (the loaders record them as the scene's ``sources``), the view
file, the light file and the ``--texture`` file. Names are escaped as gcc escapes them for make: a space or a tab
gets a backslash (and the backslashes before it are doubled), ``#`` a backslash, ``$`` is
doubled.
"""
from __future__ import annotations

import os

from ..errors import RenderError

#: where a long rule is broken, as gcc does: after about this many characters
LINE = 76


def escape(name: str) -> str:
    """A file name as make reads it in a rule (GNU make's quoting, as gcc writes it)."""
    if "\n" in name or "\r" in name:
        raise RenderError(f"{name!r}: a file name with a line break cannot be written in a "
                          "depfile")
    out = []
    for i, ch in enumerate(name):
        if ch in " \t":
            # 2N + 1 backslashes before a blank are N backslashes and the blank
            k = i - 1
            while k >= 0 and name[k] == "\\":
                out.append("\\")
                k -= 1
            out.append("\\")
        elif ch == "$":
            out.append("$")
        elif ch == "#":
            out.append("\\")
        out.append(ch)
    return "".join(out)


def shown(path) -> str:
    """A file as the rule names it: relative to the current folder when it lies inside it
    (as the command that reads it was most likely given it), else absolute."""
    path = os.fspath(path)
    if not os.path.isabs(path):
        return os.path.normpath(path)
    try:
        rel = os.path.relpath(path)
    except ValueError:  # another drive
        return path
    return path if rel.startswith(os.pardir) else rel


def rule(targets: list[str], prerequisites: list[str]) -> str:
    """``targets: prerequisites`` with names escaped and long lines broken with ``\\``."""
    lines, line = [], " ".join(escape(t) for t in targets) + ":"
    seen = set()
    for p in prerequisites:
        if p in seen or p in targets:
            continue
        seen.add(p)
        word = escape(p)
        if len(line) + 1 + len(word) > LINE and not line.endswith(":"):
            lines.append(line + " \\")
            line = " "
        line += " " + word
    lines.append(line)
    return "\n".join(lines) + "\n"


def inputs(scene, options) -> list[str]:
    """The files a render of ``scene`` with ``options`` reads, in the order it reads them:
    the scene's files, then the view file, the light file and the ``--texture`` file."""
    files = [shown(p) for p in getattr(scene, "sources", ())]
    if getattr(options, "view_file", None):
        files.append(shown(options.view_file))
    light_file = getattr(options, "light_file", None)
    if light_file is not None:
        files.append(shown(str(light_file)))
    texture = getattr(options, "texture", None)
    if texture is not None:
        files.append(shown(texture.path))
    return files


def write(path, targets: list[str], prerequisites: list[str]) -> None:
    """Write the depfile ``path`` atomically, once the targets it names are written (so that
    a depfile is never newer than a stale output). Targets are named as given: as the
    Makefile's rule names them (``$@``)."""
    from .output import write_atomic

    write_atomic(path, rule([os.path.normpath(t) for t in targets],
                            prerequisites).encode("utf-8"))

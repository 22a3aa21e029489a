"""A scene read from standard input (``render - --input-format obj``), for pipelines.

The bytes are read whole and loaded by the same reader as a file of that format (written to
a private temporary file, which the scene does not keep among its sources), so a scene gives
the same pictures from a file and from a pipe. Its name is ``stdin``. A scene from a pipe
has no folder of its own: the files an OBJ's ``mtllib`` or a glTF's ``uri`` name are found
only in the folder ``input_dir`` (``--input-dir``) says, and are refused without it.
"""
from __future__ import annotations

import os
import re
import tempfile
import urllib.parse
import warnings
from pathlib import Path

from ..errors import SceneError

#: what --input-format takes, and the extension each is read as
FORMATS = {"obj": ".obj", "ply": ".ply", "stl": ".stl", "off": ".off", "glb": ".glb",
           "gltf": ".gltf"}
#: the name errors give a scene from standard input
NAME = "-"
_MTLLIB = re.compile(rb"^[ \t]*mtllib[ \t]+(.*?)[ \t\r]*$", re.MULTILINE)


def external_files(data: bytes, fmt: str, path: Path) -> list[str]:
    """The relative files the scene's bytes name: an OBJ's material libraries, a glTF's
    buffers and images that are not inside it (``path`` holds the same bytes)."""
    if fmt == "obj":
        return [m.decode("utf-8", "replace") for m in _MTLLIB.findall(data)]
    if fmt in ("glb", "gltf"):
        from .mesh import _glb_json, _gltf_json

        doc = _glb_json(path)[0] if fmt == "glb" else _gltf_json(path)
        out = []
        for kind in ("buffers", "images"):
            for item in doc.get(kind) or []:
                uri = item.get("uri") if isinstance(item, dict) else None
                if isinstance(uri, str) and not uri.startswith("data:"):
                    out.append(urllib.parse.unquote(uri))
        return out
    return []


def load_stream(data: bytes, fmt: str, input_dir: str | None = None) -> "Scene":
    """The Scene of a file's bytes in format ``fmt`` (a key of ``FORMATS``); ``input_dir`` is
    the folder its relative files come from. SceneError (naming the scene '-') for an empty
    or broken input, and for relative files without ``input_dir``."""
    if fmt not in FORMATS:
        raise SceneError(NAME, f"unknown --input-format {fmt!r} (known: {', '.join(FORMATS)})")
    if not data:
        raise SceneError(NAME, "standard input is empty")
    if input_dir is not None and not os.path.isdir(input_dir):
        raise SceneError(NAME, f"--input-dir {input_dir}: no such folder")
    ext = FORMATS[fmt]
    with tempfile.TemporaryDirectory(prefix="vrender-stdin-") as tmp:
        path = Path(tmp) / f"stdin{ext}"
        path.write_bytes(data)
        try:
            return _load(path, data, fmt, input_dir)
        except SceneError as e:
            raise SceneError(NAME, e.problem.replace(str(path), NAME)) from None


def _load(path: Path, data: bytes, fmt: str, input_dir) -> "Scene":
    from . import load_file

    named = external_files(data, fmt, path)
    if named and input_dir is None:
        what = "material library" if fmt == "obj" else "external file"
        raise SceneError(NAME, f"the {fmt.upper()} from standard input names the {what} "
                               f"{named[0]!r}, which cannot be found without a folder: give "
                               "--input-dir DIR, the folder its relative files are in")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = load_file(path, folder=input_dir)
    for w in caught:
        warnings.warn_explicit(str(w.message).replace(str(path), NAME), w.category,
                               w.filename, w.lineno)
    kept = tuple(s for s in scene.sources if Path(s) != path)
    return scene.with_labels(sources=kept)

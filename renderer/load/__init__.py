"""Scene sources: files by extension, built-in scenes by name.

OBJ is read by our own parser (:mod:`.obj`), binary triangle PLY and binary STL by our own
readers (:mod:`.ply`, :mod:`.stl`); glTF, glb, other PLY and STL files and OFF go through
trimesh (:mod:`.mesh`), which is imported only when one of those is loaded.
"""
from __future__ import annotations

from pathlib import Path

from ..errors import SceneError

OBJ_FORMATS = {".obj": "Wavefront OBJ"}
MESH_FORMATS = {".gltf": "glTF 2.0", ".glb": "glTF 2.0 binary", ".ply": "PLY", ".stl": "STL",
                ".off": "OFF"}
KNOWN_FORMATS = {**OBJ_FORMATS, **MESH_FORMATS}

#: the up axis each format's files usually take, and why (``--up-axis auto``, SPEC §2)
UP_BY_FORMAT = {
    ".gltf": ("+y", "glTF 2.0 declares +y up (its specification, 'Coordinate System')"),
    ".glb": ("+y", "glTF 2.0 declares +y up (its specification, 'Coordinate System')"),
    ".obj": ("+y", "OBJ files are usually written +y up (Blender's and most exporters' "
                   "default)"),
    ".ply": ("+y", "PLY files are usually written +y up (the Stanford scans, Blender)"),
    ".off": ("+y", "OFF files are usually written +y up (as OBJ and PLY)"),
    ".stl": ("+z", "STL comes from CAD and 3D printing, which take +z up"),
}
BUILTIN_UP = ("+z", "built-in scenes are modelled +z up (the seed's convention)")


def load_scene(spec: str) -> "Scene":
    """The Scene a command line names: a file path, or else a built-in scene name.

    Parameters
    ----------
    spec : str
        A path to an .obj, .gltf, .glb, .ply, .stl or .off file (extension matched
        case-insensitively), or the name of a built-in scene (also case-insensitive).

    Raises
    ------
    SceneError
        Missing file, directory, unknown format, or any problem reading the file; the message
        is one line naming the file.
    """
    path = Path(spec)
    try:
        exists = path.exists()
        is_dir = path.is_dir()
    except OSError as exc:  # e.g. a name too long for the file system
        raise SceneError(spec, f"cannot access: {exc.strerror or exc}") from None
    if exists:
        if is_dir:
            raise SceneError(spec, "is a directory, not a scene file")
        return load_file(path)

    from vrender.scenes import BUILTIN, build

    if spec.lower() in BUILTIN:
        up, reason = BUILTIN_UP
        return build(spec).replace(up_axis=up, up_reason=reason)
    if path.suffix.lower() in KNOWN_FORMATS or len(path.parts) > 1:
        raise SceneError(spec, "no such file")
    raise SceneError(spec, "no such file or built-in scene (built-ins: "
                           + ", ".join(sorted(BUILTIN)) + ")")


def load_file(path, folder=None) -> "Scene":
    """Load an existing scene file by its extension; every failure is a SceneError.
    ``folder`` is where the files it names (an OBJ's .mtl, a glTF's buffers) are looked
    for: its own folder when None."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in KNOWN_FORMATS:
        shown = f"'{ext}'" if ext else "without an extension"
        raise SceneError(path, f"unknown format {shown} (known: "
                               + ", ".join(KNOWN_FORMATS) + ")")
    try:
        if path.stat().st_size == 0:
            raise SceneError(path, "the file is empty")
        up, reason = UP_BY_FORMAT[ext]
        if ext in OBJ_FORMATS:
            from .obj import load_obj

            return load_obj(path, folder).with_labels(up_axis=up, up_reason=reason)
        from .mesh import load_mesh

        return load_mesh(path, folder=folder).with_labels(up_axis=up, up_reason=reason)
    except SceneError:
        raise
    except MemoryError:
        raise SceneError(path, "too large to load into memory") from None
    except OSError as exc:
        raise SceneError(path, f"cannot read: {exc.strerror or exc}") from None
    except Exception as exc:  # a bug or an input nobody foresaw: still one line
        text = " ".join(str(exc).split()) or type(exc).__name__
        raise SceneError(path, f"cannot be loaded ({type(exc).__name__}: {text[:200]})") from None

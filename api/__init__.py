"""vrender: render polyhedral scenes through PHIGS view models, from Python.

The same options object, pipeline and exporters as the ``render`` command, so a script and a
command line with the same options give the same bytes::

    import vrender

    scene = vrender.load("Duck.glb")        # a file, a built-in name, or a trimesh object
    picture = vrender.render(scene, view="cabinet", size="640x480", hsr="bsp")
    picture.shape                           # (480, 640, 4) uint8: a numpy array
    picture.save("duck.png")                # PNG, JPEG, WebP, TIFF, BMP
    vrender.export(scene, "duck.png", view="cabinet")   # any registered format

Options are keyword arguments with the command line's names (``--hsr-budget`` is
``hsr_budget``) and the same checks: a bad value raises ``vrender.OptionError`` with the
message the command line prints. Nothing heavy is imported until a function is called (not
even numpy: ``Picture`` comes from ``vrender.picture`` when first asked for), so that the
pytest plugin (``vrender.pytest_plugin``) costs a test run nothing.
"""
from __future__ import annotations

from vrender.renderer import __version__
from vrender.renderer.errors import OptionError, RenderError, SceneError

__all__ = ["load", "render", "export", "options", "tune_process", "Picture", "RenderError",
           "SceneError", "OptionError", "__version__"]


def tune_process() -> None:
    """Tune this process for rendering many frames, as the ``render`` command does: idle
    OpenMP workers sleep, glibc's malloc keeps frame-sized blocks for the next frame, numba
    loads cached kernels faster (process-wide replacements of some numba internals).
    Importing vrender or rendering does none of this by itself."""
    from vrender.renderer.runtime.tune import tune_process as tune

    tune()


def load(source, name: str | None = None):
    """A Scene from a file path (OBJ, glTF, GLB, PLY, STL, OFF), a built-in scene name
    ('house'), a ``trimesh.Trimesh`` or ``trimesh.Scene``, or a Scene (returned as it is)."""
    from vrender.renderer.model.scene import Scene

    if isinstance(source, Scene):
        return source
    if isinstance(source, (str, bytes)) or hasattr(source, "__fspath__"):
        from vrender.renderer.load import load_scene

        return load_scene(str(source))
    from vrender.renderer.load.mesh import from_trimesh

    return from_trimesh(source, name=name or "trimesh")


def options(**values):
    """The checked RenderOptions of these keyword options (see ``render --help``)."""
    from vrender.renderer.options import render_options

    return render_options(**values)


def render(scene, **values) -> "Picture":
    """Render one view of ``scene`` (anything ``load`` takes) into a Picture: an (H, W, 4)
    uint8 numpy array with the render's ``stats``, ``face_id`` and ``save``."""
    from vrender.renderer.pipeline import render as render_scene

    opts = options(**values)
    from .picture import Picture

    return Picture.of(render_scene(load(scene), opts), opts)


def export(scene, path=None, **values) -> bytes:
    """Render ``scene`` in the format of ``path``'s extension (or ``format=``) and write it
    atomically to ``path`` (not written when None); returns the file's bytes. A VRML or X3D
    file's textures go into a folder beside ``path`` (without a path they are held in the
    bytes returned)."""
    from vrender.renderer import export as registry
    from vrender.renderer.export.output import file_bytes, write_atomic
    from vrender.renderer.pipeline import export as export_scene

    if "format" not in values:
        values["format"] = registry.format_for(path, hint="give format=").name
    data, _ = export_scene(load(scene), options(**values))
    if path is not None:
        return write_atomic(path, data)
    return file_bytes(data)


def __getattr__(name: str):
    # ``vrender.Picture`` without importing numpy with the package
    if name == "Picture":
        from .picture import Picture

        return Picture
    raise AttributeError(f"module 'vrender' has no attribute {name!r}")

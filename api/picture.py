"""``vrender.Picture``: what ``vrender.render`` returns, a numpy array with what the render
knows about it."""
from __future__ import annotations

import numpy as np

from vrender.renderer.errors import OptionError


class Picture(np.ndarray):
    """An (H, W, 4) uint8 RGBA picture with what the render knows about it.

    stats : dict, the stages run, timings per stage and counts (as ``render --stats``).
    face_id : (H*ssaa, W*ssaa) int64, the scene face seen at each sample, -1 for none.
    """

    @classmethod
    def of(cls, result, opts) -> "Picture":
        picture = np.asarray(result.rgba).view(cls)
        picture._result, picture._options = result, opts
        return picture

    def __array_finalize__(self, obj):
        self._result = getattr(obj, "_result", None)
        self._options = getattr(obj, "_options", None)

    @property
    def stats(self) -> dict:
        return self._result.stats

    @property
    def face_id(self) -> np.ndarray:
        return self._result.face_id

    def save(self, path, format: str | None = None) -> None:
        """Write the picture to ``path`` atomically, in a raster format (from the extension,
        or ``format``); the same bytes as ``render ... -o path``."""
        from vrender.renderer import export as registry
        from vrender.renderer.export import Need
        from vrender.renderer.export.output import write_atomic

        exporter = registry.get(format) if format else registry.for_path(path)
        if exporter is None or exporter.needs is not Need.RASTER:
            raise OptionError(f"a picture saves as {', '.join(registry.raster_names())}; "
                              "vrender.export writes the other formats")
        opts = self._options.replace(format=exporter.name)
        write_atomic(path, exporter.encode([self._result], opts))

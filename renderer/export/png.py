"""Raster exporters through Pillow: PNG (RGB, or RGBA with a transparent background), JPEG,
WebP, TIFF, BMP. Encoded in memory; ``output.write_atomic`` puts the bytes in place.

Pillow writes no time stamp into PNG, so the same picture always gives the same bytes.
"""
from __future__ import annotations

import io

import numpy as np

from ..errors import RenderError

#: format name -> (Pillow format, keeps alpha)
FORMATS = {
    "png": ("PNG", True),
    "jpeg": ("JPEG", False),
    "webp": ("WEBP", True),
    "tiff": ("TIFF", True),
    "bmp": ("BMP", False),
}


def write(products, options, exporter) -> bytes:
    """The registry's entry point: the one picture of ``products`` (a pipeline Result) in
    the exporter's format."""
    (result,) = products
    return encode(result.rgba, exporter.name, transparent=options.transparent)


def encode(rgba: np.ndarray, fmt: str, transparent: bool = False) -> bytes:
    """Encode an (H, W, 4) uint8 picture; alpha is kept only for a transparent background."""
    from PIL import Image

    try:
        pil_format, alpha_ok = FORMATS[fmt]
    except KeyError:
        raise RenderError(f"unknown raster format '{fmt}'") from None
    if transparent and not alpha_ok:
        raise RenderError(f"{fmt.upper()} cannot hold a transparent background")
    mode = "RGBA" if transparent else "RGB"
    image = Image.fromarray(np.ascontiguousarray(rgba if transparent else rgba[..., :3]), mode)
    buf = io.BytesIO()
    options = {"quality": 95} if pil_format == "JPEG" else {}
    if pil_format == "WEBP":
        options = {"lossless": True}
    image.save(buf, format=pil_format, **options)
    return buf.getvalue()

"""Raster exporters: PNG (RGB, or RGBA with a transparent background) written here, JPEG,
WebP, TIFF, BMP through Pillow. Encoded in memory; ``output.write_atomic`` puts the bytes in
place. No time stamp is written, so the same picture always gives the same bytes.

PNG is written here rather than by Pillow because Pillow's encoder tries every filter on
every row and deflates at zlib's level 6, a large part of a whole render of a big mesh at
full HD. Every row here takes the Up
filter (PNG spec §9.2, type 2: the byte above subtracted), one numpy subtraction for the
picture, and zlib deflates at level 1; flat-shaded pictures are runs of equal rows and
colours, which Up and a fast deflate keep small: much faster than Pillow's default, for
somewhat larger files (bench/png.py; figures in bench/README.md "PNG encoding"). Importing
Pillow is saved too.
"""
from __future__ import annotations

import io
import struct
import zlib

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
    try:
        pil_format, alpha_ok = FORMATS[fmt]
    except KeyError:
        raise RenderError(f"unknown raster format '{fmt}'") from None
    if transparent and not alpha_ok:
        raise RenderError(f"{fmt.upper()} cannot hold a transparent background")
    if pil_format == "PNG":
        return png_bytes(rgba if transparent else rgba[..., :3])
    from PIL import Image

    mode = "RGBA" if transparent else "RGB"
    image = Image.fromarray(np.ascontiguousarray(rgba if transparent else rgba[..., :3]), mode)
    buf = io.BytesIO()
    options = {"quality": 95} if pil_format == "JPEG" else {}
    if pil_format == "WEBP":
        options = {"lossless": True}
    image.save(buf, format=pil_format, **options)
    return buf.getvalue()


#: zlib's level for PNG: its fastest (see the module's docstring for the trade-off)
PNG_ZLIB_LEVEL = 1
#: the largest IDAT chunk written; PNG allows 2**31 - 1 bytes, readers stream smaller ones
PNG_CHUNK_BYTES = 1 << 20
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _chunk(kind: bytes, data: bytes) -> bytes:
    """A PNG chunk: length, type, data, CRC-32 of type and data (PNG spec §5.3)."""
    return (struct.pack(">I", len(data)) + kind + data
            + struct.pack(">I", zlib.crc32(data, zlib.crc32(kind))))


def png_bytes(pixels: np.ndarray, level: int = PNG_ZLIB_LEVEL) -> bytes:
    """A PNG file of an (H, W, 3) RGB or (H, W, 4) RGBA uint8 picture: 8 bits per channel,
    not interlaced, every row Up-filtered, one zlib stream (at zlib's ``level``) cut into
    IDAT chunks."""
    pixels = np.asarray(pixels)
    h, w, channels = pixels.shape
    if pixels.dtype != np.uint8 or channels not in (3, 4) or h == 0 or w == 0:
        raise RenderError(f"cannot write a PNG of a {pixels.dtype} picture of shape "
                          f"{pixels.shape}")
    rows = np.ascontiguousarray(pixels).reshape(h, w * channels)
    filtered = np.empty((h, w * channels + 1), np.uint8)
    filtered[:, 0] = 2                       # filter type Up on every row
    filtered[0, 1:] = rows[0]                # above the first row is zero
    np.subtract(rows[1:], rows[:-1], out=filtered[1:, 1:])   # modulo 256, as PNG wants
    stream = zlib.compress(filtered.data, level)
    colour_type = 2 if channels == 3 else 6
    parts = [_PNG_SIGNATURE,
             _chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, colour_type, 0, 0, 0))]
    parts += [_chunk(b"IDAT", stream[k:k + PNG_CHUNK_BYTES])
              for k in range(0, len(stream), PNG_CHUNK_BYTES)]
    parts.append(_chunk(b"IEND", b""))
    return b"".join(parts)

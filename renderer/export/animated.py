"""Animations through Pillow: APNG (RGB, or RGBA with a transparent background) and GIF, one
frame per product (the views of a list, the steps of an orbit). Encoded in memory; the same
frames always give the same bytes (Pillow writes no time stamp, the palettes are computed
without randomness).

Pillow stores two identical consecutive frames once, shown for their summed time: the movie
plays the same, with fewer frames in the file.
"""
from __future__ import annotations

import io

import numpy as np

#: frames per second when ``--frame-rate`` is not given
DEFAULT_FRAME_RATE = 12.0
#: a GIF frame holds at most this many colours (one palette a frame)
GIF_COLOURS = 256


def write(products, options, exporter) -> bytes:
    """The registry's entry point: every picture of ``products`` (pipeline Results) as the
    frames of one APNG or GIF file."""
    from PIL import Image

    rate = options.frame_rate or DEFAULT_FRAME_RATE
    pictures = [np.ascontiguousarray(p.rgba) for p in products]
    if exporter.name == "gif":
        frames = [gif_frame(rgba) for rgba in pictures]
        # GIF delays are centiseconds: the nearest one, at least 1
        duration = max(10, int(round(100.0 / rate)) * 10)
        extra = {"loop": 0, "disposal": 1, "optimize": False}
        pil_format = "GIF"
    else:
        mode = "RGBA" if options.transparent else "RGB"
        frames = [Image.fromarray(rgba if options.transparent else rgba[..., :3], mode)
                  for rgba in pictures]
        duration = 1000.0 / rate
        # each frame replaces the last one whole: a transparent background must not show
        # the frame before it
        extra = {"loop": 0, "disposal": 1, "blend": 0}
        pil_format = "PNG"
    buf = io.BytesIO()
    frames[0].save(buf, format=pil_format, save_all=True, append_images=frames[1:],
                   duration=duration, **extra)
    return buf.getvalue()


def gif_frame(rgba: np.ndarray):
    """(H, W, 4) uint8 -> a palette image: the exact colours when there are at most 256,
    else a median-cut palette with Floyd-Steinberg dithering (deterministic both ways)."""
    from PIL import Image

    rgb = np.ascontiguousarray(rgba[..., :3])
    flat = rgb.reshape(-1, 3)
    packed = (flat[:, 0].astype(np.uint32) << 16) | (flat[:, 1].astype(np.uint32) << 8) \
        | flat[:, 2]
    colours, index = np.unique(packed, return_inverse=True)
    if len(colours) <= GIF_COLOURS:
        image = Image.fromarray(index.reshape(rgb.shape[:2]).astype(np.uint8), "P")
        palette = np.stack([(colours >> 16) & 255, (colours >> 8) & 255, colours & 255], 1)
        image.putpalette(palette.astype(np.uint8).ravel().tolist())
        return image
    return Image.fromarray(rgb, "RGB").quantize(GIF_COLOURS, method=Image.Quantize.MEDIANCUT,
                                                dither=Image.Dither.FLOYDSTEINBERG)

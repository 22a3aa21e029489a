"""Animations through Pillow: APNG (RGB, or RGBA with a transparent background) and GIF (one
palette for all the frames), one frame per product (the views of a list, the steps of an
orbit). Encoded in memory; the same frames always give the same bytes (Pillow writes no time
stamp, the palettes are computed without randomness).

Pillow stores two identical consecutive frames once, shown for their summed time: the movie
plays the same, with fewer frames in the file.
"""
from __future__ import annotations

import io

import numpy as np

#: frames per second when ``--frame-rate`` is not given
DEFAULT_FRAME_RATE = 12.0
#: a GIF palette holds at most this many colours
GIF_COLOURS = 256


def write(products, options, exporter) -> bytes:
    """The registry's entry point: every picture of ``products`` (pipeline Results) as the
    frames of one APNG or GIF file."""
    from PIL import Image

    rate = options.frame_rate or DEFAULT_FRAME_RATE
    pictures = [np.ascontiguousarray(p.rgba) for p in products]
    if exporter.name == "gif":
        frames = gif_frames(pictures)
        # GIF delays are centiseconds: the nearest one, at least 1
        duration = max(10, int(round(100.0 / rate)) * 10)
        # the shared palette as the global colour table: no frame needs a local one
        extra = {"loop": 0, "disposal": 1, "optimize": False,
                 "palette": bytes(frames[0].getpalette())}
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


def gif_frames(pictures: list) -> list:
    """(H, W, 4) uint8 pictures -> palette images sharing one palette: the exact colours
    when all the frames hold at most 256 between them, else a median-cut palette of all the
    frames with Floyd-Steinberg dithering (deterministic both ways). One palette for the
    whole movie: no colour flickers from frame to frame, and every GIF reader composes it."""
    from PIL import Image

    height = pictures[0].shape[0]
    rgb = np.ascontiguousarray(np.concatenate([p[..., :3] for p in pictures], axis=0))
    flat = rgb.reshape(-1, 3)
    packed = (flat[:, 0].astype(np.uint32) << 16) | (flat[:, 1].astype(np.uint32) << 8) \
        | flat[:, 2]
    colours, index = np.unique(packed, return_inverse=True)
    if len(colours) <= GIF_COLOURS:
        palette = np.stack([(colours >> 16) & 255, (colours >> 8) & 255, colours & 255], 1)
        palette = palette.astype(np.uint8).ravel().tolist()
        indices = index.reshape(rgb.shape[:2]).astype(np.uint8)
    else:
        whole = Image.fromarray(rgb, "RGB").quantize(
            GIF_COLOURS, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.FLOYDSTEINBERG)
        palette = whole.getpalette()
        indices = np.asarray(whole)
    frames = []
    for k in range(len(pictures)):
        image = Image.fromarray(np.ascontiguousarray(indices[k * height:(k + 1) * height]),
                                "P")
        image.putpalette(palette)
        frames.append(image)
    return frames

"""The PNG writer of renderer/export/png.py, read back by Pillow's own decoder (which checks
every chunk's CRC and the zlib stream)."""
import io

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from PIL import Image

from vrender.renderer.errors import RenderError
from vrender.renderer.export import png


def decoded(data: bytes) -> Image.Image:
    image = Image.open(io.BytesIO(data))
    image.load()
    return image


@settings(max_examples=60, deadline=None)
@given(arrays(np.uint8, st.tuples(st.integers(1, 17), st.integers(1, 17), st.sampled_from([3, 4]))))
def test_pillow_reads_back_every_pixel(pixels):
    image = decoded(png.png_bytes(pixels))
    assert image.mode == ("RGB" if pixels.shape[2] == 3 else "RGBA")
    assert np.array_equal(np.asarray(image), pixels)


def test_a_rendered_picture_round_trips_through_encode():
    rgba = np.zeros((48, 64, 4), np.uint8)
    rgba[..., 3] = 255
    rgba[10:30, 5:40] = (200, 30, 60, 128)
    assert np.array_equal(np.asarray(decoded(png.encode(rgba, "png"))), rgba[..., :3])
    assert np.array_equal(np.asarray(decoded(png.encode(rgba, "png", transparent=True))), rgba)


def test_a_large_stream_is_cut_into_several_idat_chunks_and_still_reads():
    noise = np.random.default_rng(7).integers(0, 256, (700, 700, 3), dtype=np.uint8)
    data = png.png_bytes(noise)
    assert data.count(b"IDAT") >= 2 and len(data) > png.PNG_CHUNK_BYTES
    assert np.array_equal(np.asarray(decoded(data)), noise)


def test_the_same_picture_gives_the_same_bytes():
    pixels = np.random.default_rng(3).integers(0, 256, (40, 30, 4), dtype=np.uint8)
    assert png.png_bytes(pixels) == png.png_bytes(pixels.copy())


def test_a_non_contiguous_view_is_written_as_its_pixels():
    rgba = np.random.default_rng(5).integers(0, 256, (20, 30, 4), dtype=np.uint8)
    view = rgba[::2, 1::3, :3]
    assert np.array_equal(np.asarray(decoded(png.png_bytes(view))), view)


@pytest.mark.parametrize("pixels", [np.zeros((0, 5, 3), np.uint8), np.zeros((4, 4, 2), np.uint8),
                                    np.zeros((4, 4, 3), np.float32)])
def test_what_png_cannot_hold_is_refused(pixels):
    with pytest.raises(RenderError, match="cannot write a PNG"):
        png.png_bytes(pixels)

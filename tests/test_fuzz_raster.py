"""Property-based fuzzing of the rasteriser (renderer/stages/raster.py) on huge, infinite and
NaN device coordinates and depths: pixels written only inside the viewport, finite depths.

The default profile runs a moderate number of examples; ``HYPOTHESIS_PROFILE=long`` (see
conftest.py) runs 50 times as many.
"""
from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from fuzzing import fuzz
from vrender.renderer.stages import raster


# ================================================================== rasterising

device_coord = st.one_of(st.floats(-20, 40, allow_nan=False), st.integers(-4, 40).map(float),
                         st.integers(-80, 80).map(lambda k: k / 2),  # pixel centres, edges
                         st.sampled_from([1e300, -1e300, 1e9, -1e9, 2.0 ** 23, 1e-300,
                                          math.inf, -math.inf, math.nan]))
depth_value = st.one_of(st.floats(0, 1), st.sampled_from([0.0, 1.0, math.nan, 1e30, -1e30]))


@st.composite
def device_triangles(draw):
    n = draw(st.integers(1, 8))
    xyzw = np.array([[draw(device_coord), draw(device_coord), draw(depth_value),
                      draw(st.sampled_from([1.0, 0.5, 2.0, 1e-6]))] for _ in range(3 * n)])
    tri = np.arange(3 * n).reshape(n, 3)
    if draw(st.booleans()):
        tri[0, 2] = tri[0, 1]  # a repeated vertex
    return xyzw, tri


PAD = 8


def raster_padded(xyzw, tri, width, height, depth_test, bits, bary):
    """``rasterize`` with its kernel given buffers larger than the viewport, so that what
    it writes outside the width x height corner shows: the runner of the kernel's parts is
    wrapped for the call, each (height, width, ...) frame buffer handed to it swapped for a
    padded one, whatever the kernel's other arguments are. Returns the frame and the
    padding of each buffer."""
    runner = raster.over_parts
    margins = []

    def padded(kernel, parts, *args):
        args = list(args)
        swaps = []
        for i, a in enumerate(args):
            # the frame buffers: 32-bit arrays of the viewport's shape (the triangle and
            # vertex tables are 64-bit)
            if isinstance(a, np.ndarray) and a.ndim >= 2 and a.shape[:2] == (height, width) \
                    and a.dtype in (np.int32, np.float32):
                # a value no render writes around the viewport, which starts as handed over
                # (the kernel clears it itself, or it holds the depths to start from)
                fill = a.dtype.type(0x5A5A5A5A if a.dtype == np.int32 else 1234.5)
                big = np.full((height + PAD, width + PAD) + a.shape[2:], fill, a.dtype)
                big[:height, :width] = a
                swaps.append((a, big, fill))
                args[i] = big
        runner(kernel, parts, *args)
        for a, big, fill in swaps:
            a[...] = big[:height, :width]
            outside = np.ones(big.shape[:2], bool)
            outside[:height, :width] = False
            margins.append((big[outside], fill))

    raster.over_parts = padded
    try:
        frame = raster.rasterize(xyzw, tri, width, height, depth_test=depth_test,
                                 depth_bits=bits, want_bary=bary, threads=2)
    finally:
        raster.over_parts = runner
    return frame, margins


@fuzz(300)
@given(device_triangles(), st.integers(1, 24), st.integers(1, 24), st.booleans(),
       st.sampled_from([24, 32]), st.booleans())
def test_the_rasteriser_writes_only_inside_the_viewport(tris, width, height, depth_test,
                                                        bits, bary):
    xyzw, tri = tris
    frame, margins = raster_padded(xyzw, tri, width, height, depth_test, bits, bary)
    assert margins, "the kernel was not handed the frame buffers"
    for outside, fill in margins:
        assert np.all(outside == fill), "a pixel outside the viewport was written"
    seen = frame.tri_id
    assert seen.min() >= -1 and seen.max() < len(tri)
    # a pixel belongs to a triangle whose vertices are all finite, inside its bounding box
    for t in np.unique(seen[seen >= 0]):
        v = xyzw[tri[t]]
        assert np.isfinite(v).all()
        ys, xs = np.nonzero(seen == t)
        lo = np.clip(v[:, :2].min(axis=0), -2.0 ** 23, 2.0 ** 23)
        hi = np.clip(v[:, :2].max(axis=0), -2.0 ** 23, 2.0 ** 23)
        assert np.all(xs + 0.5 >= lo[0] - 0.01) and np.all(xs + 0.5 <= hi[0] + 0.01)
        assert np.all(ys + 0.5 >= lo[1] - 0.01) and np.all(ys + 0.5 <= hi[1] + 0.01)
    if bary:
        assert np.isfinite(frame.bary[seen >= 0]).all()


@fuzz(200)
@given(device_triangles(), st.sampled_from([24, 32]))
def test_rasterised_depths_are_finite_where_the_vertices_are(tris, bits):
    xyzw, tri = tris
    frame = raster.rasterize(xyzw, tri, 24, 24, depth_bits=bits, want_bary=True)
    hit = frame.tri_id >= 0
    if bits == 32:
        # a triangle's depth plane at its pixel centres, unless the depths are absurd
        sane = np.abs(np.nan_to_num(xyzw[:, 2], nan=1e30)) < 1e20
        ok = hit & sane[tri[np.maximum(frame.tri_id, 0)]].all(axis=-1)
        assert np.isfinite(frame.depth[ok]).all()
    else:
        assert frame.depth[hit].min(initial=0) >= 0
        assert frame.depth[hit].max(initial=0) <= (1 << 24) - 1

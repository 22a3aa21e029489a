"""Property-based fuzzing of homogeneous clipping (renderer/stages/clip.py) on huge and tiny
coordinates, coincident and collinear points, polygons exactly on a clip plane or through
the eye: no crash, no NaN out, every vertex inside the volume.

The default profile runs a moderate number of examples; ``HYPOTHESIS_PROFILE=long`` (see
conftest.py) runs 50 times as many.
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fuzzing import clip_batch, fuzz, shoelace
from vrender.renderer.stages import clip as clip_mod


# ================================================================== clipping

# values that sit exactly on clip planes, tiny and huge ones
plane_values = st.sampled_from([0.0, -0.0, 1.0, -1.0, 1e-300, -1e-300, 1e-150, 1e150,
                                -1e150, 0.5])
clip_coord = st.one_of(st.floats(-4, 4, allow_nan=False), plane_values,
                       st.floats(-1e12, 1e12, allow_nan=False))


@st.composite
def clip_polygons(draw):
    """Convex polygons in clip space: random ones, ones whose vertices sit on a plane
    (x = w, z = 0, z = w), through the eye (w = 0), collinear and with coincident points."""
    polys = []
    for _ in range(draw(st.integers(1, 6))):
        kind = draw(st.sampled_from(["random", "on-plane", "eye", "collinear", "coincident"]))
        n = draw(st.integers(3, 6))
        rows = np.array([[draw(clip_coord) for _ in range(4)] for _ in range(n)])
        if kind == "on-plane":
            p = draw(st.integers(0, 5))
            w = abs(rows[:, 3]) + 0.5
            rows[:, 3] = w
            if p < 4:
                rows[:, p // 2] = w if p % 2 else -w
            elif p == 4:
                rows[:, 2] = 0.0
            else:
                rows[:, 2] = w
        elif kind == "eye":
            rows[0] = 0.0
            rows[:, 3] = np.where(np.arange(n) % 2, -1.0, 1.0) * abs(rows[:, 3])
        elif kind == "collinear":
            t = np.linspace(0, 1, n)[:, None]
            rows = rows[0] + t * (rows[1] - rows[0])
        elif kind == "coincident":
            rows[1:3] = rows[0]
        polys.append(rows)
    return polys


@fuzz(300)
@given(clip_polygons(), st.sampled_from([clip_mod.ALL, clip_mod.NEAR | clip_mod.FAR,
                                         clip_mod.NEAR, clip_mod.SIDES]))
def test_clipping_adversarial_polygons_gives_finite_polygons_inside_the_volume(polygons,
                                                                                mask):
    batch = clip_batch(polygons)
    with np.errstate(all="raise"):
        out, stats = clip_mod.clip(batch, mask)
    used = out.xyzw[out.vert]
    assert np.isfinite(used).all()
    assert np.all(np.diff(out.start) >= 3)
    # in the input order, each input polygon at most once
    assert np.all(np.diff(out.face) > 0)
    d = used @ clip_mod.PLANES.T
    active = [(mask >> p) & 1 for p in range(6)]
    # a cut vertex is on its plane up to rounding relative to the polygon it was cut from
    source = np.array([np.abs(polygons[f]).max() for f in out.face])
    scale = np.repeat(source, np.diff(out.start))[:, None]
    assert np.all(d[:, np.array(active, bool)] >= -1e-12 * scale), "a vertex outside a plane"
    # the attributes (here the position itself) are interpolated with the position
    assert np.all(np.abs(out.attr[out.vert] - used) <= 1e-12 * scale)
    # polygons wholly inside are kept untouched
    inside = [i for i, p in enumerate(polygons)
              if np.all((p @ clip_mod.PLANES.T)[:, np.array(active, bool)] >= 0)]
    assert set(inside) <= set(out.face.tolist())


# ================================================================== what the fuzzing found

def test_clipping_a_star_that_crosses_every_side_many_times_stays_in_its_buffers():
    """A polygon that is not convex gains a vertex at every crossing, more than the one per
    plane of a convex one: the clipper's buffers grow instead of being overrun (which
    corrupted memory, and crashed a later, unrelated kernel)."""
    import shapely

    n = 16
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = np.where(np.arange(n) % 2, 0.2, 3.0)
    star = np.c_[r * np.cos(a), r * np.sin(a), np.full(n, 0.5), np.ones(n)]
    out, stats = clip_mod.clip(clip_batch([star]), clip_mod.ALL)
    assert stats["clipped"] == 1 and out.n_faces == 1
    kept = out.polygon(0)
    assert len(kept) > n + 7  # more than the room a convex polygon needs
    expected = shapely.Polygon(star[:, :2]).intersection(shapely.box(-1, -1, 1, 1)).area
    assert abs(shoelace(kept)) / 2 == pytest.approx(expected, rel=1e-12)

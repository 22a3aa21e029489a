"""Property-based fuzzing of back-face culling (renderer/stages/cull.py) on polygons as
clipping leaves them, either way round, with repeated vertices and edge-on.

The default profile runs a moderate number of examples; ``HYPOTHESIS_PROFILE=long`` (see
conftest.py) runs 50 times as many.
"""
from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from fuzzing import clip_batch, fuzz, shoelace
from vrender.renderer.stages import cull as cull_mod


# ================================================================== culling

npc_coord = st.one_of(st.floats(-2, 2, allow_nan=False), st.integers(-2, 2).map(float),
                      st.sampled_from([1e-300, -1e-300, 1e-160, 1e100, -1e100, 0.0]))


@st.composite
def npc_polygons(draw):
    """Convex polygons in NPC, as clipping leaves them: the hull of random points, either
    way round, sometimes with a repeated vertex, sometimes collinear (edge-on)."""
    from vrender.renderer.kernels.geometry import convex_hull_2d

    polys = []
    for _ in range(draw(st.integers(1, 8))):
        n = draw(st.integers(3, 7))
        xy = np.array([[draw(npc_coord), draw(npc_coord)] for _ in range(n)])
        kind = draw(st.sampled_from(["hull", "hull", "repeated", "collinear"]))
        if kind == "collinear":
            t = np.linspace(0, 1, n)[:, None]
            ring = xy[0] + t * (xy[1] - xy[0])
        else:
            hull = convex_hull_2d(xy)
            ring = xy[hull] if len(hull) >= 3 else xy[:3]
            if kind == "repeated":
                ring = np.vstack([ring[:1], ring])
        if draw(st.booleans()):
            ring = ring[::-1]
        rows = np.ones((len(ring), 4))
        rows[:, :2] = ring
        rows[:, 2] = draw(st.floats(0, 1))
        polys.append(rows)
    return polys


@fuzz(300)
@given(npc_polygons(), st.booleans())
def test_culling_keeps_the_front_faces_and_drops_the_edge_on_ones(polygons, back_faces):
    batch = clip_batch(polygons).replace(space="npc")
    out, stats = cull_mod.cull(batch, back_faces=back_faces)
    areas = cull_mod.signed_areas(batch)
    assert not np.isnan(areas).any()
    kept = set(out.face.tolist())
    for i, p in enumerate(polygons):
        a = shoelace(p)
        scale = np.abs(p[:, :2]).max() ** 2
        # slivers, and areas near the bottom of the double range, are a matter of rounding
        if abs(a) <= max(1e-9 * scale, 1e-290) or not np.isfinite(a) or \
                not np.isfinite(scale):
            continue  # the sign of a sliver is a matter of rounding
        assert (i in kept) == (a > 0 or not back_faces), (i, a)
    assert stats["culled"] == len(polygons) - len(kept)


@fuzz(150)
@given(npc_polygons())
def test_reversing_every_polygon_swaps_front_and_back(polygons):
    batch = clip_batch(polygons).replace(space="npc")
    flipped = clip_batch([p[::-1] for p in polygons]).replace(space="npc")
    front = set(cull_mod.cull(batch, True)[0].face.tolist())
    back = set(cull_mod.cull(flipped, True)[0].face.tolist())
    edge_on = set(range(len(polygons))) - set(cull_mod.cull(batch, False)[0].face.tolist())
    # slivers (area below rounding of their coordinates) may come out either way
    clear = {i for i, p in enumerate(polygons)
             if abs(shoelace(p)) > max(1e-9 * np.abs(p[:, :2]).max() ** 2, 1e-290)}
    assert not front & back & clear
    assert clear <= front | back | edge_on

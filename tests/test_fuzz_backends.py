"""Property-based fuzzing of the three hidden-surface backends: on scenes without ties
(SPEC §5) they see the same face at every pixel.

The default profile runs a moderate number of examples; ``HYPOTHESIS_PROFILE=long`` (see
conftest.py) runs 50 times as many.
"""
from __future__ import annotations

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st

from fuzzing import fuzz
from vrender.renderer.pipeline import RenderOptions, render
from vrender.renderer.model.scene import make_scene


# ================================================================== backends agree

def rotation(q):
    q = np.asarray(q, float)
    q = q / np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


@st.composite
def scenes_without_ties(draw):
    """Triangles in distinct parallel planes (nothing intersects, nothing is coplanar),
    turned and scaled as a whole; each triangle its own face."""
    n = draw(st.integers(2, 8))
    levels = draw(st.lists(st.integers(0, 12), min_size=n, max_size=n, unique=True))
    tris = []
    for level in levels:
        xy = np.array([[draw(st.floats(-1, 1)), draw(st.floats(-1, 1))] for _ in range(3)])
        area = (xy[1, 0] - xy[0, 0]) * (xy[2, 1] - xy[0, 1]) - \
            (xy[2, 0] - xy[0, 0]) * (xy[1, 1] - xy[0, 1])
        assume(abs(area) > 0.05)
        tris.append(np.c_[xy, np.full(3, level * 0.25)])
    q = [draw(st.floats(-1, 1)) for _ in range(4)]
    assume(np.linalg.norm(q) > 0.1)
    # in front of every standard perspective's eye (the nearest is 35 units from the origin)
    scale = draw(st.sampled_from([1.0, 1e-3, 10.0]))
    points = np.concatenate(tris) @ rotation(q).T * scale
    n_tri = len(tris)
    return make_scene("layers", points, np.arange(0, 3 * n_tri + 1, 3), np.arange(3 * n_tri))


PARALLEL_AND_PERSPECTIVE = ["isometric", "dimetric", "trimetric", "orthox", "orthoy",
                            "orthoz", "cabinet", "xCavalier", "onepoint", "twopoints",
                            "threepoints"]


@fuzz(40)
@given(scenes_without_ties(), st.sampled_from(PARALLEL_AND_PERSPECTIVE))
def test_the_three_backends_agree_on_scenes_without_ties(scene, view):
    """z-buffer, depth-sort and BSP see the same face at every pixel (SPEC §5): with no
    intersections and no coplanar faces the painter's order is the per-pixel order, and all
    three draw with the same rasteriser."""
    opts = dict(view=view, size=(48, 40), cull=False)
    seen = {hsr: render(scene, RenderOptions(hsr=hsr, **opts)).face_id
            for hsr in ("zbuffer", "depthsort", "bsp")}
    ref = seen["zbuffer"]
    for hsr in ("depthsort", "bsp"):
        differ = seen[hsr] != ref
        assert not differ.any(), f"{hsr} differs from zbuffer at {int(differ.sum())} pixels"

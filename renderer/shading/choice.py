"""The shading a render uses: the one asked for, or the one the scene implies."""
from __future__ import annotations

from ..enums import Shading


def choose_shading(scene, options) -> Shading:
    """The shading asked for, or for ``auto`` the one VRML implies (§10.7.3, SPEC §8): flat
    for plain polygons, Gouraud where the scene gives normals or colours per vertex or a
    crease angle is given."""
    if options.shading is not Shading.AUTO:
        return options.shading
    smooth = (scene.vertex_colors is not None or scene.vertex_normals is not None
              or options.crease is not None)
    return Shading.GOURAUD if smooth else Shading.FLAT

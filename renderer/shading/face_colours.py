"""Colours per face (a PLY's face red, green, blue, alpha; VRML's Color with colorPerVertex
FALSE, §10.5) through the pipeline as one (F, 4) array, ``Scene.face_colors``.

Flat shading reads a face's base colour from ``shade.face_base_colours``, which takes the
face's colour in place of its material's diffuse colour and opacity: a scan or a soup with
a million colours stays one array, with no material per colour. The renders that describe a
face by its material instead (smooth shading, which lights vertices by material; textured or
translucent faces; 3D outputs, which write materials) get the scene with one material per
distinct colour, the same picture and file by another route (``as_materials``, built once
per scene and kept in its cache).
"""
from __future__ import annotations

import numpy as np

from ..model.derived import derived
from ..model.scene import Scene

#: colours equal to this many decimals are one material in ``as_materials``
COLOUR_DECIMALS = 6


def readable(scene: Scene, options) -> Scene:
    """The scene as a render with ``options`` reads it: itself when it has no colours per
    face or the render reads them as they are (flat, opaque, untextured, a picture or a
    vector drawing), else ``as_materials(scene)``."""
    if scene.face_colors is None:
        return scene
    from ..enums import Need, Shading
    from .choice import choose_shading
    from .shade import OPAQUE_ALPHA

    native = (choose_shading(scene, options) is Shading.FLAT
              and _opaque(scene, OPAQUE_ALPHA)
              and options.exporter.needs is not Need.WORLD
              and all(m.texture is None for m in scene.materials))
    return scene if native else as_materials(scene)


@derived
def _opaque(scene: Scene, opaque_alpha: float) -> bool:
    """Whether every colour per face is opaque."""
    return bool(scene.face_colors[:, 3].min() >= opaque_alpha)


def as_materials(scene: Scene) -> Scene:
    """The scene with a material per distinct face colour (that colour as its diffuse
    colour, 1 - alpha as its transparency, its other fields from the face's material) and
    no colours per face."""
    if scene.face_colors is None:
        return scene
    return _as_materials(scene)


@derived
def _as_materials(scene: Scene) -> Scene:
    from dataclasses import replace

    # rounded as float32, as the colours are, so that equal colours of the file stay equal
    rounded = np.round(np.asarray(scene.face_colors, np.float32), COLOUR_DECIMALS)
    keys = np.column_stack([rounded, scene.face_material.astype(np.float32)])
    table, inverse = np.unique(keys, axis=0, return_inverse=True)
    materials = tuple(
        replace(scene.materials[int(row[4])], name=f"color{k}",
                diffuse=tuple(round(float(c), COLOUR_DECIMALS) for c in row[:3]),
                transparency=round(float(np.float32(1.0) - row[3]), COLOUR_DECIMALS))
        for k, row in enumerate(table))
    return scene.replace(materials=materials, face_colors=None,
                         face_material=inverse.reshape(-1).astype(np.int32))

"""VRML97 (.wrl, ISO/IEC 14772-1): the scene itself, with a Viewpoint of the chosen view (§10.7).

The file is strict VRML97 (``#VRML V2.0 utf8``, only VRML97 nodes and fields, so that strict
readers such as Coin3D load it): the scene graph of scenegraph.py in the classic encoding.
VRML97 has no parallel camera, so a parallel view is the distant, narrow Viewpoint of
camera.py that frames the same picture; ``--vrml-ortho`` puts X3D's exact OrthoViewpoint
before it (Castle-based browsers bind it, strict VRML97 readers refuse the file). Oblique
views and off-centre windows are the view's map baked into a top-level Transform.
"""
from __future__ import annotations

from .scenegraph import build, classic

HEADER = "#VRML V2.0 utf8\n"


def write(products, options, exporter) -> bytes:
    """The registry's entry point: the scene of the one product (a camera.SceneView)."""
    (view,) = products
    return (HEADER + "\n" + classic(build(view, strict_vrml97=True))).encode("utf-8")

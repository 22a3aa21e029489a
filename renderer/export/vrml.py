"""VRML97 (.wrl, ISO/IEC 14772-1): the scene itself, with a Viewpoint of the chosen view (§10.7).

The file is strict VRML97 (``#VRML V2.0 utf8``, only VRML97 nodes and fields, so that strict
readers such as Coin3D load it): the scene graph of scenegraph.py in the classic encoding.
VRML97 has no parallel camera, so a parallel view is the distant, narrow Viewpoint of
camera.py that frames the same picture; ``--vrml-ortho`` puts X3D's exact OrthoViewpoint
before it (Castle-based browsers bind it, strict VRML97 readers refuse the file). Oblique
views and off-centre windows are the view's map baked into a top-level Transform. Texture
images go into a folder beside the file (``output.WithFolder``), or with
``--embed-textures`` into the file as PixelTextures.
"""
from __future__ import annotations

from functools import partial

from .output import WithFolder
from .scenegraph import TextureImages, build, classic, edge_options, resolve

HEADER = "#VRML V2.0 utf8\n"


def write(products, options, exporter):
    """The registry's entry point: the scene of the one product (a camera.SceneView); the
    bytes of the file, or a WithFolder when texture images go beside it."""
    (view,) = products
    images = TextureImages()
    nodes = build(view, strict_vrml97=True, images=images,
                  edges=edge_options(options))
    if not images.entries or options.embed_textures:
        return text(nodes, None)
    return WithFolder(partial(text, nodes), images.files())


def text(nodes: list, folder: str | None) -> bytes:
    """The file of the tree, its textures in ``folder`` (None: in the file)."""
    return (HEADER + "\n" + classic(resolve(nodes, folder))).encode("utf-8")

"""X3D (ISO/IEC 19775): the scene of the VRML97 file with the exact OrthoViewpoint of a
parallel view, in the XML encoding (.x3d, ISO/IEC 19776-1) or the classic one (.x3dv,
ISO/IEC 19776-2).

The profile is Immersive (OrthoViewpoint is Navigation component level 3, part of it since
X3D 3.2). In XML, a node's field that holds a node is a child element whose default
containerField is that field's name (coord, color, material, texture, ...), so the tree of
scenegraph.py maps one to one: simple fields become attributes (MF values without their
brackets), nodes children, USE an element with only the USE attribute. Texture images are
placed as in vrml.py: files in a folder beside the file, or PixelTextures in it.
"""
from __future__ import annotations

from functools import partial
from xml.sax.saxutils import quoteattr

from .output import WithFolder
from .scenegraph import Node, TextureImages, build, classic, edge_options, resolve

VERSION = "3.3"
PROFILE = "Immersive"


def write(products, options, exporter):
    """The registry's entry point: the scene of the one product (a camera.SceneView) in
    the exporter's encoding (x3d: XML, x3dv: classic); the bytes of the file, or a
    WithFolder when texture images go beside it."""
    (view,) = products
    images = TextureImages()
    nodes = build(view, strict_vrml97=False, images=images,
                  edges=edge_options(options))
    encode = partial(text, nodes, exporter.name == "x3dv", view.scene.name)
    if not images.entries or options.embed_textures:
        return encode(None)
    return WithFolder(encode, images.files())


def text(nodes: list, classic_encoding: bool, title: str, folder: str | None) -> bytes:
    """The file of the tree, its textures in ``folder`` (None: in the file)."""
    nodes = resolve(nodes, folder)
    if classic_encoding:
        return (f"#X3D V{VERSION} utf8\nPROFILE {PROFILE}\n\n" + classic(nodes)).encode()
    return xml(nodes, title).encode("utf-8")


def xml(nodes: list, title: str) -> str:
    out = ['<?xml version="1.0" encoding="UTF-8"?>\n',
           f'<X3D profile="{PROFILE}" version="{VERSION}" '
           'xmlns:xsd="http://www.w3.org/2001/XMLSchema-instance" '
           f'xsd:noNamespaceSchemaLocation="http://www.web3d.org/specifications/x3d-{VERSION}.xsd">\n',
           f'<head><meta name="title" content={quoteattr(title)}/></head>\n<Scene>\n']
    for n in nodes:
        _element(n, out, 1)
    out.append("</Scene>\n</X3D>\n")
    return "".join(out)


def _attr_value(value: str) -> str:
    """An encoded classic field value as an XML attribute: MF brackets and commas dropped,
    a single SFString unquoted; MFString keeps its quotes."""
    v = value.strip()
    if v.startswith("[") and v.endswith("]"):
        v = v[1:-1].strip()
        if not v.startswith('"'):
            v = v.replace(",", "")
    elif v.startswith('"') and v.endswith('"'):
        v = v[1:-1].replace('\\"', '"').replace("\\\\", "\\")
    return quoteattr(" ".join(v.split()) if not v.startswith('"') else v)


def _element(n: Node, out: list, depth: int):
    pad = "  " * depth
    if n.use:
        out.append(f'{pad}<{n.kind} USE="{n.use}"/>\n')
        return
    attrs = [f' DEF="{n.name}"'] if n.name else []
    kids = []
    for fname, value in n.fields:
        if isinstance(value, Node):
            kids.append(value)
        elif isinstance(value, list):
            kids += value
        else:
            attrs.append(f" {fname}={_attr_value(value)}")
    if not kids:
        out.append(f"{pad}<{n.kind}{''.join(attrs)}/>\n")
        return
    out.append(f"{pad}<{n.kind}{''.join(attrs)}>\n")
    for child in kids:
        _element(child, out, depth + 1)
    out.append(f"{pad}</{n.kind}>\n")

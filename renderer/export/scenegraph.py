"""The scene as a VRML97 / X3D scene graph (§10.7), shared by the .wrl, .x3dv and .x3d writers.

``build`` turns a camera.SceneView into a tree of :class:`Node` (type, DEF name, fields in
order), which ``classic`` writes in the VRML97 / X3D classic encoding and x3d.py in XML:

    WorldInfo, NavigationInfo (headlight as asked), Background (the background colour),
    [OrthoViewpoint], Viewpoint (camera.camera: the view model's camera),
    Transform (the view's baked map, camera.py; left out when it is the identity) {
      the scene's lights and the options' (DirectionalLight, PointLight, SpotLight, VRML
      fields),
      one Transform per part (scene-graph node), holding one Shape per material:
        Appearance { Material, ImageTexture | PixelTexture, TextureTransform }
        IndexedFaceSet { coord (one Coordinate for the scene, DEF / USE), coordIndex,
          color + colorPerVertex TRUE (colours per vertex), normal + normalPerVertex TRUE
          (normals per vertex), texCoord, creaseAngle (flat: 0; Gouraud without normals:
          smooth everywhere, as the renderer averages them), solid (culled back faces) } }

Colours, normals and texture coordinates are per vertex of the one Coordinate, so the
faces' coordIndex indexes them too (no colorIndex / normalIndex needed: VRML97 uses coordIndex
when they are empty). Every texture image is one :class:`TextureImages` entry, its
ImageTexture DEF'd at its first use and USE'd after: ``resolve`` makes it a relative URL into
the folder of image files written beside the scene file (the image's own encoded bytes, a
JPEG staying a JPEG; a PNG of the image where the base colour factor was baked in), or,
for one self-contained file, a PixelTexture holding the image. The TextureTransform's fields
are the scene's, which already hold the inverse map (§10.7.6). Numbers are written with 7
significant digits (single precision, what browsers keep; normals 4), the same on every run.
"""
from __future__ import annotations

import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

#: creaseAngle of a mesh whose vertex normals are averaged over all its faces (Gouraud
#: without normals in the scene): larger than any angle between two faces
SMOOTH_CREASE = 3.1416

X3D_ONLY = frozenset({"OrthoViewpoint"})


@dataclass
class Node:
    """A node: ``kind`` (the node type), ``fields`` [(name, value)] where a value is a
    formatted text, a Node, or a list of Nodes; ``name`` its DEF name, ``use`` a DEF name
    to refer to instead."""

    kind: str
    fields: list = field(default_factory=list)
    name: str | None = None
    use: str | None = None


def num(x: float) -> str:
    """One number with 7 significant digits, no exponent for ordinary sizes."""
    x = float(x)
    return "0" if x == 0.0 else f"{x:.7g}"


def nums(values) -> str:
    return " ".join(num(v) for v in np.asarray(values, float).ravel())


#: significant digits of unit normals: a direction to about 1e-4 radians, whose light differs
#: by under 0.03 of an 8-bit level (and a quarter fewer characters than 7 digits)
NORMAL_DIGITS = 4


def vec_list(rows: np.ndarray, digits: int = 7) -> str:
    """An MF field of vectors: '[ x y z, x y z, ... ]'."""
    rows = np.asarray(rows, float)
    text = np.char.mod(f"%.{digits}g", rows)
    lines = [" ".join(r) for r in text.tolist()]
    return "[ " + ",\n".join(lines) + " ]"


def int_list(values: np.ndarray, per_line: int = 64) -> str:
    values = np.asarray(values).tolist()
    chunks = [" ".join(map(str, values[i:i + per_line]))
              for i in range(0, len(values), per_line)]
    return "[ " + "\n".join(chunks) + " ]"


def boolean(b: bool) -> str:
    return "TRUE" if b else "FALSE"


def string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def identifier(text: str, used: set) -> str:
    """A DEF name: letters, digits and '_', not starting with a digit, unique in ``used``."""
    name = re.sub(r"[^A-Za-z0-9_]", "_", text) or "_"
    if name[0].isdigit():
        name = "_" + name
    base, n = name, 1
    while name in used:
        n += 1
        name = f"{base}_{n}"
    used.add(name)
    return name


# ---- the tree -----------------------------------------------------------------------------

def build(view, strict_vrml97: bool, images: "TextureImages | None" = None,
          edges: tuple | None = None) -> list:
    """The top-level nodes of the file for ``view`` (a camera.SceneView); with
    ``strict_vrml97`` no X3D-only node is used unless ``view.vrml_ortho`` asks for it.
    The texture images are entered in ``images`` (the tree refers to them until
    ``resolve``). ``edges`` (RGB line colour, crease angle in degrees) adds the scene's
    crease and boundary edges as one IndexedLineSet (``edge_lines``)."""
    from ..stages.camera import camera

    images = TextureImages() if images is None else images
    scene = view.scene
    cam = camera(view)
    used: set = set()
    out = [Node("WorldInfo", [("title", string(scene.name))]),
           Node("NavigationInfo", [("headlight", boolean(view.headlight)),
                                   ("type", '[ "EXAMINE" "ANY" ]')])]
    if view.background[3] > 0:
        out.append(Node("Background", [("skyColor", f"[ {nums(view.background[:3])} ]")]))
    description = string(f"{cam.name} view")
    if cam.ortho is not None and (not strict_vrml97 or view.vrml_ortho):
        out.append(Node("OrthoViewpoint", [("position", nums(cam.ortho_position)),
                                           ("orientation", nums(cam.orientation)),
                                           ("fieldOfView", f"[ {nums(cam.ortho)} ]"),
                                           ("description", description)]))
    if cam.ortho is None or strict_vrml97:
        label = description if cam.ortho is None else string(
            f"{cam.name} view (a distant camera for the parallel projection)")
        out.append(Node("Viewpoint", [("position", nums(cam.position)),
                                      ("orientation", nums(cam.orientation)),
                                      ("fieldOfView", num(cam.field_of_view)),
                                      ("description", label)]))
    nearest = Nearest(scene, images)
    children = [_light(light) for light in view.lights] + _parts(view, used, nearest)
    if edges is not None:
        children += _edge_shape(scene, *edges, used)
    if nearest.notes:
        from .vector import ApproximationWarning

        warnings.warn(f"{'VRML' if strict_vrml97 else 'X3D'}: the nearest of VRML's "
                      "material model is written for " + "; ".join(nearest.notes),
                      ApproximationWarning, stacklevel=3)
    if cam.transform is None:
        out += children
    else:
        t = cam.transform
        out.append(Node("Transform", [("center", nums(t.center)),
                                      ("rotation", nums(t.rotation)),
                                      ("scale", nums(t.scale)),
                                      ("scaleOrientation", nums(t.scale_orientation)),
                                      ("children", children)], name="View"))
    return out


def _light(light) -> Node:
    fields = [("on", boolean(light.on)), ("intensity", num(light.intensity)),
              ("ambientIntensity", num(light.ambient_intensity)),
              ("color", nums(light.color))]
    if light.kind == "directional":
        return Node("DirectionalLight", fields + [("direction", nums(light.direction))])
    fields += [("location", nums(light.location)), ("radius", num(light.radius)),
               ("attenuation", nums(light.attenuation))]
    if light.kind == "point":
        return Node("PointLight", fields)
    return Node("SpotLight", fields + [("direction", nums(light.direction)),
                                       ("beamWidth", num(light.beam_width)),
                                       ("cutOffAngle", num(light.cut_off_angle))])


def _parts(view, used: set, nearest: "Nearest") -> list:
    from ..enums import Shading

    scene = view.scene
    shared = {}   # the per-vertex nodes, DEF'd at their first use
    vertex_nodes = {"coord": ("Coordinate", "point", scene.positions)}
    if scene.vertex_colors is not None:
        vertex_nodes["color"] = ("Color", "color", nearest.vertex_colours())
    if scene.vertex_normals is not None:
        vertex_nodes["normal"] = ("Normal", "vector", scene.vertex_normals)
    materials: dict = {}
    ps = scene.part_start
    parts = []
    gouraud = view.shading is Shading.GOURAUD
    for p in range(len(ps) - 1):
        faces = np.arange(ps[p], ps[p + 1])
        shapes = []
        for m in np.unique(scene.face_material[faces]):
            mat = scene.materials[int(m)]
            mine = faces[scene.face_material[faces] == m]
            geometry = []
            names = ["coord"] + [k for k in ("color", "normal") if k in vertex_nodes]
            tex = mat.texture
            uv_node = None
            if scene.uv is not None:
                uv_node = nearest.texture_coordinates(0 if tex is None else tex.uv_set,
                                                      None if tex is None else tex.transform)
            for fname in names + (["texCoord"] if uv_node is not None else []):
                if fname == "texCoord":
                    key, (kind, inner, data) = uv_node
                else:
                    key, (kind, inner, data) = fname, vertex_nodes[fname]
                if key in shared:
                    geometry.append((fname, Node(kind, use=shared[key])))
                else:
                    shared[key] = identifier(kind, used)
                    digits = NORMAL_DIGITS if kind == "Normal" else 7
                    geometry.append((fname, Node(kind, [(inner, vec_list(data, digits))],
                                                 name=shared[key])))
            geometry.append(("coordIndex", int_list(_coord_index(scene, mine))))
            if scene.vertex_colors is not None:
                geometry.append(("colorPerVertex", "TRUE"))
            if scene.vertex_normals is not None:
                geometry.append(("normalPerVertex", "TRUE"))
            elif gouraud:
                geometry.append(("creaseAngle", num(SMOOTH_CREASE)))
            solid = view.cull_back or (mat.single_sided and view.cull_single_sided)
            geometry.append(("solid", boolean(solid)))
            shapes.append(Node("Shape", [("appearance", _appearance(scene, int(m), materials,
                                                                    used, nearest)),
                                         ("geometry", Node("IndexedFaceSet", geometry))]))
        name = scene.part_names[p] if p < len(scene.part_names) else f"part{p}"
        parts.append(Node("Transform", [("children", shapes)], name=identifier(name, used)))
    return parts


def edge_options(options) -> tuple | None:
    """(line colour, crease angle) when the options ask for edge lines (``--edges``; off
    by default in a 3D file, whose browser shades the surfaces itself)."""
    if getattr(options, "edges", None) is not True:
        return None
    from ..shading.normals import DEFAULT_CREASE_DEGREES

    crease = options.crease if options.crease is not None else DEFAULT_CREASE_DEGREES
    return tuple(options.line_color[:3]), float(crease)


def edge_lines(scene, crease_degrees: float) -> np.ndarray:
    """(E, 2) vertex indices of the scene's crease and boundary edges: an edge (its ends
    matched by position) of one face only (a boundary), of two faces whose normals differ
    by more than ``crease_degrees`` (a crease), or of more than two; in the order of their
    first corner. A 3D browser hides them itself, so they are the lines an outline of the
    PNG draws from every side."""
    from ..kernels.geometry import coincident_ids
    from ..shading.normals import ANGLE_TOLERANCE

    ps, pv = scene.poly_start, scene.poly_vert
    if len(pv) == 0:
        return np.zeros((0, 2), np.int64)
    ids, _ = coincident_ids(scene.positions)
    sizes = np.diff(ps)
    face = np.repeat(np.arange(len(sizes)), sizes)
    nxt = np.arange(len(pv)) + 1
    nxt[ps[1:] - 1] = ps[:-1]          # each face's last corner joins its first
    a, b = ids[pv], ids[pv[nxt]]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    keep = lo != hi
    corner = np.flatnonzero(keep)
    order = corner[np.lexsort((corner, hi[corner], lo[corner]))]
    key_lo, key_hi = lo[order], hi[order]
    first = np.ones(len(order), bool)
    first[1:] = (key_lo[1:] != key_lo[:-1]) | (key_hi[1:] != key_hi[:-1])
    group = np.cumsum(first) - 1
    count = np.bincount(group)
    head = order[first]
    draw = count != 2
    pairs = np.flatnonzero(count == 2)
    if len(pairs):
        starts = np.flatnonzero(first)[pairs]
        unit = scene.unit_normals()
        f, g = face[order[starts]], face[order[starts + 1]]
        cos = np.einsum("ij,ij->i", unit[f], unit[g])
        limit = np.cos(np.radians(crease_degrees) + ANGLE_TOLERANCE)
        draw[pairs] = cos < limit
    head = np.sort(head[draw])
    return np.column_stack([pv[head], pv[nxt[head]]]).astype(np.int64)


def _edge_shape(scene, rgb, crease_degrees: float, used: set) -> list:
    """A Transform holding the Shape of the edge lines (unlit: the line colour is the
    Material's emissiveColor, as VRML draws lines), or nothing when there are none."""
    lines = edge_lines(scene, crease_degrees)
    if not len(lines):
        return []
    index = np.column_stack([lines, np.full(len(lines), -1)]).ravel()
    appearance = Node("Appearance", [("material", Node("Material", [
        ("diffuseColor", "0 0 0"), ("emissiveColor", nums(rgb))]))])
    shape = Node("Shape", [("appearance", appearance), ("geometry", Node("IndexedLineSet", [
        ("coord", Node("Coordinate", use="Coordinate")),
        ("coordIndex", int_list(index))]))])
    return [Node("Transform", [("children", [shape])], name=identifier("Edges", used))]


def _coord_index(scene, faces: np.ndarray) -> np.ndarray:
    """The faces' vertex indices, each face closed by -1."""
    starts, ends = scene.poly_start[faces], scene.poly_start[faces + 1]
    sizes = ends - starts
    take = np.repeat(starts, sizes) + np.arange(int(sizes.sum())) - np.repeat(
        np.cumsum(sizes) - sizes, sizes)
    out = np.full(int(sizes.sum()) + len(faces), -1, np.int64)
    slots = np.arange(len(take)) + np.repeat(np.arange(len(faces)), sizes)
    out[slots] = scene.poly_vert[take]
    return out


def _appearance(scene, m: int, materials: dict, used: set, nearest: "Nearest") -> Node:
    if m in materials:
        return Node("Appearance", use=materials[m])
    mat = scene.materials[m]
    v = nearest.material(mat)
    fields = [("material", Node("Material", [
        ("diffuseColor", nums(v["diffuse"])), ("ambientIntensity", num(mat.ambient_intensity)),
        ("specularColor", nums(v["specular"])), ("emissiveColor", nums(v["emissive"])),
        ("shininess", num(mat.shininess)), ("transparency", num(v["transparency"]))]))]
    tex = mat.texture
    if tex is not None:
        fields.append(("texture", nearest.texture_node(mat, used)))
        if tex.transform is not None and tex.transform.matrix is None:
            tt = tex.transform
            fields.append(("textureTransform", Node("TextureTransform", [
                ("center", nums(tt.center)), ("rotation", num(tt.rotation)),
                ("scale", nums(tt.scale)), ("translation", nums(tt.translation))])))
    materials[m] = identifier(mat.name, used)
    return Node("Appearance", fields, name=materials[m])


class Nearest:
    """What the scene's materials become in VRML's model, and what that leaves out.

    VRML's colours are the display's, and its Material has one opacity, no alpha test, no
    unlit or emissive texture; its texture replaces the diffuse colour and the vertex
    colours. So for a glTF scene (``modulate`` materials, colours in linear light): colours
    are sRGB-encoded; the base colour factor is baked into the texture (a PNG of its own) and
    into the vertex colours; an OPAQUE texture loses its alpha, a MASK one keeps it (VRML
    blends it); an unlit material is its base colour as the emissive colour (no diffuse, no
    highlight; a textured one stays lit); an emissive texture's mean colour multiplies the
    emissive colour; MIRRORED_REPEAT is written as repeat; a texture transform VRML's four
    fields cannot express is applied to the texture coordinates. ``notes`` collects what was
    written approximately, for one warning.
    """

    def __init__(self, scene, images: "TextureImages"):
        self.scene = scene
        self.images = images
        self._texture_nodes: dict = {}
        self.notes: list = []
        self._images: dict = {}
        self._uv: dict = {}

    def note(self, text: str) -> None:
        if text not in self.notes:
            self.notes.append(text)

    def _colour(self, c) -> np.ndarray:
        c = np.clip(np.asarray(c, np.float64), 0.0, 1.0)
        if self.scene.linear:
            from ..kernels.srgb import encode

            return encode(c)
        return c

    def material(self, mat) -> dict:
        diffuse, specular = self._colour(mat.diffuse), self._colour(mat.specular)
        emissive = self._colour(mat.emissive)
        transparency = mat.transparency if mat.alpha_mode == "BLEND" else 0.0
        if mat.emissive_texture is not None:
            from ..shading.texture import mip_levels

            mean = mip_levels(mat.emissive_texture.image, self.scene.linear)[-1][0, 0, :3]
            emissive = self._colour(np.asarray(mat.emissive) * mean)
            self.note("emissive textures as their mean colour")
        if mat.unlit:
            emissive, specular = diffuse, np.zeros(3)
            diffuse = np.zeros(3) if mat.texture is None else diffuse
            self.note("unlit materials as emissive colours" + (
                " (textured ones stay lit)" if mat.texture is not None else ""))
        if mat.alpha_mode == "MASK":
            self.note("alpha masks (MASK) as blended transparency")
        return {"diffuse": diffuse, "specular": specular, "emissive": emissive,
                "transparency": transparency}

    def texture_image(self, mat) -> np.ndarray:
        """The image VRML's texture should hold: the texture's own, or with the base colour
        factor baked in (VRML's texture replaces the diffuse colour) and, for OPAQUE, an
        opaque alpha."""
        tex = mat.texture
        if tex.mirror_s or tex.mirror_t:
            self.note("MIRRORED_REPEAT as repeat")
        if not mat.modulate:
            return tex.image
        key = (id(tex.image), mat.diffuse, mat.alpha_mode)
        if key not in self._images:
            image = tex.image
            factor = np.asarray(mat.diffuse, np.float64)
            opaque = mat.alpha_mode == "OPAQUE" and (image[..., 3] < 255).any()
            if not np.allclose(factor, 1.0) or opaque:
                from ..kernels.srgb import decode, encode

                rgb = image[..., :3] / 255.0
                rgb = encode(decode(rgb) * factor) if self.scene.linear else rgb * factor
                image = np.empty_like(tex.image)
                image[..., :3] = np.clip(np.rint(rgb * 255.0), 0, 255)
                image[..., 3] = 255 if opaque else tex.image[..., 3]
            self._images[key] = image
        if self.scene.vertex_colors is not None:
            self.note("vertex colours under a texture left out (VRML's texture replaces "
                      "them)")
        return self._images[key]

    def texture_node(self, mat, used: set) -> Node:
        """The ImageTexture of a material's texture: DEF'd at the first use of its image
        with its wrap modes, USE'd after."""
        tex = mat.texture
        image = self.texture_image(mat)
        wrap = [("repeatS", boolean(tex.repeat_s)), ("repeatT", boolean(tex.repeat_t))]
        key = (id(image), tex.repeat_s, tex.repeat_t)
        if key in self._texture_nodes:
            return Node("ImageTexture", use=self._texture_nodes[key])
        entry = self.images.add(image, tex.encoded if image is tex.image else None, tex.url,
                                mat.name)
        name = identifier(Path(entry.name).stem + "_texture", used)
        self._texture_nodes[key] = name
        return Node("ImageTexture", [("url", entry)] + wrap, name=name)

    def vertex_colours(self) -> np.ndarray:
        """(V, 3) the Color node's colours: the scene's, times the diffuse colour of the
        vertex's material where it modulates, sRGB-encoded for a scene in linear light."""
        scene = self.scene
        rgb = np.asarray(scene.vertex_colors[:, :3], np.float64)
        modulate = np.array([m.modulate for m in scene.materials], bool)
        if modulate.any():
            vm = np.zeros(scene.n_vertices, np.int64)
            vm[scene.poly_vert] = np.repeat(scene.face_material, scene.face_sizes)
            diffuse = np.array([m.diffuse for m in scene.materials], np.float64)
            rgb = np.where(modulate[vm][:, None], rgb * diffuse[vm], rgb)
        return self._colour(rgb)

    def texture_coordinates(self, uv_set: int, transform):
        """(DEF key, (node type, field, values)) of the texture coordinates of a set, moved
        by a texture transform that VRML's fields cannot express."""
        uv = self.scene.uv
        n_sets = uv.shape[1] // 2
        k = min(uv_set, n_sets - 1)
        matrix = None if transform is None else transform.matrix
        key = ("texCoord", k, matrix)
        if key not in self._uv:
            values = uv[:, 2 * k:2 * k + 2]
            if matrix is not None:
                a = np.asarray(matrix, np.float64).reshape(2, 3)
                values = values @ a[:, :2].T + a[:, 2]
                self.note("texture transforms beyond VRML's fields applied to the texture "
                          "coordinates")
            self._uv[key] = (key, ("TextureCoordinate", "point", values))
        return self._uv[key]


#: what an encoded image's first bytes say it is: its file extension
_SIGNATURES = ((b"\xff\xd8\xff", ".jpg"), (b"\x89PNG\r\n\x1a\n", ".png"), (b"GIF8", ".gif"),
               (b"BM", ".bmp"))


def _extension(data: bytes) -> str | None:
    for head, ext in _SIGNATURES:
        if data.startswith(head):
            return ext
    if data[:4] == b"RIFF" and data[8:12] == b"WEBP":
        return ".webp"
    return None


@dataclass(eq=False)
class ImageFile:
    """One texture image of the file: ``name`` its file name in the texture folder,
    ``data`` the file's bytes, ``image`` the decoded (h, w, 4) RGBA (for a PixelTexture)."""

    name: str
    data: bytes
    image: np.ndarray = field(repr=False)


class TextureImages:
    """The texture images of a scene file, each once: the same encoded bytes (or, for an
    image made here, the same array) are one file."""

    def __init__(self):
        self.entries: list = []
        self._by_key: dict = {}
        self._names: set = set()

    def add(self, image: np.ndarray, encoded: bytes | None, url: str | None,
            material: str) -> ImageFile:
        """The entry of an image: its original bytes when it has them and a browser reads
        their format, else a PNG of the image."""
        ext = _extension(encoded) if encoded else None
        if ext is None:
            encoded = None
        import hashlib

        key = hashlib.sha256(encoded).hexdigest() if encoded is not None else id(image)
        if key in self._by_key:
            return self._by_key[key]
        if encoded is None:
            import io

            from PIL import Image

            buf = io.BytesIO()
            Image.fromarray(np.ascontiguousarray(image, np.uint8), "RGBA").save(buf, "PNG")
            encoded, ext = buf.getvalue(), ".png"
        stem = re.sub(r"[^A-Za-z0-9_.-]", "_", Path(url).stem if url else material) or "texture"
        name, n = stem + ext, 1
        while name.lower() in self._names:
            n += 1
            name = f"{stem}_{n}{ext}"
        self._names.add(name.lower())
        entry = ImageFile(name, encoded, image)
        self.entries.append(entry)
        self._by_key[key] = entry
        return entry

    def files(self) -> dict:
        """{file name: bytes} of the texture folder."""
        return {e.name: e.data for e in self.entries}


def resolve(nodes: list, folder: str | None) -> list:
    """The tree with its texture images placed: each ImageTexture's url names its file
    in ``folder`` (a URL relative to the scene file), or with ``folder`` None each becomes
    a PixelTexture holding its image (one self-contained file)."""
    from urllib.parse import quote

    def place(n: Node) -> Node:
        if n.kind == "ImageTexture" and n.use and folder is None:
            return Node("PixelTexture", use=n.use)
        fields = []
        kind = n.kind
        for fname, value in n.fields:
            if isinstance(value, ImageFile):
                if folder is None:
                    kind, fname, value = "PixelTexture", "image", _sfimage(value.image)
                else:
                    value = f"[ {string(quote(folder) + '/' + quote(value.name))} ]"
            elif isinstance(value, Node):
                value = place(value)
            elif isinstance(value, list):
                value = [place(v) for v in value]
            fields.append((fname, value))
        return Node(kind, fields, name=n.name, use=n.use)

    return [place(n) for n in nodes]


def _sfimage(image: np.ndarray) -> str:
    """An SFImage: width, height, 4 components, then the pixels from the bottom row up."""
    h, w = image.shape[:2]
    rgba = np.ascontiguousarray(image[::-1], np.uint8).reshape(-1, 4).astype(np.uint32)
    packed = (rgba[:, 0] << 24) | (rgba[:, 1] << 16) | (rgba[:, 2] << 8) | rgba[:, 3]
    hexes = [f"0x{v:08X}" for v in packed.tolist()]
    rows = [" ".join(hexes[i:i + w]) for i in range(0, len(hexes), w)]
    return f"{w} {h} 4\n" + "\n".join(rows)


# ---- the classic encoding -----------------------------------------------------------------

def classic(nodes: list) -> str:
    """The nodes in the VRML97 / X3D classic encoding."""
    out: list = []
    for n in nodes:
        _classic_node(n, out, 0)
        out.append("\n")
    return "".join(out)


def _classic_node(n: Node, out: list, depth: int):
    if n.use:
        out.append(f"USE {n.use}")
        return
    pad = "  " * (depth + 1)
    out.append(f"DEF {n.name} {n.kind} {{\n" if n.name else f"{n.kind} {{\n")
    for fname, value in n.fields:
        out.append(f"{pad}{fname} ")
        if isinstance(value, Node):
            _classic_node(value, out, depth + 1)
        elif isinstance(value, list):
            out.append("[\n")
            for child in value:
                out.append(pad + "  ")
                _classic_node(child, out, depth + 2)
                out.append("\n")
            out.append(f"{pad}]")
        else:
            out.append(value)
        out.append("\n")
    out.append("  " * depth + "}")


def uses_x3d_only(nodes: list) -> bool:
    """Whether any node of the tree is X3D-only (not VRML97)."""
    stack = list(nodes)
    while stack:
        n = stack.pop()
        if n.kind in X3D_ONLY:
            return True
        for _, v in n.fields:
            if isinstance(v, Node):
                stack.append(v)
            elif isinstance(v, list):
                stack += v
    return False

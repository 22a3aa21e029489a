"""glTF 2.0 materials onto VRML97's Material and ImageTexture (§10.7.1-10.7.4), grown where
VRML's model cannot hold glTF's.

What glTF says and the scene model holds as it is (``scene.Material``, ``scene.Texture``):

- base colour = baseColorFactor x baseColorTexture x COLOR_0 (``modulate``: the factor is
  the diffuse colour, the texture and the vertex colours multiply it), in linear light: the
  factors are linear, the textures sRGB-encoded (the atlas decodes them), and the picture is
  encoded at the end (``Scene.linear``);
- alphaMode OPAQUE, MASK with alphaCutoff (default 0.5) or BLEND; the factor's alpha is
  1 - transparency, and the texture's and COLOR_0's alpha multiply it;
- emissive = emissiveFactor x emissiveTexture (times KHR_materials_emissive_strength);
- doubleSided false: back faces culled (``single_sided``);
- KHR_materials_unlit: the base colour as it is, without lighting;
- every texture's sampler (wrapS / wrapT: REPEAT, CLAMP_TO_EDGE, MIRRORED_REPEAT; magFilter
  and minFilter, with mipmaps), its texCoord set and KHR_texture_transform (with its texCoord
  override) as a TextureTransform in our texture coordinates (v up).

What it approximates, in VRML's model (there is no environment for a metal to reflect, and a
Phong highlight instead of a microfacet lobe):

- diffuseColor = baseColor x (1 - metallic / 2): a metal keeps half of its colour as diffuse,
  since there is nothing around it to reflect (glTF's own diffuse would be black);
- specularColor = mix(0.04, baseColor, metallic) x (1 - roughness): the reflectance at normal
  incidence, dimmed as the surface roughens (a rough surface has no highlight to speak of);
- shininess = (1 - roughness)^2 (VRML's exponent 128 x shininess: a polished surface gets the
  narrow highlight of a metal, a rough one none);
- a metallicRoughnessTexture multiplies metallicFactor and roughnessFactor by the mean of its
  blue and green channels (it is not sampled per pixel);
- KHR_materials_pbrSpecularGlossiness: diffuse factor and texture as the base colour,
  specularFactor as the specular colour, glossiness as the shininess.

What it leaves out, each named in the material's ``approximated`` (``render info``) and in
one warning per file: normal and occlusion textures, the other material extensions
(clearcoat, transmission, volume, sheen, specular, ior, iridescence, anisotropy, ...), and
textures in formats there is no decoder for here (KTX2 / Basis Universal without a PNG or
JPEG fallback).
"""
from __future__ import annotations

import base64
import io
import json
import math
import urllib.parse
import warnings
from pathlib import Path

import numpy as np

from ..model.scene import Material, SceneWarning, Texture, TextureTransform
from .gltf_accessors import element, is_index

REPEAT, CLAMP_TO_EDGE, MIRRORED_REPEAT = 10497, 33071, 33648
MAG_FILTERS = {9728: "nearest", 9729: "linear"}
MIN_FILTERS = {9728: "nearest", 9729: "linear", 9984: "nearest_mipmap_nearest",
               9985: "linear_mipmap_nearest", 9986: "nearest_mipmap_linear",
               9987: "linear_mipmap_linear"}
#: glTF's reflectance of a dielectric at normal incidence
DIELECTRIC_F0 = 0.04
#: material textures VRML's model has no place for
LEFT_OUT_TEXTURES = ("normalTexture", "occlusionTexture")
#: extensions of a material that are read here (the rest are named as left out)
MATERIAL_EXTENSIONS = ("KHR_materials_unlit", "KHR_materials_emissive_strength",
                       "KHR_materials_pbrSpecularGlossiness")
#: extensions of a texture whose image takes the place of ``source`` (decoded by Pillow)
IMAGE_EXTENSIONS = ("EXT_texture_webp",)


def pbr_fields(base_rgb, metallic: float, roughness: float) -> dict:
    """Material keyword fields (diffuse, specular, shininess) of glTF's metallic-roughness
    model with this base colour and these factors, approximated as the module says."""
    metallic = min(max(float(metallic), 0.0), 1.0)
    roughness = min(max(float(roughness), 0.0), 1.0)
    base = np.clip(np.asarray(base_rgb, np.float64)[:3], 0.0, 1.0)
    diffuse = base * (1.0 - 0.5 * metallic)
    specular = (DIELECTRIC_F0 * (1.0 - metallic) + base * metallic) * (1.0 - roughness)
    return {"diffuse": tuple(round(float(c), 6) for c in diffuse),
            "specular": tuple(round(float(c), 6) for c in specular),
            "shininess": round((1.0 - roughness) ** 2, 6)}


def vrml_fields(mat, rgba: np.ndarray) -> dict:
    """``pbr_fields`` of a trimesh PBR material (``vrender.load`` of a trimesh object)."""
    metallic = getattr(mat, "metallicFactor", None)
    roughness = getattr(mat, "roughnessFactor", None)
    metallic = 1.0 if metallic is None else float(metallic)
    roughness = 1.0 if roughness is None else float(roughness)
    mr = getattr(mat, "metallicRoughnessTexture", None)
    if mr is not None:
        try:
            arr = np.asarray(mr.convert("RGB"), np.float64) / 255.0
            roughness *= float(arr[..., 1].mean())
            metallic *= float(arr[..., 2].mean())
        except Exception:  # an unreadable texture leaves the factors as they are
            pass
    return pbr_fields(rgba[:3], metallic, roughness)


def wrap_modes(info: dict | None, where) -> tuple:
    """(repeat_s, repeat_t) of a sampler's ``wrap`` pair for a trimesh material, which keeps
    no mirroring: MIRRORED_REPEAT is repeated there, with a warning."""
    if info is None:
        return True, True
    out = []
    for mode in info["wrap"]:
        if mode == MIRRORED_REPEAT:
            warnings.warn(f"{where}: a texture sampler asks for MIRRORED_REPEAT, rendered as "
                          "REPEAT", SceneWarning, stacklevel=6)
        out.append(mode != CLAMP_TO_EDGE)
    return tuple(out)


def texture_transform(info: dict | None) -> TextureTransform | None:
    """``khr_texture_transform`` of a material info's ``transform``."""
    return khr_texture_transform(None if info is None else info.get("transform"))


def khr_texture_transform(ext: dict | None) -> TextureTransform | None:
    """KHR_texture_transform as a TextureTransform on our texture coordinates (v up):
    VRML's fields when the map is a scale after a rotation, else its matrix."""
    if not ext:
        return None
    ox, oy = (list(ext.get("offset", (0.0, 0.0))) + [0.0, 0.0])[:2]
    r = float(ext.get("rotation", 0.0))
    sx, sy = (list(ext.get("scale", (1.0, 1.0))) + [1.0, 1.0])[:2]
    c, s = math.cos(r), math.sin(r)
    # glTF: uv' = T(offset) R(rotation) S(scale) uv, R = [[c, s], [-s, c]], v down
    khr = np.array([[1, 0, ox], [0, 1, oy], [0, 0, 1]], float) @ np.array(
        [[c, s, 0], [-s, c, 0], [0, 0, 1]]) @ np.diag([float(sx), float(sy), 1.0])
    flip = np.array([[1.0, 0, 0], [0, -1.0, 1.0], [0, 0, 1.0]])
    m = flip @ khr @ flip
    if not np.isfinite(m).all():
        raise ValueError("KHR_texture_transform has a value that is not a finite number")
    a, b = m[:2, :2], m[:2, 2]
    r0, r1 = a[0], a[1]
    n0, n1 = float(np.linalg.norm(r0)), float(np.linalg.norm(r1))
    if n0 > 0 and n1 > 0 and abs(float(r0 @ r1)) <= 1e-12 * n0 * n1:
        # a = S R(theta): row 0 = sx (cos, -sin), row 1 = sy (sin, cos)
        theta = math.atan2(-r0[1], r0[0])
        sy2 = n1 if (r1 @ np.array([math.sin(theta), math.cos(theta)])) > 0 else -n1
        t = np.linalg.solve(a, b)
        return TextureTransform(center=(0.0, 0.0), rotation=theta, scale=(n0, sy2),
                                translation=(float(t[0]), float(t[1])))
    return TextureTransform(matrix=tuple(float(x) for x in m[:2].reshape(-1)))


def _number(value, default: float, what: str) -> float:
    if value is None:
        return default
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise ValueError(f"{what} is {value!r}, not a number")
    return float(value)


def _colour(value, default, n: int, what: str) -> np.ndarray:
    if value is None:
        return np.asarray(default, np.float64)
    if not isinstance(value, list) or len(value) != n:
        raise ValueError(f"{what} is {value!r}, not {n} numbers")
    return np.array([_number(v, 0.0, what) for v in value], np.float64)


class Images:
    """The document's images decoded to (h, w, 4) uint8 RGBA on first use, and the file
    each came from (None for one inside the file: a buffer view or a data URI).

    view_bytes : a function of a buffer view index returning (bytes, stride), the
    accessors' (``gltf_accessors.Accessors.view_bytes``); folder : where relative URIs
    are (already checked to stay inside it).
    """

    def __init__(self, doc: dict, view_bytes, folder: Path, where):
        self.images = doc.get("images") or []
        self.view_bytes = view_bytes
        self.folder = folder
        self.where = where
        self._decoded: dict = {}

    def get(self, i):
        """(RGBA array, url, the encoded bytes) of image i, or (None, None, None) when it
        cannot be read (with a warning, once)."""
        if i in self._decoded:
            return self._decoded[i]
        out = (None, None, None)
        try:
            image = element(self.images, i, "image", f"image {i!r} does not exist", ValueError)
            uri, url = image.get("uri"), None
            if isinstance(uri, str) and uri.startswith("data:"):
                head, _, body = uri.partition(",")
                data = base64.b64decode(body) if head.endswith(";base64") else \
                    urllib.parse.unquote_to_bytes(body)
            elif isinstance(uri, str):
                target = self.folder / urllib.parse.unquote(urllib.parse.urlsplit(uri).path)
                if not target.is_file():
                    self._decoded[i] = out  # already said when the URIs were checked
                    return out
                data, url = target.read_bytes(), str(target.resolve())
            else:
                data = bytes(self.view_bytes(image.get("bufferView"))[0])
            from PIL import Image

            with Image.open(io.BytesIO(data)) as im:
                rgba = np.ascontiguousarray(np.asarray(im.convert("RGBA"), np.uint8))
            out = (rgba, url, data)
        except Exception as exc:
            text = " ".join(str(exc).split()) or type(exc).__name__
            warnings.warn(f"{self.where}: image {i} unreadable ({text[:160]}); rendering "
                          "without it", SceneWarning, stacklevel=2)
        self._decoded[i] = out
        return out


class Materials:
    """The document's materials as scene Materials, each made once (``get``), and the
    textures they share (one Texture per image, sampler, set and transform)."""

    def __init__(self, doc: dict, images: Images, where):
        self.doc = doc
        self.materials = doc.get("materials") or []
        self.textures = doc.get("textures") or []
        self.samplers = doc.get("samplers") or []
        self.images = images
        self.where = where
        self._made: dict = {}
        self._textures: dict = {}

    def get(self, index) -> Material:
        """Material ``index`` (None: glTF's default material, a white rough metal)."""
        if index not in self._made:
            if index is None:
                self._made[index] = self._material({}, "default")
            else:
                m = element(self.materials, index, "material",
                            f"material {index!r} does not exist (there are "
                            f"{len(self.materials)})", ValueError)
                name = m.get("name")
                self._made[index] = self._material(
                    m, str(name) if isinstance(name, str) and name else f"material{index}")
        return self._made[index]

    # ---- textures -----------------------------------------------------------------------

    def texture(self, ref, what: str, notes: list) -> Texture | None:
        """The Texture of a textureInfo (``ref``), or None (with a note in ``notes`` when
        it names an image that cannot be drawn)."""
        if ref is None:
            return None
        if not isinstance(ref, dict):
            raise ValueError(f"{what} is not an object")
        index = ref.get("index")
        tex = element(self.textures, index, "texture",
                      f"{what} refers to texture {index!r}, but there are "
                      f"{len(self.textures)}", ValueError)
        source = tex.get("source")
        for name in IMAGE_EXTENSIONS:
            ext = (tex.get("extensions") or {}).get(name)
            if isinstance(ext, dict) and ext.get("source") is not None:
                source = ext["source"]
        if source is None:
            formats = [k for k in (tex.get("extensions") or {}) if k not in IMAGE_EXTENSIONS]
            notes.append(f"{what} ({', '.join(formats) or 'no image'}: not decoded, left out)")
            return None
        set_ = ref.get("texCoord", 0)
        if not isinstance(set_, int) or isinstance(set_, bool) or not 0 <= set_ < 8:
            raise ValueError(f"{what} texCoord is {set_!r}, not a set from 0 to 7")
        khr = (ref.get("extensions") or {}).get("KHR_texture_transform")
        if khr is not None and not isinstance(khr, dict):
            raise ValueError(f"{what} KHR_texture_transform is not an object")
        if khr and khr.get("texCoord") is not None:
            set_ = khr["texCoord"]
            if not isinstance(set_, int) or isinstance(set_, bool) or not 0 <= set_ < 8:
                raise ValueError(f"{what} KHR_texture_transform texCoord is {set_!r}")
        sampler = tex.get("sampler")
        s = {}
        if sampler is not None:
            if not is_index(sampler, self.samplers) \
                    or not isinstance(self.samplers[sampler], dict):
                raise ValueError(f"texture {index} refers to sampler {sampler!r}, but there "
                                 f"are {len(self.samplers)}")
            s = self.samplers[sampler]
        key = (source, sampler, set_, json.dumps(khr, sort_keys=True, default=str))
        if key in self._textures:
            return self._textures[key]
        image, url, encoded = self.images.get(source)
        if image is None:
            notes.append(f"{what} (its image is missing or unreadable: left out)")
            self._textures[key] = None
            return None
        wrap = []
        for axis in ("wrapS", "wrapT"):
            mode = s.get(axis, REPEAT)
            if mode not in (REPEAT, CLAMP_TO_EDGE, MIRRORED_REPEAT):
                raise ValueError(f"sampler {sampler} {axis} is {mode!r}")
            wrap.append(mode)
        mag, mini = s.get("magFilter"), s.get("minFilter")
        if mag is not None and mag not in MAG_FILTERS or \
                mini is not None and mini not in MIN_FILTERS:
            raise ValueError(f"sampler {sampler} has filters {mag!r} and {mini!r}")
        texture = Texture(image=image, url=url,
                          repeat_s=wrap[0] != CLAMP_TO_EDGE, repeat_t=wrap[1] != CLAMP_TO_EDGE,
                          mirror_s=wrap[0] == MIRRORED_REPEAT,
                          mirror_t=wrap[1] == MIRRORED_REPEAT,
                          mag_filter=MAG_FILTERS.get(mag, "linear"),
                          min_filter=MIN_FILTERS.get(mini, "linear_mipmap_linear"),
                          transform=khr_texture_transform(khr), uv_set=set_,
                          encoded=encoded)
        self._textures[key] = texture
        return texture

    # ---- materials ----------------------------------------------------------------------

    def _material(self, m: dict, name: str) -> Material:
        notes: list = []
        ext = m.get("extensions") or {}
        if not isinstance(ext, dict):
            raise ValueError(f"material {name!r} extensions is not an object")
        pbr = m.get("pbrMetallicRoughness") or {}
        if not isinstance(pbr, dict):
            raise ValueError(f"material {name!r} pbrMetallicRoughness is not an object")
        what = f"material {name!r}"
        sg = ext.get("KHR_materials_pbrSpecularGlossiness")
        if isinstance(sg, dict) and "pbrMetallicRoughness" not in m:
            base = _colour(sg.get("diffuseFactor"), (1, 1, 1, 1), 4, f"{what} diffuseFactor")
            texture = self.texture(sg.get("diffuseTexture"), "diffuseTexture", notes)
            specular = np.clip(_colour(sg.get("specularFactor"), (1, 1, 1), 3,
                                       f"{what} specularFactor"), 0, 1)
            gloss = min(max(_number(sg.get("glossinessFactor"), 1.0,
                                    f"{what} glossinessFactor"), 0.0), 1.0)
            fields = {"diffuse": tuple(round(float(c), 6) for c in np.clip(base[:3], 0, 1)),
                      "specular": tuple(round(float(c), 6) for c in specular),
                      "shininess": round(gloss ** 2, 6)}
            notes.append("KHR_materials_pbrSpecularGlossiness (as Phong specular)")
            if sg.get("specularGlossinessTexture") is not None:
                notes.append("specularGlossinessTexture (left out)")
        else:
            base = _colour(pbr.get("baseColorFactor"), (1, 1, 1, 1), 4,
                           f"{what} baseColorFactor")
            texture = self.texture(pbr.get("baseColorTexture"), "baseColorTexture", notes)
            metallic = _number(pbr.get("metallicFactor"), 1.0, f"{what} metallicFactor")
            roughness = _number(pbr.get("roughnessFactor"), 1.0, f"{what} roughnessFactor")
            mr_ref = pbr.get("metallicRoughnessTexture")
            if mr_ref is not None:
                mr = self.texture(mr_ref, "metallicRoughnessTexture", notes)
                if mr is not None:
                    rgb = mr.image[..., :3].astype(np.float64) / 255.0
                    roughness *= float(rgb[..., 1].mean())
                    metallic *= float(rgb[..., 2].mean())
                    notes.append("metallicRoughnessTexture (its mean)")
            fields = pbr_fields(base[:3], metallic, roughness)
        emissive = np.clip(_colour(m.get("emissiveFactor"), (0, 0, 0), 3,
                                   f"{what} emissiveFactor"), 0.0, None)
        strength = ext.get("KHR_materials_emissive_strength")
        if isinstance(strength, dict):
            emissive = emissive * max(_number(strength.get("emissiveStrength"), 1.0,
                                              f"{what} emissiveStrength"), 0.0)
        emissive_texture = self.texture(m.get("emissiveTexture"), "emissiveTexture", notes)
        mode = m.get("alphaMode", "OPAQUE")
        if mode not in ("OPAQUE", "MASK", "BLEND"):
            raise ValueError(f"{what} alphaMode is {mode!r} (OPAQUE, MASK or BLEND)")
        cutoff = _number(m.get("alphaCutoff"), 0.5, f"{what} alphaCutoff")
        double = m.get("doubleSided", False)
        if not isinstance(double, bool):
            raise ValueError(f"{what} doubleSided is {double!r}, not true or false")
        for key in LEFT_OUT_TEXTURES:
            if m.get(key) is not None:
                notes.append(f"{key} (left out)")
        for key in sorted(ext):
            if key not in MATERIAL_EXTENSIONS:
                notes.append(f"{key} (left out)")
        alpha = min(max(float(base[3]), 0.0), 1.0)
        unlit = "KHR_materials_unlit" in ext
        if unlit:
            # the base colour as it is: no metal, no highlight
            fields = {"diffuse": tuple(round(float(c), 6) for c in np.clip(base[:3], 0, 1)),
                      "specular": (0.0, 0.0, 0.0), "shininess": 0.0}
        return Material(name=name, emissive=tuple(round(float(c), 6) for c in emissive),
                        transparency=0.0 if mode == "OPAQUE" else round(1.0 - alpha, 6),
                        texture=texture, modulate=True, alpha_mode=mode,
                        alpha_cutoff=cutoff, unlit=unlit,
                        emissive_texture=emissive_texture if emissive.any() else None,
                        single_sided=not double, approximated=tuple(notes), **fields)


def approximation_warning(where, materials) -> str | None:
    """One line naming what the materials' sources asked for that they approximate or
    leave out (each property once, with the number of materials), or None."""
    counts: dict = {}
    for m in materials:
        for note in m.approximated:
            counts[note] = counts.get(note, 0) + 1
    if not counts:
        return None
    parts = [note if n == 1 else f"{note} in {n} materials" for note, n in counts.items()]
    return (f"{where}: glTF material properties beyond VRML's material model, approximated "
            "or left out: " + "; ".join(parts))

"""glTF 2.0 materials onto VRML97's Material and ImageTexture (§10.7.1-10.7.4).

glTF's metallic-roughness model has no exact VRML counterpart (VRML has no environment for a
metal to reflect, and a Phong highlight instead of a microfacet lobe), so it is approximated:

- diffuseColor = baseColor x (1 - metallic / 2): a metal keeps half of its colour as diffuse,
  since there is nothing around it to reflect (glTF's own diffuse would be black);
- specularColor = mix(0.04, baseColor, metallic) x (1 - roughness): the reflectance at normal
  incidence, dimmed as the surface roughens (a rough surface has no highlight to speak of);
- shininess = (1 - roughness)^2 (VRML's exponent 128 x shininess: a polished surface gets the
  narrow highlight of a metal, a rough one none);
- metallicFactor and roughnessFactor are multiplied by the mean of the metallicRoughnessTexture's
  blue and green channels where there is one (the texture itself is not sampled);
- emissiveFactor -> emissiveColor (an emissive texture is not sampled); baseColorFactor's alpha
  -> transparency when alphaMode is BLEND;
- baseColorTexture -> the texture, times baseColorFactor (baked into the image, since a VRML
  texture replaces the diffuse colour); its sampler's wrapS / wrapT: REPEAT -> repeatS / T,
  CLAMP_TO_EDGE -> clamp, MIRRORED_REPEAT -> repeat with a warning;
- KHR_texture_transform (offset, rotation, scale) -> a TextureTransform (VRML's fields where
  they can express it, its matrix otherwise), in our texture coordinates (v up).

trimesh reads the materials without their samplers and texture transforms; those are read
here from the file's JSON and matched to trimesh's materials by name (or, without usable
names, by their factors).
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from ..scene import SceneWarning, TextureTransform

REPEAT, CLAMP_TO_EDGE, MIRRORED_REPEAT = 10497, 33071, 33648
#: glTF's reflectance of a dielectric at normal incidence
DIELECTRIC_F0 = 0.04


def texture_infos(doc: dict | None) -> list:
    """Per glTF material: a dict with its name, factors, and its base colour texture's wrap
    modes and KHR_texture_transform (None where it has none)."""
    if not isinstance(doc, dict):
        return []
    out = []
    textures = doc.get("textures") or []
    samplers = doc.get("samplers") or []
    for m in doc.get("materials") or []:
        if not isinstance(m, dict):
            out.append({})
            continue
        pbr = m.get("pbrMetallicRoughness") or {}
        info = {"name": m.get("name"), "factor": pbr.get("baseColorFactor"),
                "metallic": pbr.get("metallicFactor", 1.0),
                "roughness": pbr.get("roughnessFactor", 1.0),
                "wrap": (REPEAT, REPEAT), "transform": None}
        ref = pbr.get("baseColorTexture")
        if isinstance(ref, dict) and isinstance(ref.get("index"), int) \
                and 0 <= ref["index"] < len(textures):
            tex = textures[ref["index"]] or {}
            s = tex.get("sampler")
            if isinstance(s, int) and 0 <= s < len(samplers) and isinstance(samplers[s], dict):
                info["wrap"] = (samplers[s].get("wrapS", REPEAT), samplers[s].get("wrapT", REPEAT))
            ext = (ref.get("extensions") or {}).get("KHR_texture_transform")
            if isinstance(ext, dict):
                info["transform"] = ext
        out.append(info)
    return out


def match(mat, infos: list) -> dict | None:
    """The glTF material info of a trimesh material, or None when it cannot be told."""
    if not infos:
        return None
    name = getattr(mat, "name", None)
    named = [i for i in infos if i.get("name") == name and name is not None]
    if len(named) == 1:
        return named[0]
    pool = named or infos

    def same(i):
        f = i.get("factor")
        mine = getattr(mat, "baseColorFactor", None)
        if (f is None) != (mine is None):
            return False
        return f is None or np.allclose(np.asarray(f, float)[:4],
                                        np.asarray(mine, float).reshape(-1)[:4] /
                                        (255.0 if np.asarray(mine).dtype == np.uint8 else 1.0))

    close = [i for i in pool if same(i)] or pool
    keys = {(tuple(i["wrap"]), repr(i["transform"])) for i in close}
    if len(keys) > 1:
        warnings.warn("glTF materials that trimesh cannot tell apart have different texture "
                      "samplers or transforms; using the first", SceneWarning, stacklevel=6)
    return close[0]


def vrml_fields(mat, rgba: np.ndarray) -> dict:
    """Material keyword fields (diffuse, specular, shininess) from a trimesh PBR material."""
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
    metallic = min(max(metallic, 0.0), 1.0)
    roughness = min(max(roughness, 0.0), 1.0)
    base = np.clip(np.asarray(rgba[:3], np.float64), 0.0, 1.0)
    diffuse = base * (1.0 - 0.5 * metallic)
    specular = (DIELECTRIC_F0 * (1.0 - metallic) + base * metallic) * (1.0 - roughness)
    return {"diffuse": tuple(round(float(c), 6) for c in diffuse),
            "specular": tuple(round(float(c), 6) for c in specular),
            "shininess": round((1.0 - roughness) ** 2, 6)}


def wrap_modes(info: dict | None, where) -> tuple:
    """(repeat_s, repeat_t) of a material info's sampler."""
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
    """KHR_texture_transform as a TextureTransform on our texture coordinates (v up):
    VRML's fields when the map is a scale after a rotation, else its matrix."""
    ext = None if info is None else info.get("transform")
    if not ext:
        return None
    ox, oy = (list(ext.get("offset", (0.0, 0.0))) + [0.0, 0.0])[:2]
    r = float(ext.get("rotation", 0.0))
    sx, sy = (list(ext.get("scale", (1.0, 1.0))) + [1.0, 1.0])[:2]
    c, s = math.cos(r), math.sin(r)
    # glTF: uv' = T(offset) R(rotation) S(scale) uv, R = [[c, s], [-s, c]], v down
    khr = np.array([[1, 0, ox], [0, 1, oy], [0, 0, 1]]) @ np.array(
        [[c, s, 0], [-s, c, 0], [0, 0, 1]]) @ np.diag([sx, sy, 1.0])
    flip = np.array([[1.0, 0, 0], [0, -1.0, 1.0], [0, 0, 1.0]])
    m = flip @ khr @ flip
    a, b = m[:2, :2], m[:2, 2]
    r0, r1 = a[0], a[1]
    n0, n1 = float(np.linalg.norm(r0)), float(np.linalg.norm(r1))
    if n0 > 0 and n1 > 0 and abs(float(r0 @ r1)) <= 1e-12 * n0 * n1:
        # a = S R(theta): row 0 = sx (cos, -sin), row 1 = sy (sin, cos)
        theta = math.atan2(-r0[1], r0[0])
        sx2 = n0
        sy2 = n1 if (r1 @ np.array([math.sin(theta), math.cos(theta)])) > 0 else -n1
        t = np.linalg.solve(a, b)
        return TextureTransform(center=(0.0, 0.0), rotation=theta, scale=(sx2, sy2),
                                translation=(float(t[0]), float(t[1])))
    return TextureTransform(matrix=tuple(float(x) for x in m[:2].reshape(-1)))

"""Texture mapping (§10.7.6): the texture scripts on a picture the project draws, and the
house whose ground is a textured square (Script 10.8.3).

Every shape gets VRML's default texture coordinates for an IndexedFaceSet, computed in its
own coordinates before it is placed (a VRML Transform above a shape does not change them):
s along the longest side of its bounding box, t along the next, in the same units.
TextureTransform fields are VRML's, the inverse of the map the picture undergoes: PLaSM's
FullTexture takes the picture's map (centre c, rotation a, scale s, translation t) and writes
the node as centre -c, rotation -a, scale 1/s, translation -t (§10.7.6).

Script 10.8.3 writes the ground's texture with the scale <7,5>; by that rule the node's scale
would be 1/7, 1/5, which shows a seventh of the picture, while the script means the tile of
Figure 10.52 (two squares by two) repeated 7 x 5 times over the 14 x 10 ground, as its
scale fields 7 5 in VRML do: ``texturedhouse`` uses those, which gives exactly the house's
checkerboard.
"""
from __future__ import annotations

import math

import numpy as np

from vrender.renderer.model.scene import Material, Texture, TextureTransform, make_scene
from vrender.renderer.shading.texture import default_mapping

#: the portrait's width over its height (Script 10.7.7's aspectRatio of the Mona Lisa)
ASPECT = 404 / 600


def portrait(width: int = 404, height: int = 600) -> np.ndarray:
    """(height, width, 4) uint8 picture drawn here: a sky over a landscape, a figure with a
    head and shoulders, a frame, and a red flag in the top left corner, so that any turn or
    mirror of the picture shows."""
    y, x = np.mgrid[0:height, 0:width]
    u, v = (x + 0.5) / width, (y + 0.5) / height
    img = np.zeros((height, width, 3))
    sky = np.stack([0.55 + 0.3 * v, 0.7 + 0.2 * v, 0.95 - 0.2 * v], -1)
    land = np.stack([0.35 + 0.2 * u, 0.45 - 0.1 * v, 0.25 + 0 * u], -1)
    img[:] = np.where((v > 0.45 + 0.08 * np.sin(7 * u))[..., None], land, sky)
    head = ((u - 0.5) / 0.16) ** 2 + ((v - 0.3) / 0.13) ** 2 < 1
    body = (v > 0.42) & (np.abs(u - 0.5) < 0.12 + 0.45 * (v - 0.42))
    img[body] = (0.25, 0.18, 0.12)
    img[head] = (0.93, 0.76, 0.6)
    eyes = ((((u - 0.44) / 0.025) ** 2 + ((v - 0.28) / 0.015) ** 2 < 1)
            | (((u - 0.56) / 0.025) ** 2 + ((v - 0.28) / 0.015) ** 2 < 1))
    img[eyes] = (0.1, 0.1, 0.1)
    flag = (u < 0.22) & (v < 0.14) & ((u < 0.06) | (v < 0.05) | ((v > 0.08) & (v < 0.11)))
    img[flag] = (0.85, 0.05, 0.05)
    frame = (u < 0.02) | (u > 0.98) | (v < 0.015) | (v > 0.985)
    img[frame] = (0.1, 0.08, 0.05)
    rgba = np.concatenate([img, np.ones((height, width, 1))], axis=2)
    return np.round(rgba * 255).astype(np.uint8)


def tile(size: int = 512) -> np.ndarray:
    """Figure 10.52's tile: two squares by two, white where floor(x) + floor(y) is even on
    the ground (lower left and upper right), blue elsewhere; (size, size, 4) uint8."""
    half = size // 2
    img = np.full((size, size, 4), 255, np.uint8)
    blue = (0, 0, 255, 255)
    img[:half, :half] = blue   # top left: upper left on the ground
    img[half:, half:] = blue   # bottom right: lower right
    return img


def full_texture(image, repeat_s, repeat_t, centre, rotation, scale, translation=(0, 0)):
    """PLaSM's FullTexture (§10.7.6): the picture's map, written as the VRML node (its
    inverse)."""
    transform = TextureTransform(center=(-centre[0], -centre[1]), rotation=-rotation,
                                 scale=(1.0 / scale[0], 1.0 / scale[1]),
                                 translation=(-translation[0], -translation[1]))
    return Texture(image=image, repeat_s=repeat_s, repeat_t=repeat_t, transform=transform)


def cuboid(sx, sy, sz=0.0):
    """CUBOID:<sx,sy> (a rectangle in z = 0, facing up) or CUBOID:<sx,sy,sz> (a box)."""
    if sz == 0.0:
        return (np.array([(0, 0, 0), (sx, 0, 0), (sx, sy, 0), (0, sy, 0)], float),
                [(0, 1, 2, 3)])
    p = np.array([(0, 0, 0), (sx, 0, 0), (sx, sy, 0), (0, sy, 0),
                  (0, 0, sz), (sx, 0, sz), (sx, sy, sz), (0, sy, sz)], float)
    faces = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (2, 3, 7, 6), (1, 2, 6, 5), (0, 4, 7, 3)]
    return p, faces


def _scene(name, shapes, closed=False):
    """A scene of (name, points, faces, material, offset, uv) shapes, one part each."""
    positions, verts, sizes, fm, uvs, part_sizes, names, mats = [], [], [], [], [], [], [], []
    offset = 0
    for label, pts, faces, material, shift, uv in shapes:
        if material not in mats:
            mats.append(material)
        positions.append(pts + np.asarray(shift, float))
        uvs.append(default_mapping(pts) if uv is None else uv)
        for f in faces:
            verts.extend(np.asarray(f) + offset)
            sizes.append(len(f))
            fm.append(mats.index(material))
        part_sizes.append(len(faces))
        names.append(label)
        offset += len(pts)
    start = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    part_start = np.concatenate([[0], np.cumsum(part_sizes)]).astype(np.int64)
    return make_scene(name, np.concatenate(positions), start, np.asarray(verts, np.int64),
                      np.asarray(fm, np.int32), tuple(mats), uv=np.concatenate(uvs),
                      part_start=part_start, part_names=tuple(names), closed=closed)


def textured():
    """Scripts 10.7.6-10.7.10 side by side on the z = 0 plane, rows from the back:

    1. Script 10.7.6: the portrait on CUBOID <4,4>, <3,4> and <4,3> (the default mapping keeps
       the picture's proportions and crops it to the shape's);
    2. Script 10.7.7: the box S:2:(1/aspectRatio):(CUBOID:<4,4>) x QUOTE:<0.5>;
    3. Script 10.7.9: rotation by -pi/4 about the centre; with scale 1/2; with repetition;
    4. Script 10.7.10: repetition 3 x 2 and 2 x 3 on a unit square, then the second scaled so
       that each copy keeps the picture's proportions.
    """
    img = portrait()
    plain = Material(name="portrait", diffuse=(1.0, 1.0, 1.0), texture=Texture(image=img))
    rot = Material(name="rotated", diffuse=(1, 1, 1), texture=full_texture(
        img, False, False, (0.5, 0.5), -math.pi / 4, (1, 1)))
    rot_half = Material(name="rotated-half", diffuse=(1, 1, 1), texture=full_texture(
        img, False, False, (0.5, 0.5), -math.pi / 4, (0.5, 0.5)))
    rot_rep = Material(name="rotated-repeated", diffuse=(1, 1, 1), texture=full_texture(
        img, True, True, (0.5, 0.5), -math.pi / 4, (0.5, 0.5)))

    def repeated(ss, st):
        return Material(name=f"repeated-{1 / ss:g}x{1 / st:g}", diffuse=(1, 1, 1),
                        texture=full_texture(img, True, True, (0, 0), 0.0, (ss, st)))

    r32, r23 = repeated(1 / 3, 1 / 2), repeated(1 / 2, 1 / 3)
    shapes = []
    for k, (sx, sy) in enumerate(((4, 4), (3, 4), (4, 3))):
        p, f = cuboid(sx, sy)
        shapes.append((f"picture{k + 1}", p, f, plain, (5.0 * k, 18.0, 0.0), None))
    p, f = cuboid(4, 4 / ASPECT, 0.5)
    shapes.append(("monalisa", p, f, plain, (15.0, 16.0, 0.0), None))
    p, f = cuboid(1, 1)
    shapes.append(("out1", p, f, rot, (0.0, 11.0, 0.0), None))
    p, f = cuboid(4, 4)
    shapes.append(("out2", p, f, rot_half, (2.0, 11.0, 0.0), None))
    shapes.append(("out3", p, f, rot_rep, (7.0, 11.0, 0.0), None))
    # Script 10.7.10: unit squares 1.2 apart, the last two scaled after texturing (their
    # texture coordinates stay those of the unit square)
    unit_p, unit_f = cuboid(1, 1)
    unit_uv = default_mapping(unit_p)
    x = 0.0
    for label, mat, scale in (("repeat3x2", r32, (1, 1)), ("repeat2x3", r23, (1, 1)),
                              ("repeat2x3-tall", r23, (1, 1 / ASPECT)),
                              ("repeat2x3-undeformed", r23, (ASPECT, 1 / ASPECT))):
        shapes.append((label, unit_p * np.array([*scale, 1.0]), unit_f, mat,
                       (2.0 * x, 7.0, 0.0), unit_uv))
        x += 1.2
    return _scene("textured", shapes)


def textured_house():
    """The house of Script 10.8.2 with Script 10.8.3's ground: one 14 x 10 rectangle (the
    unit square textured, then scaled) under the tile repeated 7 x 5."""
    from .house import house

    plain = house()
    ground = plain.part_names.index("ground")
    keep = np.arange(plain.part_start[ground])
    from vrender.renderer.model.scene import select_faces

    start, vert, _ = select_faces(plain.poly_start, plain.poly_vert,
                                  np.isin(np.arange(plain.n_faces), keep))
    n = len(plain.positions)
    ground_pts = np.array([(0, 0, 0), (14, 0, 0), (14, 10, 0), (0, 10, 0)], float)
    positions = np.concatenate([plain.positions, ground_pts])
    start = np.concatenate([start, [start[-1] + 4]])
    vert = np.concatenate([vert, np.arange(n, n + 4)])
    texture = Texture(image=tile(), repeat_s=True, repeat_t=True,
                      transform=TextureTransform(scale=(7.0, 5.0)))
    pattern = Material(name="pattern", diffuse=(1.0, 1.0, 1.0), texture=texture)
    fm = np.concatenate([plain.face_material[keep], [len(plain.materials)]])
    uv = np.zeros((len(positions), 2))
    # the unit square's default mapping, carried by the scaling S:<1,2>:<14,10>
    uv[n:] = default_mapping(ground_pts / np.array([14.0, 10.0, 1.0]))
    part_start = np.concatenate([plain.part_start[:ground + 1], [plain.part_start[ground] + 1]])
    return make_scene("texturedhouse", positions, start, vert, fm,
                      plain.materials + (pattern,), uv=uv, part_start=part_start,
                      part_names=plain.part_names, closed=False)

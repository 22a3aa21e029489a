"""A scene holding everything the scene data model can: parts, materials with every VRML
field, a texture from a file and a generated one, each with a TextureTransform, colours,
normals and texture coordinates per vertex, and the three kinds of light (for the 3D
exporters' tests)."""
import numpy as np
from PIL import Image

from scenes_for_tests import box
from vrender.renderer.model.scene import Light, Material, Texture, TextureTransform, make_scene

LIGHTS = (
    Light("directional", intensity=0.8, ambient_intensity=0.1, color=(1.0, 0.9, 0.8),
          direction=(-1.0, -0.5, -2.0)),
    Light("point", on=False, location=(2.0, 3.0, 4.0), radius=50.0, attenuation=(1.0, 0.1, 0.0)),
    Light("spot", intensity=0.5, color=(0.2, 0.4, 1.0), location=(0.5, 0.5, 5.0),
          direction=(0.0, 0.0, -1.0), beam_width=0.4, cut_off_angle=0.6),
)
#: Script 10.7.9's first texture: rotation -pi/4 about the centre; the node stores the inverse
TRANSFORM = TextureTransform(center=(-0.5, -0.5), rotation=0.7853982, scale=(2.0, 2.0),
                             translation=(0.25, 0.0))


def checker(path=None, n=8) -> np.ndarray:
    """(n, n, 4) uint8 red and white checkerboard, written to ``path`` as PNG if given."""
    i, j = np.indices((n, n))
    img = np.full((n, n, 4), 255, np.uint8)
    img[(i + j) % 2 == 0, 1:3] = 0
    if path is not None:
        Image.fromarray(img).save(path)
    return img


def feature_scene(texture_file) -> "Scene":
    """Two boxes side by side, as two parts, one textured from ``texture_file`` and one
    with a generated texture, both with colours, normals and uv per vertex."""
    v0, f0 = box((0, 0, 0), (1, 1, 1))
    v1, f1 = box((2, 0, 0), (3, 1, 2))
    v = np.vstack([v0, v1])
    faces = [list(f) for f in f0] + [list(np.asarray(f) + 8) for f in f1]
    start = np.concatenate([[0], np.cumsum([len(f) for f in faces])])
    vert = np.concatenate(faces)
    centre = v.mean(axis=0)
    normals = (v - centre) / np.linalg.norm(v - centre, axis=1, keepdims=True)
    colours = np.column_stack([v[:, 0] / 3, v[:, 1], v[:, 2] / 2, np.ones(len(v))])
    uv = np.column_stack([v[:, 0] % 2, v[:, 1] + v[:, 2]])
    materials = (
        Material(name="painted wood", diffuse=(0.7, 0.5, 0.3), ambient_intensity=0.3,
                 specular=(0.2, 0.2, 0.2), emissive=(0.05, 0.0, 0.0), shininess=0.4,
                 transparency=0.1,
                 texture=Texture(image=checker(texture_file), url=str(texture_file),
                                 repeat_s=True, repeat_t=False, transform=TRANSFORM)),
        Material(name="2 generated", diffuse=(0.3, 0.6, 0.9),
                 texture=Texture(image=checker(n=4), repeat_s=False, repeat_t=True)),
    )
    return make_scene("features", v, start, vert, np.repeat([0, 1], 6), materials,
                      vertex_colors=colours.astype(np.float32), vertex_normals=normals, uv=uv,
                      part_start=np.array([0, 6, 12]), part_names=("left box", "right box"),
                      lights=LIGHTS)

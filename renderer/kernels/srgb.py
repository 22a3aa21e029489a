"""The sRGB transfer functions (IEC 61966-2-1): glTF's textures and pictures are sRGB-encoded,
its colour factors and its lighting linear light (glTF 2.0, "Metallic-Roughness Material").

A scene in linear light (``Scene.linear``) is lit as it is and its picture encoded at the
end; the colours a user gives (a background, a line colour, a light's colour) are the
display's, as VRML's are, and are decoded for such a scene. Plain numpy, no kernels: the
shading stage's kernels look the 8-bit levels up in a table (``shade.srgb_level``).
"""
from __future__ import annotations

import dataclasses

import numpy as np


def decode(c):
    """Linear light of sRGB-encoded values in 0..1."""
    c = np.asarray(c, np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def encode(c):
    """sRGB-encoded values of linear light, clamped to 0..1."""
    c = np.clip(np.asarray(c, np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1.0 / 2.4) - 0.055)


def rgba_decode(c) -> np.ndarray:
    """(..., 4) an RGBA colour of the display's with its RGB decoded (alpha as it is)."""
    c = np.array(c, np.float64)
    c[..., :3] = decode(c[..., :3])
    return c


def rgba_encode(c) -> np.ndarray:
    """(..., 4) or (..., 3) colours of linear light with their RGB encoded."""
    c = np.array(c, np.float64)
    c[..., :3] = encode(c[..., :3])
    return c


def linear_lights(lights) -> tuple:
    """Lights whose colours (the display's) are decoded to linear light."""
    return tuple(dataclasses.replace(light, color=tuple(float(x) for x in
                                                        decode(light.color)))
                 for light in lights)

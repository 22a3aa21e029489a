"""A texture named on the command line (``--texture FILE``, SPEC §2): read when the options
are made, decoded once per content, and given to the materials of a scene that name none
(``operations.textured``).

The value the options hold is a :class:`TextureFile`: the path as given, the sha256 of the
file's bytes (so that a batch job made with another picture under the same name is not
up to date: the digest is part of the options' text) and the decoded texture.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import RenderError
from ..model.scene import Texture

#: decoded textures by the sha256 of their file: the jobs of a batch share one decoding
_DECODED: dict = {}


@dataclass(frozen=True)
class TextureFile:
    """path : the file as given. digest : sha256 of its bytes. texture : the decoded
    ``scene.Texture`` (RGBA, top row first; repeated in s and t, VRML's default)."""

    path: str
    digest: str
    texture: Texture = field(compare=False, repr=False)

    def __str__(self) -> str:
        return f"{self.path} (sha256 {self.digest[:16]})"


def read_texture_file(path) -> TextureFile:
    """The TextureFile of an image file; RenderError naming the file when it cannot be read
    or is not a picture."""
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as e:
        raise RenderError(f"{p}: cannot read texture ({e.strerror})") from None
    digest = hashlib.sha256(raw).hexdigest()
    texture = _DECODED.get(digest)
    if texture is None:
        texture = Texture(image=_decoded(p, raw), url=str(p.resolve()), encoded=raw)
        _DECODED[digest] = texture
    return TextureFile(str(path), digest, texture)


def _decoded(p: Path, raw: bytes):
    import io

    import numpy as np
    from PIL import Image

    try:
        with Image.open(io.BytesIO(raw)) as im:
            return np.ascontiguousarray(np.asarray(im.convert("RGBA"), dtype=np.uint8))
    except (OSError, ValueError, Image.DecompressionBombError) as e:
        text = " ".join(str(e).split())[:120]
        raise RenderError(f"{p}: not a picture the texture can be read from ({text})") \
            from None

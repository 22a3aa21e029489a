"""Binary STL read straight from the file's bytes.

A binary STL is an 80-byte header, a triangle count and that many 50-byte records (a facet
normal, three corners, two attribute bytes); ``mesh._check_stl`` has made sure that the file
is exactly that long. The records are read as one numpy record array over the bytes and the
corners taken from it as they are: three vertices per triangle, as trimesh gives them with
``process=False`` (the closed-mesh test matches vertices by position). The facet normals
are not used: the faces' own normals are computed from the corners, as for every format.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..model.scene import Material, make_scene

HEADER_BYTES = 84
RECORD = np.dtype([("normal", "<f4", (3,)), ("corners", "<f4", (3, 3)), ("attribute", "<u2")])


def read(path: Path):
    """The Scene of a binary STL of at least one triangle (its length already checked), or
    None for one without triangles (trimesh's reading says so)."""
    data = path.read_bytes()
    count = (len(data) - HEADER_BYTES) // RECORD.itemsize
    if count <= 0:
        return None
    records = np.frombuffer(data, RECORD, count, HEADER_BYTES)
    n_vert = 3 * count
    positions = np.empty((n_vert, 3))
    positions.reshape(count, 3, 3)[:] = records["corners"]  # one pass: gathered and widened
    return make_scene(path.stem, positions, None, np.arange(n_vert, dtype=np.int64),
                      np.zeros(count, np.int32), (Material(),), source=str(path),
                      part_names=(path.name,))

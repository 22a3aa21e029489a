"""The polygon batch that flows between the geometry stages.

Convex polygons over shared vertices, struct of arrays. Every stage takes one and returns a
new one (clipping and splitting append vertices; culling and HSR select and reorder faces).

xyzw : (V, 4) float64, positions in ``space`` ('world', 'clip', 'npc' or 'device');
    w is 1 outside clip space. A world batch may hold (V, 3) positions, w = 1 understood.
attr : (V, K) float64, per-vertex attributes interpolated wherever a vertex is made between
    others (clipping, BSP and depth-sort splits): colours, normals, uv, world position.
    ``attr_names`` names the columns, e.g. ('r', 'g', 'b', 'ka', 'nx', 'ny', 'nz'); stages
    read them by name (``columns``).
start : (F + 1,) int64 CSR offsets into ``vert``.
vert : (N,) int64 vertex indices, polygons counter-clockwise seen from outside.
face : (F,) int64, the scene face each polygon comes from (kept through clipping and
    splitting, so the shading stage finds the face's material and the tests the visible face).
faces : FaceTable of what every piece of one scene face shares (its normal, its material),
    indexed by ``face``; carried along unchanged.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..kernels.csr import compact_csr, fan_triangle_count, select_csr  # noqa: F401


@dataclass(frozen=True)
class FaceTable:
    """Per scene face, whatever its pieces are: normal : (F0, 3) float64 unit external normal
    in world coordinates (Newell); material : (F0,) int32 index into the lighting's materials."""

    normal: np.ndarray
    material: np.ndarray


@dataclass(frozen=True)
class Polys:
    xyzw: np.ndarray
    attr: np.ndarray
    start: np.ndarray
    vert: np.ndarray
    face: np.ndarray
    space: str
    attr_names: tuple = ()
    faces: FaceTable | None = None

    @property
    def n_faces(self) -> int:
        return len(self.start) - 1

    @property
    def n_vertices(self) -> int:
        return len(self.xyzw)

    def n_triangles(self) -> int:
        return fan_triangle_count(self.start)

    def replace(self, **changes) -> "Polys":
        return dataclasses.replace(self, **changes)

    def select(self, keep: np.ndarray) -> "Polys":
        """The faces where ``keep`` is True, or at the indices ``keep`` gives, in that order.

        Vertices are shared, not copied.
        """
        keep = np.asarray(keep)
        if keep.dtype == bool:
            start, vert = compact_csr(self.start, self.vert, keep)
            return self.replace(start=start, vert=vert, face=self.face[keep])
        idx = keep.astype(np.int64)
        start, vert = select_csr(self.start, self.vert, idx)
        return self.replace(start=start, vert=vert, face=self.face[idx])

    def columns(self, *names: str) -> np.ndarray:
        """(V, len(names)) the attribute columns of those names, in that order."""
        missing = [n for n in names if n not in self.attr_names]
        if missing:
            raise KeyError(f"the batch has no attribute {', '.join(missing)} "
                           f"(it has {', '.join(self.attr_names) or 'none'})")
        idx = [self.attr_names.index(n) for n in names]
        if idx == list(range(idx[0], idx[0] + len(idx))):
            return self.attr[:, idx[0]:idx[0] + len(idx)]
        return self.attr[:, idx]

    def polygon(self, f: int) -> np.ndarray:
        """(n, 4) positions of face f (for tests and debugging)."""
        return self.xyzw[self.vert[self.start[f]:self.start[f + 1]]]


def from_scene(scene, attr: np.ndarray | None = None, attr_names: tuple = (),
               faces: FaceTable | None = None) -> Polys:
    """World-space batch of a Scene, (V, 4) with w = 1, with the given vertex attributes."""
    V = scene.n_vertices
    xyzw = np.ones((V, 4))
    xyzw[:, :3] = scene.positions
    attr = np.zeros((V, 0)) if attr is None else attr
    return Polys(xyzw=xyzw, attr=np.ascontiguousarray(attr, dtype=np.float64),
                 start=scene.poly_start, vert=scene.poly_vert,
                 face=np.arange(scene.n_faces, dtype=np.int64), space="world",
                 attr_names=tuple(attr_names), faces=faces)



def contiguous_attr(polys: Polys) -> np.ndarray:
    """(V, K) float64 C-contiguous attributes of a batch, K = 0 when it has none (for the
    kernels, which take one array layout)."""
    attr = np.asarray(polys.attr, dtype=np.float64)
    k = attr.shape[1] if attr.ndim == 2 else 0
    return np.ascontiguousarray(attr.reshape(polys.n_vertices, k))


def read_only(a: np.ndarray) -> np.ndarray:
    """A read-only view of ``a``: the one layout the kernels are compiled for where they only
    read an array that is sometimes a file's or the scene's (read-only) and sometimes
    computed (writable), so that the two do not make two signatures."""
    view = a.view()
    view.flags.writeable = False
    return view


def table_and_column(a: np.ndarray) -> tuple[np.ndarray, int]:
    """(T, c): the (n, k) float64 array ``a`` is columns c..c+k-1 of the read-only,
    C-contiguous (n, K) float64 table T. A block of a table's columns (``Polys.columns``)
    comes back as a view of its whole rows, without a copy; any other layout as a
    contiguous copy at column 0. A kernel then has one layout to be compiled for, whichever
    array it is given."""
    a = np.asarray(a, np.float64)
    if a.ndim == 2 and len(a) and not a.flags.c_contiguous:
        owner = a.base
        row, item = a.strides
        if isinstance(owner, np.ndarray) and owner.flags.c_contiguous and item == a.itemsize \
                and row > 0 and row % item == 0:
            width = row // item
            offset = a.__array_interface__["data"][0] - owner.__array_interface__["data"][0]
            col = (offset // item) % width
            start = offset - col * item
            # the rows' first and last bytes inside the memory the array's owner holds
            if offset % item == 0 and col + a.shape[1] <= width and 0 <= start \
                    and start + len(a) * row <= owner.nbytes:
                return read_only(np.ndarray((len(a), width), np.float64, buffer=owner,
                                            offset=start, strides=(row, item))), int(col)
    return read_only(np.ascontiguousarray(a)), 0


def flat_arrays(polys: Polys) -> tuple:
    """The batch's attributes, CSR offsets, vertex indices and face ids as the splitting
    kernels take them: (V, K) float64, (F + 1,), (N,) and (F,) int64, C-contiguous; the face
    ids a read-only view, as the scene's own are (``pipeline.face_ids``) and a kernel only
    reads them: one signature whichever the batch holds."""
    return (contiguous_attr(polys), np.ascontiguousarray(polys.start, dtype=np.int64),
            np.ascontiguousarray(polys.vert, dtype=np.int64),
            read_only(np.ascontiguousarray(polys.face, dtype=np.int64)))


def grown_batch(polys: Polys, X, A, S, PV, F, scale: float, n_scaled: int) -> Polys:
    """The batch a splitting kernel returned (its arrays copied, so that the kernel's larger
    buffers are freed): positions worked on divided by ``scale`` in their first ``n_scaled``
    columns are multiplied back, and the input's own vertices, rows 0 to V - 1, are put back
    exactly as they came."""
    X = X.copy()
    X[:, :n_scaled] *= scale
    X[:polys.n_vertices] = polys.xyzw
    return polys.replace(xyzw=X, attr=A.copy(), start=S.copy(), vert=PV.copy(), face=F.copy())

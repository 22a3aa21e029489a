"""Wavefront OBJ + MTL reader that keeps polygons as polygons.

trimesh fan-triangulates every polygon on load, which breaks concave n-gons and loses the
convex cells the pipeline wants, so OBJ is read here. The bulk of a file (``v`` and ``f``
lines) is parsed with whole-array string and numpy operations; only the few state lines
(``usemtl``, ``o``, ``g``, ``mtllib``) go through Python one by one.

Texture coordinates follow the OBJ (and VRML) convention: (0, 0) is the lower-left corner of
the image; images are stored top row first, as Pillow reads them.
"""
from __future__ import annotations

import itertools
import warnings
from pathlib import Path

import numpy as np

from ..model.batch import select_csr
from ..errors import SceneError
from ..model.scene import MAX_COORDINATE, Material, SceneWarning, Texture, make_scene
from ..model.source_faces import renumbered
from .polygons import make_cells

_V, _VT, _VN, _F = 1, 2, 3, 4
_IGNORED = {"s", "l", "p", "vp", "cstype", "deg", "bmat", "step", "curv", "curv2", "surf",
            "parm", "trim", "hole", "scrv", "sp", "end", "con", "mg", "bevel", "c_interp",
            "d_interp", "lod", "shadow_obj", "trace_obj", "ctech", "stech", "maplib", "usemap"}


def load_obj(path, folder=None) -> "Scene":
    """Read an OBJ file (and the MTL files it names) into a Scene; ``folder`` is where the
    material libraries are looked for (the file's own folder when None).

    Supports ``v`` (optionally followed by r g b [a] vertex colours), ``vt``, ``vn``, ``f``
    with ``v``, ``v/vt``, ``v//vn``, ``v/vt/vn`` corners and negative (relative) indices,
    ``usemtl``, ``mtllib``, ``o`` and ``g`` (parts), comments and ``\\`` line continuations.
    Convex planar polygons are kept; other polygons are triangulated by ear clipping.
    Vertices are split per distinct (v, vt, vn) corner, so uv and normals are per vertex.

    Raises SceneError with the line number for malformed numbers and bad indices.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise SceneError(path, f"cannot read: {exc.strerror or exc}") from None
    nul = raw.find(b"\0")
    if nul >= 0:
        raise SceneError(path, f"binary data at byte {nul}: not a Wavefront OBJ text file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:  # older exporters write names in Latin-1
        text = raw.decode("latin-1")
    lines, lineno = _logical_lines(text)
    heads = _classify(lines)

    positions, colors = _parse_vertices(path, lines, lineno, heads)
    _check_coordinates(path, positions, lineno[heads == _V])
    uvs = _parse_floats(path, lines, lineno, heads, _VT, 2, (1, 3), "texture coordinate")
    normals = _parse_floats(path, lines, lineno, heads, _VN, 3, (3,), "normal")

    state = _read_state_lines(path, lines, lineno, heads)
    face_rows = np.nonzero(heads == _F)[0]
    if len(face_rows) == 0:
        raise SceneError(path, "the file has no faces (no 'f' lines)")
    corners_per_face, cv, cvt, cvn = _parse_faces(path, lines, lineno, heads, face_rows)

    # relative indices count back from the last element defined before the face line
    face_of_corner = np.repeat(np.arange(len(face_rows)), corners_per_face)
    corner_row = face_rows[face_of_corner]
    v_idx = _resolve(path, lineno, cv, corner_row, np.nonzero(heads == _V)[0], "vertex")
    vt_idx = _resolve(path, lineno, cvt, corner_row, np.nonzero(heads == _VT)[0],
                      "texture coordinate")
    vn_idx = _resolve(path, lineno, cvn, corner_row, np.nonzero(heads == _VN)[0], "normal")

    short = corners_per_face < 3
    if short.any():
        f = int(np.argmax(short))
        raise SceneError(path, f"line {lineno[face_rows[f]]}: a face needs at least 3 vertices, "
                               f"this one has {corners_per_face[f]}")

    # one scene vertex per distinct (v, vt, vn) corner
    has_vt = vt_idx >= 0
    has_vn = vn_idx >= 0
    first, inverse = _split_vertices(v_idx, vt_idx, vn_idx, len(positions), len(uvs),
                                     len(normals))
    vertex_v = v_idx[first]
    scene_positions = positions[vertex_v]
    poly_start = np.zeros(len(face_rows) + 1, np.int64)
    np.cumsum(corners_per_face, out=poly_start[1:])
    poly_vert = inverse.astype(np.int64)

    uv = None
    if has_vt.any():
        uv = np.zeros((len(first), 2))
        sel = has_vt[first]
        uv[sel] = uvs[vt_idx[first][sel], :2]
    vertex_normals = None
    if has_vn.any():
        vertex_normals = np.zeros((len(first), 3))
        sel = has_vn[first]
        vertex_normals[sel] = normals[vn_idx[first][sel]]
    vertex_colors = colors[vertex_v] if colors is not None else None

    # materials and parts per face, from the state lines before each face line
    materials, face_material, notes, libraries = _face_materials(path, state, face_rows,
                                                                 folder)
    part_of_face, part_names = _face_parts(path, state, face_rows)

    poly_start, poly_vert, owner, n_split = make_cells(scene_positions, poly_start, poly_vert)
    if n_split:
        notes.append(f"triangulated {n_split} non-convex or non-planar polygon(s)")
    face_material = face_material[owner]
    part_of_face = part_of_face[owner]

    if vertex_normals is not None:
        vertex_normals = _complete_normals(scene_positions, poly_start, poly_vert, vertex_normals)

    # parts must be contiguous face ranges: group faces by part, keeping file order inside
    order = np.argsort(part_of_face, kind="stable")
    if np.any(order != np.arange(len(order))):
        poly_start, poly_vert = select_csr(poly_start, poly_vert, order)
        face_material = face_material[order]
        part_of_face = part_of_face[order]
        owner = owner[order]
    # the file face each cell comes from (the cells of one stay consecutive)
    face_polygon = renumbered(owner) if n_split else None
    counts = np.bincount(part_of_face, minlength=len(part_names))
    present = counts > 0
    part_start = np.concatenate([[0], np.cumsum(counts[present])]).astype(np.int64)
    part_names = tuple(n for n, p in zip(part_names, present) if p)
    notes.extend(state["notes"])

    images = [m.texture.url for m in materials if m.texture is not None and m.texture.url]
    return make_scene(path.stem, scene_positions, poly_start, poly_vert, face_material,
                      materials, source=str(path), sources=(str(path), *libraries, *images),
                      vertex_colors=vertex_colors,
                      vertex_normals=vertex_normals, uv=uv, part_start=part_start,
                      part_names=part_names, face_polygon=face_polygon, notes=tuple(notes))


# --------------------------------------------------------------------------------- lines

def _logical_lines(text: str):
    """Stripped lines with '\\' continuations joined, and each one's 1-based line number."""
    physical = text.split("\n")
    if "\\\n" not in text and "\\\r\n" not in text:
        return [ln.strip() for ln in physical], np.arange(1, len(physical) + 1)
    lines, numbers = [], []
    pending, first = None, 0
    for i, ln in enumerate(physical):
        ln = ln.rstrip("\r")
        cont = ln.endswith("\\")
        body = ln[:-1] if cont else ln
        if pending is None:
            pending, first = body, i + 1
        else:
            pending = pending + " " + body
        if not cont:
            lines.append(pending.strip())
            numbers.append(first)
            pending = None
    if pending is not None:
        lines.append(pending.strip())
        numbers.append(first)
    return lines, np.asarray(numbers)


def _classify(lines) -> np.ndarray:
    """(L,) int8 kind of each line from its keyword: _V, _VT, _VN, _F or 0 for the rest."""
    heads = np.zeros(len(lines), np.int8)
    if not lines:
        return heads
    h3 = np.array(lines, dtype="<U3")
    starts = np.char.startswith
    for kind, words in ((_V, ("v ", "v\t")), (_VT, ("vt ", "vt\t")), (_VN, ("vn ", "vn\t")),
                        (_F, ("f ", "f\t", "fo ", "fo\t"))):
        for w in words:
            heads[starts(h3, w)] = kind
    return heads


def _joined(lines, mask, keywords):
    """The selected lines as one string, each preceded by a newline, keywords blanked out."""
    joined = "\n" + "\n".join(itertools.compress(lines, mask))
    for kw in keywords:
        joined = joined.replace("\n" + kw, "\n" + " " * len(kw))
    return joined


def _layout(joined: str):
    """Bytes of ``joined``, token start offsets and the number of tokens on each line.

    Whitespace is any byte <= 32; the first byte is the newline before the first line.
    """
    data = np.frombuffer(joined.encode("ascii", errors="replace") + b"\n", np.uint8)
    ws = data <= 32
    tok = np.flatnonzero(ws[:-1] & ~ws[1:]) + 1
    nl = np.flatnonzero(data == 10)[:-1]
    counts = np.diff(np.searchsorted(tok, nl), append=len(tok))
    return data, tok, counts


def _float_values(path, joined, counts, lines, rows, lineno, what):
    """All numbers of the joined lines as float64; SceneError naming the line of a bad one."""
    try:
        values = np.array(joined.split(), dtype=np.float64)
        if len(values) == int(counts.sum()):
            return values
    except ValueError:
        pass
    for i in rows:
        for t in lines[i].split()[1:]:
            try:
                float(t)
            except ValueError:
                raise SceneError(path, f"line {lineno[i]}: malformed number {t!r} in a "
                                       f"{what}") from None
    raise SceneError(path, f"unreadable numbers in a {what} line")


def _parse_vertices(path, lines, lineno, heads):
    mask = heads == _V
    rows = np.flatnonzero(mask)
    if len(rows) == 0:
        return np.zeros((0, 3)), None
    joined = _joined(lines, mask, ("v",))
    _, _, counts = _layout(joined)
    bad = ~np.isin(counts, (3, 4, 6, 7))
    if bad.any():
        k = int(np.argmax(bad))
        raise SceneError(path, f"line {lineno[rows[k]]}: a vertex needs x y z (optionally w, "
                               f"or r g b), got {int(counts[k])} numbers")
    flat = _float_values(path, joined, counts, lines, rows, lineno, "vertex")
    if np.all(counts == 3):
        return flat.reshape(-1, 3), None
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]])
    positions = flat[offsets[:, None] + np.arange(3)]
    has_rgb = counts >= 6
    if not has_rgb.any():
        return positions, None
    colors = np.ones((len(rows), 4), np.float32)
    rgb = flat[offsets[has_rgb, None] + np.arange(3, 6)]
    # some writers store 0..255 instead of 0..1
    if rgb.size and rgb.max() > 1.0:
        rgb = rgb / 255.0
    # clipped while still float64: a huge value would overflow the float32 cast
    colors[has_rgb, :3] = np.clip(rgb, 0.0, 1.0)
    has_a = counts == 7
    if has_a.any():
        alpha = flat[offsets[has_a] + 6]
        colors[has_a, 3] = np.clip(alpha / 255.0 if alpha.max() > 1.0 else alpha, 0.0, 1.0)
    return positions, colors


def _check_coordinates(path, positions, rows_lineno):
    """NaN, infinite (also numbers too large for a double, which read as inf) and absurdly
    large coordinates are errors that name the file's line."""
    bad = ~np.isfinite(positions) | (np.abs(positions) > MAX_COORDINATE)
    if bad.any():
        k, axis = np.argwhere(bad)[0]
        value = positions[k, axis]
        what = (f"is non-finite ({value})" if not np.isfinite(value) else
                f"= {value:g} is beyond the +-{MAX_COORDINATE:g} that can be rendered reliably")
        raise SceneError(path, f"line {rows_lineno[k]}: vertex coordinate {'xyz'[axis]} {what}")


def _parse_floats(path, lines, lineno, heads, kind, width, allowed, what):
    mask = heads == kind
    rows = np.flatnonzero(mask)
    if len(rows) == 0:
        return np.zeros((0, width))
    joined = _joined(lines, mask, ("vt", "vn"))
    _, _, counts = _layout(joined)
    ok = (counts >= allowed[0]) & (counts <= allowed[-1])
    if not ok.all():
        k = int(np.argmax(~ok))
        raise SceneError(path, f"line {lineno[rows[k]]}: a {what} needs {width} numbers, "
                               f"got {int(counts[k])}")
    flat = _float_values(path, joined, counts, lines, rows, lineno, what)
    if np.all(counts == width):
        return flat.reshape(-1, width)
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]])
    out = np.zeros((len(rows), width))
    for k in range(width):
        has = counts > k
        out[has, k] = flat[offsets[has] + k]
    return out


# --------------------------------------------------------------------------------- faces

def _parse_faces(path, lines, lineno, heads, face_rows):
    """Corner counts per face and the raw v, vt, vn numbers of every corner (0 = absent).

    Corners are classified by their slashes all at once; a file whose corners do not fit
    the four OBJ forms goes through the corner-by-corner reader, which names the bad line.
    """
    joined = _joined(lines, heads == _F, ("fo", "f"))
    data, tok, corners = _layout(joined)
    n_tok = len(tok)
    slash = np.flatnonzero(data == 47)
    after = data[slash + 1]
    tok_of_slash = np.searchsorted(tok, slash, side="right") - 1
    n_slash = np.bincount(tok_of_slash, minlength=n_tok)
    n_double = np.bincount(tok_of_slash[after == 47], minlength=n_tok)
    # a slash may not start or end a corner, and "//" only stands for a missing vt
    irregular = (n_slash.max(initial=0) > 2 or np.any(data[tok] == 47) or np.any(after <= 32)
                 or np.any((n_double > 0) & ((n_double > 1) | (n_slash != 2))))
    if not irregular:
        per_corner = n_slash + 1 - n_double
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                nums = np.fromstring(joined.replace("/", " "), dtype=np.int64, sep=" ")
            irregular = len(nums) != int(per_corner.sum())
        except ValueError:  # numpy >= 2.3 raises where older versions stopped early
            irregular = True
    if irregular:
        return _parse_faces_slow(path, lines, lineno, face_rows)
    corner_of_num = np.repeat(np.arange(n_tok), per_corner)
    j = np.arange(len(nums)) - np.repeat(np.cumsum(per_corner) - per_corner, per_corner)
    # "v//vn": the second number is the normal
    role = j + ((n_double[corner_of_num] == 1) & (j >= 1))
    cv = nums[role == 0]
    cvt = np.zeros(n_tok, np.int64)
    cvn = np.zeros(n_tok, np.int64)
    has_vt = np.zeros(n_tok, bool)
    has_vn = np.zeros(n_tok, bool)
    for r, idx, has in ((1, cvt, has_vt), (2, cvn, has_vn)):
        sel = role == r
        idx[corner_of_num[sel]] = nums[sel]
        has[corner_of_num[sel]] = True
    _check_zero(path, lineno, face_rows, corners, cvt, has_vt, "texture coordinate")
    _check_zero(path, lineno, face_rows, corners, cvn, has_vn, "normal")
    return corners, cv, cvt, cvn


def _check_zero(path, lineno, face_rows, corners, idx, has, what):
    bad = has & (idx == 0)
    if bad.any():
        face = np.repeat(np.arange(len(face_rows)), corners)[int(np.argmax(bad))]
        raise SceneError(path, f"line {lineno[face_rows[face]]}: {what} index 0 is invalid "
                               "(OBJ indices start at 1)")


def _parse_faces_slow(path, lines, lineno, face_rows):
    """Corner by corner, for files with irregular face lines; reports the bad line."""
    corners = np.zeros(len(face_rows), np.int64)
    cv, cvt, cvn = [], [], []
    for f, i in enumerate(face_rows):
        toks = lines[i].split()[1:]
        corners[f] = len(toks)
        for t in toks:
            parts = t.split("/")
            try:
                if len(parts) > 3 or parts[0] == "":
                    raise ValueError
                nums = [int(p) if p != "" else None for p in parts]
            except ValueError:
                raise SceneError(path, f"line {lineno[i]}: malformed face corner {t!r}") from None
            nums += [None] * (3 - len(nums))
            for value, what in ((nums[1], "texture coordinate"), (nums[2], "normal")):
                if value == 0:
                    raise SceneError(path, f"line {lineno[i]}: {what} index 0 is invalid "
                                           "(OBJ indices start at 1)")
            cv.append(nums[0])
            cvt.append(nums[1] or 0)
            cvn.append(nums[2] or 0)
    return (corners, np.asarray(cv, np.int64), np.asarray(cvt, np.int64),
            np.asarray(cvn, np.int64))


def _resolve(path, lineno, raw, corner_row, element_rows, what):
    """0-based indices from OBJ's 1-based / negative ones; -1 where the corner has none."""
    if what != "vertex":
        absent = raw == 0
    else:
        absent = np.zeros(len(raw), bool)
        if np.any(raw == 0):
            i = int(np.argmax(raw == 0))
            raise SceneError(path, f"line {lineno[corner_row[i]]}: vertex index 0 is invalid "
                                   "(OBJ indices start at 1)")
    total = len(element_rows)
    idx = raw - 1
    neg = raw < 0
    if neg.any():
        before = np.searchsorted(element_rows, corner_row[neg])
        idx[neg] = before + raw[neg]
    bad = ~absent & ((idx < 0) | (idx >= total))
    if bad.any():
        i = int(np.argmax(bad))
        plural = {"vertex": "vertices"}.get(what, what + "s")
        raise SceneError(path, f"line {lineno[corner_row[i]]}: a face refers to {what} "
                               f"{int(raw[i])}, but there are {total} {plural}"
                               + (" before it" if raw[i] < 0 else ""))
    idx[absent] = -1
    return idx


def _split_vertices(v, vt, vn, n_v, n_vt, n_vn):
    """One scene vertex per distinct (v, vt, vn) corner, in order of the v index.

    Returns (V',) int64 first corner of each scene vertex and (N,) int64 scene vertex of
    each corner. Vertices no face uses are left out.
    """
    a, b = n_vt + 1, n_vn + 1
    if n_v * a * b >= 2 ** 62:
        _, first, inverse = np.unique(np.stack([v, vt, vn], axis=1), axis=0,
                                      return_index=True, return_inverse=True)
        return first, inverse.reshape(-1)
    key = v * (a * b) + (vt + 1) * b + (vn + 1)
    span = n_v * a * b
    if span <= max(4 * len(key), 1 << 22):
        # a dense table is linear time, where sorting the keys is not
        table = np.full(span, -1, np.int64)
        table[key[::-1]] = np.arange(len(key) - 1, -1, -1)  # first corner of each key
        used = np.flatnonzero(table >= 0)
        first = table[used]
        remap = np.empty(span, np.int64)
        remap[used] = np.arange(len(used))
        return first, remap[key]
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    return first, inverse.reshape(-1)


def _complete_normals(points, start, vert, normals):
    """Give vertices without a usable file normal (none, zero or not finite) the sum of
    their faces' normals; unit length."""
    from ..kernels.geometry import normalised_points, unit_vectors, vertex_normal_sums

    normals = np.where(np.isfinite(normals).all(axis=1, keepdims=True), normals, 0.0)
    missing = ~normals.any(axis=1)
    if missing.any():
        # normalised points: the face normals' directions and relative weights, without
        # overflow or underflow for huge or tiny models
        acc = vertex_normal_sums(normalised_points(points), start, vert)
        normals = normals.copy()
        normals[missing] = acc[missing]
    out = unit_vectors(normals)
    out[~out.any(axis=1)] = (0.0, 0.0, 1.0)
    return out


# --------------------------------------------------------------------------------- state

def _read_state_lines(path, lines, lineno, heads):
    """usemtl / o / g / mtllib lines with their line index, and notes on what was ignored."""
    usemtl, groups, libraries = [], [], []
    ignored: dict[str, int] = {}
    current_o, current_g = None, None
    for i in np.nonzero(heads == 0)[0]:
        ln = lines[i]
        if not ln or ln[0] == "#":
            continue
        parts = ln.split(None, 1)
        word, rest = parts[0], (parts[1].strip() if len(parts) > 1 else "")
        if word == "usemtl":
            usemtl.append((i, rest or "default"))
        elif word == "o":
            current_o, current_g = rest or None, None
            groups.append((i, current_o, current_g))
        elif word == "g":
            current_g = rest or None
            groups.append((i, current_o, current_g))
        elif word == "mtllib":
            libraries.append((i, rest))
        elif word in ("v", "vt", "vn", "f"):
            raise SceneError(path, f"line {lineno[i]}: '{word}' without numbers")
        else:
            ignored[word] = ignored.get(word, 0) + 1
    notes = []
    skipped = {k: n for k, n in ignored.items() if k in ("l", "p", "curv", "curv2", "surf")}
    if skipped:
        notes.append("ignored " + ", ".join(f"{n} '{k}' element(s)" for k, n in skipped.items()))
    unknown = sorted(k for k in ignored if k not in _IGNORED)
    if unknown:
        notes.append("ignored unknown statements: " + ", ".join(unknown[:8]))
    return {"usemtl": usemtl, "groups": groups, "mtllib": libraries, "notes": notes}


def _face_materials(path, state, face_rows, folder=None):
    notes: list[str] = []
    library: dict[str, Material] = {}
    found = False
    files = []
    for _, rest in state["mtllib"]:
        for mtl_path in _library_files(path, rest, folder):
            library.update(_read_mtl(mtl_path))
            files.append(str(mtl_path))
            found = True
    uses = state["usemtl"]
    if not uses:
        return (Material(),), np.zeros(len(face_rows), np.int32), notes, files
    rows = np.array([i for i, _ in uses])
    which = np.searchsorted(rows, face_rows, side="right") - 1
    names = ["default"] + [name for _, name in uses]
    chosen = which + 1  # 0 = before any usemtl
    used = np.unique(chosen)
    materials, table = [], {}
    missing = []
    for u in used:
        name = names[u]
        if name in table:
            continue
        if u == 0:
            mat = Material()
        elif name in library:
            mat = library[name]
        else:
            mat = Material(name=name)
            missing.append(name)
        table[name] = len(materials)
        materials.append(mat)
    if missing and found:
        msg = f"{path}: material(s) not defined in the .mtl: {', '.join(missing[:5])}"
        warnings.warn(msg, SceneWarning, stacklevel=3)
        notes.append(msg)
    lookup = np.array([table.get(n, 0) for n in names], np.int32)
    return tuple(materials), lookup[chosen], notes, files


def _face_parts(path, state, face_rows):
    """Part index of each face and the part names, one part per distinct o/g name."""
    groups = state["groups"]
    if not groups:
        return np.zeros(len(face_rows), np.int64), (path.stem,)
    rows = np.array([i for i, _, _ in groups])
    label_of_face = np.searchsorted(rows, face_rows, side="right")  # 0 = before any o/g
    labels = [path.stem] + [(f"{o}/{g}" if o and g else (g or o or path.stem))
                            for _, o, g in groups]
    # parts in order of first use; the same name later in the file continues the same part
    used, first = np.unique(label_of_face, return_index=True)
    names, part_of_label = [], np.zeros(len(labels), np.int64)
    index = {}
    for k in used[np.argsort(first)]:
        if labels[k] not in index:
            index[labels[k]] = len(names)
            names.append(labels[k])
        part_of_label[k] = index[labels[k]]
    return part_of_label[label_of_face], tuple(names)


def _library_files(obj_path: Path, rest: str, folder=None):
    """The .mtl files a mtllib line names (in ``folder``, by default the OBJ's own): the
    whole rest when it is one file name with spaces, else each word. Missing ones give a
    warning."""
    folder = Path(folder) if folder is not None else obj_path.parent
    rest = rest.replace("\\", "/")
    names = [rest] if (folder / rest).is_file() else rest.split()
    found = []
    for name in names:
        p = folder / name
        if p.is_file():
            found.append(p)
        else:
            warnings.warn(f"{obj_path}: material library '{name}' not found; using default "
                          "materials", SceneWarning, stacklevel=4)
    return found


_MAP_OPTION_ARGS = {"-blendu": 1, "-blendv": 1, "-bm": 1, "-boost": 1, "-cc": 1, "-clamp": 1,
                    "-imfchan": 1, "-mm": 2, "-o": 3, "-s": 3, "-t": 3, "-texres": 1,
                    "-type": 1}


def _read_mtl(mtl_path: Path) -> dict:
    """Materials of one .mtl file by name, in the VRML Material model."""
    try:
        text = mtl_path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        warnings.warn(f"{mtl_path}: cannot read ({exc.strerror}); using default materials",
                      SceneWarning, stacklevel=5)
        return {}
    out, cur = {}, None

    def finish():
        if cur is not None:
            out[cur["name"]] = _material(mtl_path, cur)

    for n, ln in enumerate(text.replace("\\\n", " ").split("\n"), 1):
        ln = ln.strip()
        if not ln or ln[0] == "#":
            continue
        parts = ln.split(None, 1)
        word, rest = parts[0], (parts[1].strip() if len(parts) > 1 else "")
        key = word.lower()
        if key == "newmtl":
            finish()
            cur = {"name": rest or "default"}
            continue
        if cur is None:
            continue
        if key in ("kd", "ka", "ks", "ke"):
            vals = _mtl_numbers(mtl_path, n, rest, word)
            if vals and rest.split()[0] not in ("spectral", "xyz"):
                cur[key] = tuple((vals * 3)[:3]) if len(vals) == 1 else tuple(vals[:3])
        elif key in ("ns", "d", "tr"):
            vals = _mtl_numbers(mtl_path, n, rest.replace("-halo", ""), word)
            if vals:
                cur[key] = vals[0]
        elif key == "map_kd":
            cur["map_kd"] = _map_file(rest)
    finish()
    return out


def _mtl_numbers(mtl_path, n, rest, word):
    toks = rest.split()
    if toks and toks[0] in ("spectral", "xyz"):
        return []
    try:
        return [float(t) for t in toks]
    except ValueError:
        raise SceneError(mtl_path, f"line {n}: malformed number in '{word} {rest}'") from None


def _map_file(rest: str) -> str:
    """The file name of a map_Kd statement, past its options."""
    toks = rest.split()
    i = 0
    while i < len(toks) and toks[i].startswith("-") and toks[i] in _MAP_OPTION_ARGS:
        limit = _MAP_OPTION_ARGS[toks[i]]
        i += 1
        taken = 0
        while i < len(toks) and taken < limit and (taken == 0 or _is_number(toks[i])):
            i += 1
            taken += 1
    return " ".join(toks[i:]).replace("\\", "/")


def _is_number(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def _material(mtl_path: Path, m: dict) -> Material:
    kd = tuple(float(np.clip(c, 0, 1)) for c in m.get("kd", (0.8, 0.8, 0.8)))
    fields = {"name": m["name"], "diffuse": kd}
    if "ka" in m:
        ka = float(np.mean(m["ka"]))
        # VRML's ambientIntensity scales the diffuse colour: Ka over Kd (the floor only keeps a
        # black Kd from dividing by zero; the result is clipped to 1 anyway)
        fields["ambient_intensity"] = float(np.clip(ka / max(float(np.mean(kd)), 1e-6), 0, 1))
    if "ks" in m:
        fields["specular"] = tuple(float(np.clip(c, 0, 1)) for c in m["ks"])
    if "ke" in m:
        fields["emissive"] = tuple(float(np.clip(c, 0, 1)) for c in m["ke"])
    if "ns" in m:
        fields["shininess"] = float(np.clip(m["ns"] / 128.0, 0, 1))
    if "d" in m:
        fields["transparency"] = float(np.clip(1.0 - m["d"], 0, 1))
    elif "tr" in m:
        fields["transparency"] = float(np.clip(m["tr"], 0, 1))
    if m.get("map_kd"):
        fields["texture"] = load_texture(mtl_path.parent / m["map_kd"], mtl_path)
    return Material(**fields)


def load_texture(image_path: Path, referrer) -> Texture | None:
    """The Texture of an image file (RGBA, top row first); None with a warning when it cannot
    be read."""
    from PIL import Image

    import io

    try:
        encoded = Path(image_path).read_bytes()
        with Image.open(io.BytesIO(encoded)) as im:
            image = np.ascontiguousarray(np.asarray(im.convert("RGBA"), dtype=np.uint8))
        return Texture(image=image, url=str(image_path), encoded=encoded)
    except (OSError, ValueError, Image.DecompressionBombError) as exc:
        reason = "not found" if isinstance(exc, FileNotFoundError) else f"unreadable ({exc})"
        warnings.warn(f"{referrer}: texture '{image_path}' {reason}; rendering without it",
                      SceneWarning, stacklevel=6)
        return None


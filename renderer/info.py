"""What ``render info SCENE`` reports: counts, bounds, materials, topology."""
from __future__ import annotations

import numpy as np


def edge_topology(scene) -> dict:
    """Edge counts after merging vertices at the same place (glTF splits them per face).

    Returns a dict with ``edges`` (distinct undirected edges), ``boundary`` (used by one
    face), ``non_manifold`` (used by three or more faces) and ``misoriented`` (shared by two
    faces that run it in the same direction).
    """
    from .kernels.geometry import merge_coincident

    vid = merge_coincident(scene.positions)[scene.poly_vert]
    start = scene.poly_start
    nxt = np.arange(1, len(vid) + 1)
    nxt[start[1:] - 1] = start[:-1]
    a, b = vid, vid[nxt]
    keep = a != b
    a, b = a[keep], b[keep]
    n = int(vid.max()) + 1 if len(vid) else 1
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * n + hi
    uniq, inv, count = np.unique(key, return_inverse=True, return_counts=True)
    forward = np.bincount(inv.reshape(-1), weights=(a < b), minlength=len(uniq))
    pair = count == 2
    misoriented = pair & (forward != 1)
    return {"edges": int(len(uniq)), "boundary": int(np.sum(count == 1)),
            "non_manifold": int(np.sum(count > 2)), "misoriented": int(np.sum(misoriented))}


def scene_info(scene, up_axis: str | None = None) -> dict:
    """A plain dict (JSON-serialisable) describing a Scene.

    Faces are counted as the scene's source gives them (an OBJ face, a glTF triangle, a
    built-in's MKPOL cell), however many convex cells a loader cut them into.

    Keys: name, vertices, faces, triangles, polygons ({vertex count: faces}), cells (the
    convex cells the faces became), cell_polygons ({vertex count: cells}) and faces_cut
    (the faces cut into more than one cell), parts
    ([{name, faces}]), bounds ({min, max, size} lists of 3 floats), materials ([{name,
    diffuse, transparency, texture: [w, h] or None, faces}]), vertex_colors,
    vertex_normals, uv (bools), closed (closed and consistently oriented, so back faces may
    be culled), topology (see :func:`edge_topology`), lights (count), notes (list of str)
    and up ({axis, reason}: the up axis a render with ``--up-axis up_axis`` assumes, and
    why).
    """
    from .model.operations import resolve_up
    from .model.source_faces import polygon_counts, polygon_sizes, runs

    axis, reason = resolve_up(scene, up_axis)
    polygons = _histogram(polygon_sizes(scene))
    parts = []
    ps = scene.part_start
    per_part = polygon_counts(scene, ps)
    for k, name in enumerate(scene.part_names):
        parts.append({"name": name, "faces": int(per_part[k])})
    lo, hi = scene.bounds()
    # every cell of a source face has its material: count each face once, by its first cell
    first = (scene.face_material if scene.face_polygon is None
             else scene.face_material[runs(scene.face_polygon)[:-1]])
    used = np.bincount(first, minlength=len(scene.materials))
    materials = []
    for k, m in enumerate(scene.materials):
        tex = m.texture
        etex = m.emissive_texture
        materials.append({
            "name": m.name,
            "diffuse": [round(float(c), 4) for c in m.diffuse],
            "transparency": round(float(m.transparency), 4),
            "texture": None if tex is None else list(tex.size),
            "faces": int(used[k]),
            "alpha_mode": m.alpha_mode,
            "gltf": bool(m.modulate),
            "alpha_cutoff": round(float(m.alpha_cutoff), 4) if m.alpha_mode == "MASK" else None,
            "unlit": bool(m.unlit),
            "single_sided": bool(m.single_sided),
            "emissive_texture": None if etex is None else list(etex.size),
            "uv_sets": sorted({t.uv_set for t in m.textures() if t is not None}),
            "approximated": list(m.approximated),
        })
    return {
        "name": scene.name,
        "vertices": int(scene.n_vertices),
        "faces": int(scene.n_polygons()),
        "triangles": int(scene.n_triangles()),
        "polygons": polygons,
        "cells": int(scene.n_faces),
        "cell_polygons": _histogram(scene.face_sizes),
        "faces_cut": (0 if scene.face_polygon is None
                      else int(np.count_nonzero(np.diff(runs(scene.face_polygon)) > 1))),
        "parts": parts,
        "bounds": {"min": [float(x) for x in lo], "max": [float(x) for x in hi],
                   "size": [float(x) for x in hi - lo]},
        "materials": materials,
        "vertex_colors": scene.vertex_colors is not None,
        "face_colors": scene.face_colors is not None,
        "vertex_normals": scene.vertex_normals is not None,
        "uv": scene.uv is not None,
        "uv_sets": scene.n_uv_sets,
        "colours": "linear light, sRGB-encoded for the picture (glTF)" if scene.linear
        else "the display's (VRML)",
        "closed": bool(scene.closed),
        "topology": edge_topology(scene),
        "lights": len(scene.lights),
        "notes": list(scene.notes),
        "up": {"axis": axis, "reason": reason},
    }


def _histogram(sizes) -> dict:
    """{vertex count: how many} of polygon sizes."""
    counts = np.bincount(sizes) if len(sizes) else np.zeros(0, np.int64)
    return {int(k): int(c) for k, c in enumerate(counts) if c}


def _g(x: float) -> str:
    return f"{x:.6g}"


def format_info(info: dict) -> str:
    """Readable text of :func:`scene_info`'s dict, one fact per line."""
    yes = {True: "yes", False: "no"}
    poly = _polygon_list(info["polygons"])
    b = info["bounds"]
    topo = info["topology"]
    lines = [
        f"scene      {info['name']}",
        f"vertices   {info['vertices']:,}",
        f"faces      {info['faces']:,} ({poly})",
    ]
    cells = info.get("cells", info["faces"])
    if cells != info["faces"]:
        cut = info.get("faces_cut", 0)
        lines.append(f"cells      {cells:,} convex ({_polygon_list(info['cell_polygons'])}): "
                     f"{_count(cut, 'face')} not convex and planar, cut into triangles")
    lines += [
        f"triangles  {info['triangles']:,} after fanning",
        f"bounds     min ({', '.join(map(_g, b['min']))})  max ({', '.join(map(_g, b['max']))})",
        f"size       {' x '.join(map(_g, b['size']))}",
        f"per vertex colours {yes[info['vertex_colors']]}, normals {yes[info['vertex_normals']]}, "
        f"texture coordinates {yes[info['uv']]}"
        + (f" ({info['uv_sets']} sets)" if info.get("uv_sets", 0) > 1 else ""),
        f"colours    {info['colours']}",
    ]
    if info.get("face_colors"):
        lines.append("per face   colours (one per face, in place of the materials' diffuse)")
    lines += [
        f"closed and consistently oriented: {yes[info['closed']]}"
        + ("" if info["closed"] else
           f" ({topo['boundary']:,} boundary, {topo['non_manifold']:,} non-manifold, "
           f"{topo['misoriented']:,} misoriented edges)"),
    ]
    up = info["up"]
    turned = "taken as it is" if up["axis"] == "+z" else "turned onto +z for viewing"
    lines.append(f"up axis    {up['axis']}: {up['reason']}; {turned}")
    if info.get("lights"):
        lines.append(f"lights     {info['lights']}")
    lines.append(f"parts      {len(info['parts'])}")
    for p in info["parts"][:20]:
        lines.append(f"  {p['name']}: {_count(p['faces'], 'face')}")
    if len(info["parts"]) > 20:
        lines.append(f"  ... and {len(info['parts']) - 20} more")
    lines.append(f"materials  {len(info['materials'])}")
    for m in info["materials"][:20]:
        extra = ""
        if m["texture"]:
            extra += f", texture {m['texture'][0]}x{m['texture'][1]}"
        if m["transparency"] and m.get("alpha_mode", "BLEND") == "BLEND":
            extra += f", transparency {m['transparency']:g}"
        if m.get("alpha_mode") == "MASK":
            extra += f", alpha mask at {m['alpha_cutoff']:g}"
        elif m.get("alpha_mode") == "OPAQUE" and m["texture"]:
            extra += ", opaque (alpha ignored)"
        elif m.get("gltf") and m.get("alpha_mode") == "BLEND":
            extra += ", alpha blended"
        if m.get("unlit"):
            extra += ", unlit"
        if m.get("emissive_texture"):
            extra += (f", emissive texture {m['emissive_texture'][0]}x"
                      f"{m['emissive_texture'][1]}")
        if [s for s in m.get("uv_sets", []) if s]:
            extra += ", texture coordinates " + "/".join(f"set {s}" for s in m["uv_sets"])
        if m.get("single_sided"):
            extra += ", single-sided"
        lines.append(f"  {m['name']}: diffuse ({', '.join(f'{c:g}' for c in m['diffuse'])})"
                     f"{extra}, {_count(m['faces'], 'face')}")
        for note in m.get("approximated", []):
            lines.append(f"    beyond VRML's model: {note}")
    if len(info["materials"]) > 20:
        lines.append(f"  ... and {len(info['materials']) - 20} more")
    for note in info["notes"]:
        lines.append(f"note: {note}")
    return "\n".join(lines)


def _polygon_list(histogram: dict) -> str:
    return ", ".join(f"{c:,} {_polygon_word(k, c)}" for k, c in sorted(histogram.items()))


def _polygon_word(k: int, n: int = 2) -> str:
    word = {3: "triangle", 4: "quad"}.get(k, f"{k}-gon")
    return word if n == 1 else word + "s"


def cells_info(scene, only=None, exclude=None) -> dict:
    """What ``render cells`` lists: the parts, and the convex cells of each (Script 10.8.4),
    as a plain dict: name, faces, cells, bodies, polygons (counts), and parts ([{name, faces,
    cells: [{name, kind 'body' or 'polygon', faces}]}]); of the faces ``--only`` and
    ``--exclude`` keep when they are given."""
    from .model.operations import cells, select

    if only or exclude:
        scene = select(scene, only, exclude)
    c = cells(scene)
    kinds = np.where(c.cell_body, "body", "polygon")
    names = c.names
    parts = []
    for p, name in enumerate(scene.part_names):
        lo, hi = np.searchsorted(c.cell_part, [p, p + 1])
        parts.append({"name": name, "faces": int(scene.part_start[p + 1] - scene.part_start[p]),
                      "cells": [{"name": names[k], "kind": str(kinds[k]),
                                 "faces": int(c.cell_faces[k])} for k in range(lo, hi)]})
    bodies = int(c.cell_body.sum())
    return {"name": scene.name, "faces": int(scene.n_faces), "cells": int(c.n_cells),
            "bodies": bodies, "polygons": int(c.n_cells) - bodies, "parts": parts}


def format_cells(info: dict, every_cell: bool = False) -> str:
    """Readable text of :func:`cells_info`: a line per part (its cells by kind, their name
    range), and with ``every_cell`` a line per cell."""
    lines = [f"scene {info['name']}: {_count(len(info['parts']), 'part')}, "
             f"{_count(info['cells'], 'convex cell')} ({_count(info['bodies'], 'body')}, "
             f"{_count(info['polygons'], 'polygon')}), {_count(info['faces'], 'face')}"]
    for part in info["parts"]:
        cells = part["cells"]
        bodies = sum(1 for c in cells if c["kind"] == "body")
        span = cells[0]["name"] if len(cells) == 1 else f"{cells[0]['name']} .. {cells[-1]['name']}"
        lines.append(f"  {part['name']}: {_count(part['faces'], 'face')}, "
                     f"{_count(len(cells), 'cell')} ({_count(bodies, 'body')}, "
                     f"{_count(len(cells) - bodies, 'polygon')}): {span}")
        if every_cell:
            for c in cells:
                lines.append(f"    {c['name']}  {c['kind']}, {_count(c['faces'], 'face')}")
    return "\n".join(lines)


def _count(n: int, word: str) -> str:
    plural = word[:-1] + "ies" if word.endswith("y") else word + "s"
    return f"{n:,} {word if n == 1 else plural}"

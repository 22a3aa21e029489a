"""The viewing pipeline end to end (§10.3.2): a Scene and options in, a picture out.

    world --view--> clip space --clip--> --divide--> NPC --cull--> --hsr--> device
          --raster--> visibility buffer --shade--> RGBA

Every stage is a function from batch to batch; this module only chooses the stages from the
options, threads the batch through them and times each one (``--stats``).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from . import batch as batch_mod
from . import clip as clip_mod
from . import cull as cull_mod
from . import project, raster, shade, transform
from .errors import RenderError
from .geometry import fan_triangles, used_bounds
from .view import ViewModel, resolve, standard_view

HSR_BACKENDS = ("zbuffer", "depthsort", "bsp")
SHADINGS = ("auto", "flat", "gouraud")
CLIP_MODES = ("none", "front", "back", "both")
FRAMES = ("fit", "window")

#: bytes per pixel the raster stage holds: visibility id, depth, float RGBA, RGBA8, bary
BYTES_PER_PIXEL = 4 + 4 + 16 + 4 + 8
MAX_PIXELS = 1 << 28


@dataclass(frozen=True)
class RenderOptions:
    view: ViewModel | str = "isometric"
    size: tuple = (800, 600)
    hsr: str = "zbuffer"
    cull: bool | None = None          # None: cull closed, consistently oriented meshes only
    clip: str = "none"                # front/back planes of the view model
    frame: str = "fit"                # fit the picture to the image, or map the window
    margin: float = 0.05
    depth_bits: int = 32
    shading: str = "auto"
    background: tuple = (1.0, 1.0, 1.0, 1.0)
    seed: int = 0
    ssaa: int = 1
    hsr_budget: float = 1.0           # scales the object-space backends' work limits


@dataclass
class Result:
    """rgba: (H, W, 4) uint8 picture. tri_id: (H, W) int32 raster triangle per pixel, -1
    for the background (at the supersampled size). tri_face: (T,) scene face of each raster
    triangle. depth: the depth buffer. stats: timings and counts."""

    rgba: np.ndarray
    tri_id: np.ndarray
    tri_face: np.ndarray
    depth: np.ndarray
    stats: dict = field(default_factory=dict)

    @property
    def face_id(self) -> np.ndarray:
        """(H, W) int64 scene face seen at each pixel, -1 for the background."""
        if len(self.tri_face) == 0:
            return np.full(self.tri_id.shape, -1, np.int64)
        return np.where(self.tri_id >= 0, self.tri_face[np.maximum(self.tri_id, 0)], -1)


class Timer:
    def __init__(self):
        self.stats = {"seconds": {}}
        self._t = time.perf_counter()

    def lap(self, stage: str):
        now = time.perf_counter()
        self.stats["seconds"][stage] = self.stats["seconds"].get(stage, 0.0) + now - self._t
        self._t = now


def check_size(width: int, height: int, ssaa: int = 1):
    """Refuse absurd image sizes before allocating anything: beyond MAX_PIXELS, or needing
    more memory than the machine has available; the message says how much it would take."""
    if width <= 0 or height <= 0:
        raise RenderError(f"image size {width}x{height} must be positive")
    pixels = width * height * ssaa * ssaa
    need = pixels * BYTES_PER_PIXEL
    what = (f"image size {width}x{height}" + (f" with {ssaa}x supersampling" if ssaa > 1 else "")
            + f" would need about {format_bytes(need)} of frame buffers")
    if pixels > MAX_PIXELS:
        raise RenderError(f"{what}; the limit is {MAX_PIXELS // 2 ** 20} Mpixels")
    available = available_memory()
    if available is not None and need > available:
        raise RenderError(f"{what}, more than the {format_bytes(available)} of memory "
                          "available; use a smaller --size or --ssaa")


def format_bytes(n: float) -> str:
    """1.5 GiB, 12.0 TiB, ...: binary units, one decimal."""
    for unit in ("KiB", "MiB", "GiB", "TiB", "PiB"):
        n /= 1024.0
        if n < 1024.0:
            break
    else:
        return f"{n / 1024.0:.3g} EiB"
    return f"{n:.1f} {unit}"


def available_memory() -> int | None:
    """Bytes this process may still allocate: the kernel's MemAvailable, capped by a
    cgroup v2 memory limit when there is one; None where neither can be read."""
    found = []
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    found.append(int(line.split()[1]) * 1024)
                    break
    except (OSError, ValueError, IndexError):
        pass
    try:
        with open("/sys/fs/cgroup/memory.max") as fh:
            limit = fh.read().strip()
        if limit != "max":
            with open("/sys/fs/cgroup/memory.current") as fh:
                found.append(int(limit) - int(fh.read().strip()))
    except (OSError, ValueError):
        pass
    return max(min(found), 0) if found else None


def view_model(view) -> ViewModel:
    if isinstance(view, ViewModel):
        return view
    try:
        return standard_view(str(view))
    except KeyError:
        raise RenderError(f"unknown view '{view}'") from None


@dataclass
class Projected:
    """A scene after the geometry stages, ready for a rasteriser or a vector exporter:
    ``polys`` are visible-side NPC polygons (in drawing order for the object-space
    backends), ``workstation`` maps them to pixels."""

    polys: object
    workstation: object
    width: int
    height: int
    ssaa: int
    shading: str
    towards_eye: np.ndarray
    two_sided: bool
    depth_test: bool
    view: ViewModel
    timer: Timer

    @property
    def stats(self) -> dict:
        return self.timer.stats


def project_scene(scene, options: RenderOptions = RenderOptions(),
                  front_to_back: bool = False) -> Projected:
    """Everything up to the device: view, clipping, culling and object-space HSR.

    With ``front_to_back`` the object-space backends order the polygons nearest first
    (for the apparent-boundary fragments of Script 10.3.7) instead of back to front.
    """
    width, height = (int(v) for v in options.size)
    ssaa = int(options.ssaa)
    check_size(width, height, ssaa)
    vm = view_model(options.view)
    if options.hsr not in HSR_BACKENDS:
        raise RenderError(f"unknown hidden-surface backend '{options.hsr}'")
    timer = Timer()
    stats = timer.stats
    W, H = width * ssaa, height * ssaa

    cull_back = scene.closed if options.cull is None else bool(options.cull)
    shading = options.shading
    if shading == "auto":
        # VRML (§10.7.3): flat for plain polygons, Gouraud where colours come per vertex
        shading = "gouraud" if scene.vertex_colors is not None else "flat"
    towards_eye = -vm.dop_world()
    two_sided = not cull_back

    # ---- world: per-vertex attributes that must survive clipping and splitting
    attr, attr_names = np.zeros((scene.n_vertices, 0)), ()
    if shading == "gouraud":
        attr, attr_names = shade.vertex_attributes(scene)
    stats["triangles_in"] = scene.n_triangles()
    stats["polygons_in"] = scene.n_faces
    clip_front = options.clip in ("front", "both")
    clip_back = options.clip in ("back", "both")
    viewing = resolve(vm, scene.bounds(), clip_front=clip_front, clip_back=clip_back)
    # near/front/back planes always; the side planes when the window is mapped literally
    # (a fitted frame holds the whole picture)
    mask = clip_mod.NEAR | clip_mod.FAR
    if options.frame == "window":
        mask |= clip_mod.SIDES
    visible_parts = _parts_in_view(scene, viewing.clip_from_world, mask, stats)
    timer.lap("prepare")

    # ---- BSP: the tree is built once per scene in world space and traversed from the eye;
    # the order survives clipping and culling, which keep the polygons' sequence
    depth_test = options.hsr == "zbuffer"
    if options.hsr == "bsp":
        # back faces of a closed mesh are left out by the traversal already (the cull
        # stage below still decides those too close to call)
        world, stats["bsp"] = bsp_order(scene, attr, attr_names, vm, options.seed,
                                        front_to_back, options.hsr_budget, cull_back)
        if visible_parts is not None:
            world = world.select(visible_parts[world.face])
        timer.lap("hsr")

    # ---- world -> clip, with the outcodes of the vertices for the clipping planes
    if options.hsr == "bsp":
        polys, codes = transform.to_clip(world, viewing.clip_from_world, mask)
    else:
        start, vert, face = scene.poly_start, scene.poly_vert, None
        if visible_parts is not None:
            face = np.flatnonzero(visible_parts)
            start, vert = batch_mod.select_csr(start, vert, face)
        polys, codes = transform.to_clip(
            scene.positions, viewing.clip_from_world, mask, start=start, vert=vert,
            face=face if face is not None else np.arange(scene.n_faces, dtype=np.int64),
            attr=attr, attr_names=attr_names)
    timer.lap("view")

    polys, cstats = clip_mod.clip(polys, mask, codes)
    cstats["triangles_out"] = polys.n_triangles()
    stats["clip"] = cstats
    timer.lap("clip")

    polys = project.to_npc(polys)
    polys, kstats = cull_mod.cull(polys, back_faces=cull_back)
    kstats["back_face_culling"] = cull_back
    stats["cull"] = kstats
    timer.lap("cull")

    # ---- depth-sort in NPC: order (and split) the visible polygons back to front
    if options.hsr == "depthsort":
        from .hsr import depthsort

        polys, stats["depthsort"] = depthsort.depth_sort(
            polys, max_work=depthsort.work_limit(polys.n_faces, options.hsr_budget))
        if front_to_back:
            polys = polys.select(np.arange(polys.n_faces - 1, -1, -1))
        timer.lap("hsr")

    # ---- workstation transformation
    if options.frame == "window":
        umin, vmin, umax, vmax = vm.window
        ws = project.window_workstation(W, H, (umax - umin) / (vmax - vmin))
    else:
        ws = project.fit_workstation(used_bounds(polys.xyzw, polys.vert)[:, :2], W, H,
                                     options.margin)
    timer.lap("device")
    return Projected(polys, ws, W, H, ssaa, shading, towards_eye, two_sided, depth_test, vm,
                     timer)


def render(scene, options: RenderOptions = RenderOptions()) -> Result:
    """Render one view of a scene into an RGBA picture."""
    pr = project_scene(scene, options)
    polys, ws, W, H, ssaa = pr.polys, pr.workstation, pr.width, pr.height, pr.ssaa
    shading, towards_eye, two_sided, timer = pr.shading, pr.towards_eye, pr.two_sided, pr.timer
    stats, vm = pr.stats, pr.view
    tri, tri_poly = fan_triangles(polys.start, polys.vert)
    stats["triangles_raster"] = len(tri)
    timer.lap("device")

    # the workstation transformation is applied while snapping vertices to the pixel grid
    frame = raster.rasterize(polys.xyzw, tri, W, H, depth_test=pr.depth_test,
                             depth_bits=options.depth_bits, want_bary=shading == "gouraud",
                             workstation=ws)
    timer.lap("raster")

    background = np.asarray(options.background, np.float32)
    tri_face = polys.face[tri_poly]
    if shading == "gouraud":
        lit = shade.light_vertices(polys.attr, towards_eye, two_sided)
        rgba = shade.to_rgba8(shade.resolve_gouraud(frame.tri_id, frame.bary, tri, lit,
                                                    background), ssaa)
    else:
        # one colour per scene face, in scene order (the pieces of a split face share it)
        face_rgb = shade.face_lighting(scene, towards_eye, two_sided)
        if ssaa == 1:
            rgba = shade.resolve_flat8(frame.tri_id, tri_face, face_rgb, background)
        else:
            rgba = shade.to_rgba8(shade.resolve_flat(frame.tri_id, tri_face, face_rgb,
                                                     background), ssaa)
    timer.lap("shade")

    stats["seconds"]["total"] = sum(v for k, v in stats["seconds"].items())
    stats["pixels"] = W * H
    stats["shading"] = shading
    stats["view"] = vm.name
    return Result(rgba=rgba, tri_id=frame.tri_id, tri_face=tri_face, depth=frame.depth,
                  stats=stats)


def bsp_tree(scene, attr, attr_names: tuple, seed: int, budget: float = 1.0):
    """The scene's BSP tree for this attribute layout (``attr`` per scene vertex), built on
    first use (within ``budget`` times the default work limits) and kept."""
    from .hsr.bsp import BSPTree

    key = ("bsp", seed, tuple(attr_names))
    if key not in scene.cache:
        world = batch_mod.from_scene(scene).replace(attr=attr, attr_names=tuple(attr_names))
        scene.cache[key] = BSPTree.build(world, seed=seed, budget=budget)
    return scene.cache[key]


def bsp_order(scene, attr, attr_names: tuple, vm: ViewModel, seed: int,
              front_to_back: bool = False, budget: float = 1.0, cull_back: bool = False):
    """World polygons back to front (Script 10.3.8) or front to back (Script 10.3.9) from
    the view model's eye, without the clear back faces when ``cull_back``."""
    tree = bsp_tree(scene, attr, attr_names, seed, budget)
    ordered = tree.order(vm.eye_world(), front_to_back=front_to_back, cull_back=cull_back)
    return ordered, dict(tree.stats)


def fragments(scene, options: RenderOptions = RenderOptions()):
    """The exact visible fragments of a view in device coordinates (Script 10.3.7): the
    polygons front to back, each minus the apparent boundary of those before it."""
    if options.hsr not in ("bsp", "depthsort"):
        raise RenderError("visible fragments need an object-space backend "
                          "(--hsr bsp or --hsr depthsort)")
    from .hsr.fragments import pair_limit, visible_fragments

    pr = project_scene(scene, options, front_to_back=True)
    device = project.to_device(pr.polys, pr.workstation)
    frags = visible_fragments(device, max_pairs=pair_limit(device.n_faces, options.hsr_budget))
    pr.timer.lap("fragments")
    frags.stats.update(pr.stats)
    return frags


def _parts_in_view(scene, clip_from_world, mask, stats):
    """(F,) bool of faces whose part's bounding box is not wholly outside one of the
    clipping planes in ``mask``, or None when no part is culled (hierarchical culling,
    §10.3.2)."""
    ps = scene.part_start
    stats["parts_culled"] = 0
    if ps is None or len(ps) <= 2:
        return None
    boxes = part_boxes(scene)
    corners = np.array([[i & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], float)
    pts = boxes[:, 0, None, :] + corners[None] * (boxes[:, 1] - boxes[:, 0])[:, None, :]
    h = np.concatenate([pts, np.ones(pts.shape[:2] + (1,))], axis=2) @ clip_from_world.T
    planes = clip_mod.PLANES[[p for p in range(6) if mask & (1 << p)]]
    d = h @ planes.T  # (P, 8, planes)
    out = np.any(np.all(d < 0, axis=1), axis=1)
    if not out.any():
        return None
    stats["parts_culled"] = int(out.sum())
    return np.repeat(~out, np.diff(ps))


def part_boxes(scene) -> np.ndarray:
    """(P, 2, 3) bounding box of each part's vertices (kept with the scene)."""
    if "part_boxes" not in scene.cache:
        ps = scene.part_start
        boxes = np.zeros((len(ps) - 1, 2, 3))
        for p in range(len(ps) - 1):  # one step per scene-graph node, not per polygon
            v = scene.poly_vert[scene.poly_start[ps[p]]:scene.poly_start[ps[p + 1]]]
            boxes[p] = used_bounds(scene.positions, v)
        scene.cache["part_boxes"] = boxes
    return scene.cache["part_boxes"]

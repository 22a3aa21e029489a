"""The viewing pipeline end to end (§10.3.2): a scene and options in, what the output
format needs out (a picture, exact visible fragments, ordered polygons).

A render is a list of named stages, built from the options and the scene by ``stages``,
leaving out those that would do nothing (as Mesa's draw module builds its pipe):

    [parts] -> world | bsp -> [light] -> view -> clip -> project -> cull -> [depthsort]
            -> device
            -> raster -> shade                        (a picture: z-buffer or painter's)
            -> fragments | ordered -> colour          (vector outputs, Script 10.3.7)
                                                      (3D outputs: device frames the view)

- parts: hierarchical culling of scene-graph nodes by their boxes (scenes of several parts);
- world: the scene's polygons as a world batch with the vertex columns shading needs;
  bsp: the same batch in the order of the scene's BSP tree from the eye (§10.3.5);
  light: Gouraud's lit vertices as columns of the batch, before anything is cut (§10.6);
- view: world -> clip space, with the clipping outcodes; clip: homogeneous clipping;
  project: the divide to NPC; cull: back faces and edge-on polygons;
- depthsort: Newell's order in NPC (§10.3.4); device: the workstation transformation;
- raster: the visibility buffer; shade: colours from it; fragments: the exact visible parts;
  ordered: the polygons back to front in device coordinates; colour: the vector picture of
  either, coloured by the shading stage (renderer/export/vector.py).

Each stage is a function of the :class:`Work` of one render that replaces its batch (or adds
the frame, the picture, the fragments); ``run`` threads the work through the list and times
every stage (``--stats`` prints the list it ran).
"""
from __future__ import annotations

import time
import warnings
from collections import Counter
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .shading import attributes
from .stages import clip as clip_mod
from .stages import cull as cull_mod
from .shading import light as light_mod
from .model import operations
from .shading import stage as picture, shade
from .stages import project, raster, transform
from .shading import face_colours
from .model.batch import FaceTable, Polys, from_scene
from .errors import RenderError, RenderWarning
from .export import Need
from .kernels.geometry import fan_triangles, used_bounds
from .runtime.memory import check_size, reuse_freed_buffers
from .options import HSR, ClipPlanes, Frame, RenderOptions, Shading
from .stages.view import Viewing, carried, resolve

#: how many times each stage has run in this process (for tests and reports)
STAGE_RUNS: Counter = Counter()
#: called as hook(work, stage) after each stage has run (progress bars)
STAGE_HOOKS: list = []

# frames of one process reuse each other's freed buffers instead of faulting in new pages
reuse_freed_buffers()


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


@dataclass
class Work:
    """One render on its way through the stages.

    Set up by ``prepare``: the scene, the options, the view model resolved against the
    scene (``viewing``), the shading, culling and clipping choices, the image size in
    samples (``width`` x ``height`` = size x ssaa), the lighting and the per-vertex
    attribute columns. Filled in by the stages: ``polys`` (the batch, in the space the last
    stage left it), ``codes`` (outcodes after ``view``), ``visible`` (faces not culled by
    their part's box), ``workstation``, ``tri``/``tri_poly``/``frame`` (raster), ``rgba``
    (shade), ``fragments``.
    """

    scene: object
    options: RenderOptions
    viewing: Viewing
    shading: Shading
    cull_back: bool
    mask: int
    width: int
    height: int
    ssaa: int
    lighting: shade.Lighting
    attr: np.ndarray
    attr_names: tuple
    front_to_back: bool = False
    mesh: object = None
    edges: bool = False
    one_sided: np.ndarray | None = None
    see_through: np.ndarray | None = None
    polys: Polys | None = None
    codes: np.ndarray | None = None
    visible: np.ndarray | None = None
    workstation: project.Workstation | None = None
    tri: np.ndarray | None = None
    tri_poly: np.ndarray | None = None
    frame: raster.Frame | None = None
    rgba: np.ndarray | None = None
    fragments: object = None
    picture: object = None
    tree: object = None
    stats: dict = field(default_factory=lambda: {"seconds": {}})

    @property
    def hsr(self) -> HSR:
        return self.options.backend


@dataclass(frozen=True)
class Stage:
    name: str
    run: Callable[[Work], None]


def prepare(scene, options: RenderOptions = RenderOptions(), front_to_back: bool = False) -> Work:
    """The set-up of one render: sizes checked, the view model carried onto the scene and
    resolved against its bounds, the shading, culling and clipping planes chosen, the
    lighting described. The scene operations the options ask for (texture, up axis,
    selection, explosion, section) are applied first, here, so that every entry point and
    backend sees one derived scene."""
    scene = face_colours.readable(scene, options)
    source, scene = scene, operations.apply(scene, options)
    width, height = options.size
    ssaa = options.ssaa
    check_size(width, height, ssaa)
    # a standard perspective is the house's, carried onto this scene (SPEC §3); the work's
    # options hold the carried model, which every stage after this one reads
    vm = carried(options.view_model, scene.bounds())
    if vm is not options.view_model:
        options = options.replace(view_model=vm)
    cull_back = scene.closed if options.cull is None else bool(options.cull)
    # glTF's single-sided materials cull their own back faces, unless --no-cull says not to
    one_sided = None if cull_back or options.cull is False else single_sided_faces(scene)
    shading = choose_shading(scene, options)
    lights = light_mod.render_lights(scene.lights, options)
    if scene.linear:
        from .kernels.srgb import linear_lights

        lights = linear_lights(lights)
    lights = light_mod.light_table(lights)
    # a vector picture fills each path with one colour (``vector``): its textures are never
    # sampled, so they are not packed
    if _draws_vectors(options):
        atlas, texture_index, textured = None, None, False
    else:
        atlas, texture_index = attributes.scene_textures(scene)
        textured = atlas is not None and bool(attributes.textured_faces(scene).any())
    mesh, attr, attr_names = attributes.layout(
        scene, smooth=shading is not Shading.FLAT, lit_per_vertex=shading is Shading.GOURAUD,
        crease=options.crease, textured=textured)
    clip_front = options.clip in (ClipPlanes.FRONT, ClipPlanes.BOTH)
    clip_back = options.clip in (ClipPlanes.BACK, ClipPlanes.BOTH)
    viewing = resolve(vm, scene.bounds(), clip_front=clip_front, clip_back=clip_back)
    # near/front/back planes always; the side planes when the window is mapped literally
    # (a fitted frame holds the whole picture)
    mask = clip_mod.NEAR | clip_mod.FAR
    if options.framing is Frame.WINDOW:
        mask |= clip_mod.SIDES
    two_sided = not cull_back
    spec = shade.REFLECTION if options.specular == "reflection" else shade.HALFWAY
    lighting = shade.Lighting.of(scene, lights, vm.eye_world(), two_sided, spec,
                                 atlas if textured else None, texture_index)
    # outlines by default with flat shading, and in a drawing of lines only
    edges = (options.edges if options.edges is not None
             else shading is Shading.FLAT or options.lines_only)
    work = Work(scene=scene, options=options, viewing=viewing, shading=shading,
                cull_back=cull_back, mask=mask, width=width * ssaa, height=height * ssaa,
                ssaa=ssaa, lighting=lighting, attr=attr, attr_names=attr_names,
                front_to_back=front_to_back, mesh=mesh, edges=bool(edges),
                one_sided=one_sided)
    work.stats.update(triangles_in=scene.n_triangles(), polygons_in=scene.n_faces,
                      view=vm.name, shading=shading.value)
    if scene is not source:
        work.stats["operations"] = operations.summary(source, options)
    return work


def choose_shading(scene, options: RenderOptions) -> Shading:
    """The shading asked for, or for ``auto`` the one VRML implies (§10.7.3, SPEC §8): flat
    for plain polygons, Gouraud where the scene gives normals or colours per vertex or a
    crease angle is given."""
    if options.shading is not Shading.AUTO:
        return options.shading
    smooth = (scene.vertex_colors is not None or scene.vertex_normals is not None
              or options.crease is not None)
    return Shading.GOURAUD if smooth else Shading.FLAT


def stages(work: Work, need: Need = Need.RASTER) -> list[Stage]:
    """The stages of one render, in order, without those that would do nothing."""
    # a 3D output keeps the scene itself: its stages only frame the view (no backend)
    hsr = None if need is Need.WORLD else work.hsr
    ps = work.scene.part_start
    out = []
    if ps is not None and len(ps) > 2:
        out.append(Stage("parts", _parts))
    out.append(Stage("bsp", _bsp) if hsr is HSR.BSP else Stage("world", _world))
    if (need is Need.RASTER and work.shading is Shading.GOURAUD
            and not work.lighting.unlit):
        out.append(Stage("light", _light))
    out += [Stage("view", _view), Stage("clip", _clip), Stage("project", _project),
            Stage("cull", _cull)]
    if hsr is HSR.DEPTHSORT:
        out.append(Stage("depthsort", _depthsort))
    out.append(Stage("device", _device))
    if need is Need.RASTER:
        out += [Stage("raster", _raster), Stage("shade", _shade)]
    elif need is Need.FRAGMENTS:
        out.append(Stage("fragments", _fragments))
    elif need is Need.ORDERED:
        out.append(Stage("ordered", _ordered))
    if need in (Need.FRAGMENTS, Need.ORDERED) and _draws_vectors(work.options):
        out.append(Stage("colour", _colour))
    return out


def run(work: Work, stage_list: list[Stage]) -> Work:
    """Thread ``work`` through the stages, timing each one."""
    seconds = work.stats["seconds"]
    work.stats["stages"] = [s.name for s in stage_list]
    t = time.perf_counter()
    for stage in stage_list:
        stage.run(work)
        STAGE_RUNS[stage.name] += 1
        for hook in STAGE_HOOKS:
            hook(work, stage)
        now = time.perf_counter()
        seconds[stage.name] = seconds.get(stage.name, 0.0) + now - t
        t = now
    seconds["total"] = sum(v for k, v in seconds.items() if k != "total")
    return work


def render(scene, options: RenderOptions = RenderOptions()) -> Result:
    """Render one view of a scene into an RGBA picture."""
    t = time.perf_counter()
    work = prepare(scene, options)
    work.stats["seconds"]["setup"] = time.perf_counter() - t
    run(work, stages(work, Need.RASTER))
    work.stats["pixels"] = work.width * work.height
    # the stages' own array (a read-only one of the scene is copied): no gather to hand out
    tri_face = picture.triangle_faces(work)
    if work.scene.source_face is not None:
        # the faces of the scene the caller gave, not of the one the operations derived
        tri_face = work.scene.source_face[tri_face]
    return Result(rgba=work.rgba, tri_id=work.frame.tri_id, tri_face=tri_face,
                  depth=work.frame.depth, stats=work.stats)


def fragments(scene, options: RenderOptions = RenderOptions()):
    """The exact visible fragments of a view in device coordinates (Script 10.3.7): the
    polygons front to back, each minus the apparent boundary of those before it."""
    if options.backend is HSR.ZBUFFER:
        raise RenderError("visible fragments need an object-space backend "
                          "(--hsr bsp or --hsr depthsort)")
    t = time.perf_counter()
    work = prepare(scene, options, front_to_back=True)
    work.stats["seconds"]["setup"] = time.perf_counter() - t
    run(work, stages(work, Need.FRAGMENTS))
    frags = work.fragments
    frags.stats.update(work.stats)
    return frags


def ordered(scene, options: RenderOptions = RenderOptions()) -> Work:
    """The visible-side polygons of a view in device coordinates, back to front (what a
    painter draws), with the work that made them (its lighting and stats)."""
    if options.backend is HSR.ZBUFFER:
        raise RenderError("polygons in order need an object-space backend "
                          "(--hsr bsp or --hsr depthsort)")
    t = time.perf_counter()
    work = prepare(scene, options)
    work.stats["seconds"]["setup"] = time.perf_counter() - t
    return run(work, stages(work, Need.ORDERED))


def vector_picture(scene, options: RenderOptions):
    """The vector picture of a view (``vector.VectorPicture``): the exact visible fragments,
    or every polygon back to front when ``--vector painter`` or a translucent fill asks
    for it, coloured by the shading stage."""
    from .export.vector import painter_needed

    if options.backend is HSR.ZBUFFER:
        raise RenderError("a vector picture needs an object-space backend "
                          "(--hsr bsp or --hsr depthsort)")
    painter = painter_needed(scene, options)
    t = time.perf_counter()
    work = prepare(scene, options, front_to_back=not painter)
    work.stats["seconds"]["setup"] = time.perf_counter() - t
    run(work, stages(work, Need.ORDERED if painter else Need.FRAGMENTS))
    return work.picture


def world_view(scene, options: RenderOptions):
    """The scene with the view framed as the picture of these options would frame it
    (``camera.SceneView``), for 3D outputs."""
    from .stages.camera import SceneView

    t = time.perf_counter()
    work = prepare(scene, options)
    work.stats["seconds"]["setup"] = time.perf_counter() - t
    run(work, stages(work, Need.WORLD))
    return SceneView.of(work)


def produce(scene, options: RenderOptions):
    """What the options' output format needs from the pipeline: a Result, a vector picture
    (visible fragments or polygons in order, coloured), or the scene and its framed view
    for a 3D format."""
    need = options.exporter.needs
    if need is Need.RASTER:
        return render(scene, options)
    if need in (Need.FRAGMENTS, Need.ORDERED):
        return vector_picture(scene, options)
    return world_view(scene, options)


def export(scene, options: RenderOptions) -> tuple[bytes, dict]:
    """The bytes of the options' output format for ``scene``, and the stats of the render
    (the encoding timed as the stage ``encode``)."""
    return export_frames(scene, options.frames())


def export_frames(scene, frames: list) -> tuple[bytes, dict]:
    """One file of several frames (the views of a movie, the steps of an orbit): each
    RenderOptions of ``frames`` rendered in turn, all written by the first one's exporter.
    Returns the bytes and the stats of the first frame (``frames`` the count)."""
    exporter = frames[0].exporter
    if any(f.exporter is not exporter for f in frames):
        raise RenderError("the frames of one file must all be in one format")
    products = [produce(scene, f) for f in frames]
    stats = getattr(products[0], "stats", None)
    stats = stats if isinstance(stats, dict) else {"seconds": {}}
    t = time.perf_counter()
    data = exporter.encode(products, frames[0])
    stats.setdefault("seconds", {})["encode"] = time.perf_counter() - t
    if len(frames) > 1:
        stats["frames"] = len(frames)
    return data, stats


# ---- the stages ----------------------------------------------------------------------------

def _parts(w: Work):
    w.visible = _parts_in_view(w.scene, w.viewing.clip_from_world, w.mask, w.stats)


def _world(w: Work):
    scene, mesh = w.scene, w.mesh
    start, vert, face = batch_polygons(scene, mesh, w.attr_names)
    polys = Polys(xyzw=mesh.positions, attr=w.attr, start=start, vert=vert, face=face,
                  space="world", attr_names=w.attr_names, faces=face_table(scene))
    w.polys = polys if w.visible is None else polys.select(w.visible[face])


def _bsp(w: Work):
    # the tree is built once per scene in world space and traversed from the eye; back
    # faces of a closed mesh are left out by the traversal already (the cull stage still
    # decides those too close to call); the order survives clipping and culling, which keep
    # the polygons' sequence
    o = w.options
    tree = bsp_tree(w.scene, w.attr, w.attr_names, o.seed, o.hsr_budget, mesh=w.mesh)
    ordered = tree.order(o.view_model.eye_world(), front_to_back=w.front_to_back,
                         cull_back=w.cull_back)
    w.tree = tree
    w.stats["bsp"] = dict(tree.stats)
    ordered = ordered.replace(faces=face_table(w.scene))
    w.polys = ordered if w.visible is None else ordered.select(w.visible[ordered.face])


def _light(w: Work):
    # Gouraud's vertex colours (eq. 10.13), lit in world space before clipping or a backend
    # cuts a polygon: a vertex made on an edge takes the colours of the edge's ends,
    # interpolated as the polygon's pixels are (§10.6), and is never lit on its own; the
    # colours replace the normals, which nothing after needs
    polys, lighting = w.polys, w.lighting
    if w.tree is not None:
        # the tree's vertices come from the scene's: light those, and carry them through
        # the splits and seams that made the others
        mesh = Polys(xyzw=w.mesh.positions, attr=w.attr, start=w.scene.poly_start,
                     vert=w.mesh.poly_vert, face=face_ids(w.scene), space="world",
                     attr_names=w.attr_names, faces=face_table(w.scene))
        lit = shade.light_vertices(mesh, lighting, mesh.xyzw, shade.vertex_materials(mesh))
        columns, names = shade.vertex_light_columns(lit)
        columns = w.tree.carry(columns)
    else:
        lit = shade.light_vertices(polys, lighting, np.asarray(polys.xyzw)[:, :3],
                                   shade.vertex_materials(polys))
        columns, names = shade.vertex_light_columns(lit)
    keep = [k for k, n in enumerate(polys.attr_names) if n not in attributes.NORMAL_COLUMNS]
    w.polys = polys.replace(attr=np.column_stack([polys.attr[:, keep], columns]),
                            attr_names=tuple(polys.attr_names[k] for k in keep) + names)


def _view(w: Work):
    w.polys, w.codes = transform.to_clip(w.polys, w.viewing.clip_from_world, w.mask)


def _clip(w: Work):
    w.polys, cstats = clip_mod.clip(w.polys, w.mask, w.codes)
    cstats["triangles_out"] = w.polys.n_triangles()
    w.stats["clip"] = cstats


def _project(w: Work):
    # the clip-space positions are the view stage's (or the clipper's) own new array
    affine = bool(np.array_equal(w.viewing.clip_from_world[3], [0.0, 0.0, 0.0, 1.0]))
    w.polys = project.to_npc(w.polys, in_place=True, unit_w=affine)


def _cull(w: Work):
    n_in = w.polys.n_faces
    w.polys, kstats = cull_mod.cull(w.polys, back_faces=w.cull_back, one_sided=w.one_sided)
    kstats["back_face_culling"] = w.cull_back
    if w.one_sided is not None:
        kstats["single_sided_faces"] = int(w.one_sided.sum())
    w.stats["cull"] = kstats
    if w.cull_back and n_in and kstats["culled"] == n_in and w.options.cull is None:
        warnings.warn("every face in view was culled as a back face, so the picture is "
                      "empty: is the eye inside the closed mesh? --no-cull draws the inside",
                      RenderWarning, stacklevel=2)
    elif w.one_sided is not None and n_in and kstats["culled"] == n_in:
        warnings.warn("every face in view is the back of a single-sided material (glTF's "
                      "doubleSided false), culled, so the picture is empty: the view looks "
                      "at the model from behind; --no-cull draws the backs",
                      RenderWarning, stacklevel=2)


def _depthsort(w: Work):
    from .hsr import depthsort

    polys, w.stats["depthsort"] = depthsort.depth_sort(
        w.polys, max_work=depthsort.work_limit(w.polys.n_faces, w.options.hsr_budget),
        max_splits=depthsort.split_limit(w.polys.n_faces, w.options.hsr_budget))
    if w.front_to_back:
        polys = polys.select(np.arange(polys.n_faces - 1, -1, -1))
    w.polys = polys


def _device(w: Work):
    if w.options.framing is Frame.WINDOW:
        umin, vmin, umax, vmax = w.options.view_model.window
        w.workstation = project.window_workstation(w.width, w.height,
                                                   (umax - umin) / (vmax - vmin))
    else:
        box = used_bounds(w.polys.xyzw, w.polys.vert)[:, :2]
        w.workstation = project.fit_workstation(box, w.width, w.height, w.options.margin)


def _raster(w: Work):
    w.tri, w.tri_poly = fan_triangles(w.polys.start, w.polys.vert)
    w.stats["triangles_raster"] = len(w.tri)
    # the workstation transformation is applied while snapping vertices to the pixel grid;
    # transparent triangles are kept for the shade stage, which peels them
    w.frame = picture.rasterize(w)


def _shade(w: Work):
    w.rgba = picture.shade_frame(w)


def _fragments(w: Work):
    from .hsr.fragments import pair_limit, visible_fragments

    device = project.to_device(w.polys, w.workstation)
    w.fragments = visible_fragments(device, max_pairs=pair_limit(device.n_faces,
                                                                 w.options.hsr_budget))


def _ordered(w: Work):
    w.polys = project.to_device(w.polys, w.workstation)


def _colour(w: Work):
    from .export.vector import colour

    w.picture = colour(w)


def _draws_vectors(options) -> bool:
    """Whether the options' output format draws a vector picture (the colour stage)."""
    return options.exporter.needs in (Need.FRAGMENTS, Need.ORDERED)


# ---- per-scene data, computed once and kept with the scene ---------------------------------

def face_table(scene) -> FaceTable:
    """The scene's faces as the batch carries them: the unit normals they are lit with
    (their source faces', ``source_faces.lit_normals``) and materials."""
    if "face_table" not in scene.cache:
        from .model.source_faces import lit_normals

        scene.cache["face_table"] = FaceTable(normal=lit_normals(scene),
                                              material=scene.face_material)
    return scene.cache["face_table"]


def batch_polygons(scene, mesh, attr_names: tuple) -> tuple:
    """The world batch's polygons over the vertices of ``mesh``: CSR offsets, vertex
    indices and scene face ids (kept with the scene). The scene's cells as they are; or,
    when the batch carries columns to interpolate (normals, colours, texture coordinates)
    and some cells have more than three corners, the triangles the rasteriser would fan
    them into: the picture of a cell is the picture of its fan, and a piece that clipping
    or a backend cuts from it then lies in one of those triangles, so that its columns are
    interpolated as the whole cell's pixels there are (the pieces of a quad fanned again on
    their own would bend its Gouraud colours and Phong normals along other diagonals)."""
    if not fans_cells(scene, attr_names):
        return scene.poly_start, mesh.poly_vert, face_ids(scene)
    key = ("fanned", id(mesh))
    if key not in scene.cache:
        tri, poly = fan_triangles(np.ascontiguousarray(scene.poly_start, np.int64),
                                  np.ascontiguousarray(mesh.poly_vert, np.int64))
        start = np.arange(0, 3 * len(tri) + 1, 3, dtype=np.int64)
        scene.cache[key] = (start, np.ascontiguousarray(tri.reshape(-1)), poly, mesh)
    start, vert, face, _ = scene.cache[key]
    return start, vert, face


def fans_cells(scene, attr_names: tuple) -> bool:
    """Whether the world batch of a layout with columns ``attr_names`` holds the fan
    triangles of the scene's cells (``batch_polygons``)."""
    return bool(attr_names) and scene.n_triangles() != scene.n_faces
def single_sided_faces(scene) -> np.ndarray | None:
    """(F,) bool of the faces whose material culls its back faces (glTF's doubleSided
    false), or None when none does (kept with the scene)."""
    if "single_sided" not in scene.cache:
        sided = np.array([m.single_sided for m in scene.materials], bool)
        faces = sided[scene.face_material] if sided.any() else None
        scene.cache["single_sided"] = faces if faces is not None and faces.any() else None
    return scene.cache["single_sided"]


def face_ids(scene) -> np.ndarray:
    """(F,) int64 0, 1, ..., F - 1, read-only, kept with the scene (the world batch's
    ``face``: a new 8 MB array per frame of a million faces otherwise)."""
    if "face_ids" not in scene.cache:
        ids = np.arange(scene.n_faces, dtype=np.int64)
        ids.setflags(write=False)
        scene.cache["face_ids"] = ids
    return scene.cache["face_ids"]


def bsp_tree(scene, attr, attr_names: tuple, seed: int, budget: float = 1.0, mesh=None):
    """The scene's BSP tree for this attribute layout (``attr`` per vertex of ``mesh``, a
    ``normals.ShadingMesh``, or of the scene), built on first use (within ``budget`` times the
    default work limits) and kept."""
    from .hsr.bsp import BSPTree

    split = mesh is not None and mesh.source is not None
    key = ("bsp", seed, tuple(attr_names)) + ((id(mesh),) if split else ())
    if key not in scene.cache:
        world = from_scene(scene, attr, attr_names)
        if split:
            xyzw = np.ones((len(mesh.positions), 4))
            xyzw[:, :3] = mesh.positions
            world = world.replace(xyzw=xyzw, vert=mesh.poly_vert)
        if mesh is not None and fans_cells(scene, tuple(attr_names)):
            start, vert, face = batch_polygons(scene, mesh, tuple(attr_names))
            world = world.replace(start=start, vert=vert, face=face)
        scene.cache[key] = BSPTree.build(world, seed=seed, budget=budget)
        STAGE_RUNS["bsp build"] += 1
    return scene.cache[key]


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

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

``prepare`` decides everything once, into a frozen :class:`Setup` (the derived scene, the
view resolved against it, the backend, shading and lighting, and every option value a stage
reads). Each :class:`Stage` is a function ``run(setup, *inputs) -> {product: value}`` that
names the products it takes and gives; ``run`` hands each stage what it takes from the
:class:`Flow` of the products so far, adds what it gives, and times every stage (``--stats``
prints the list it ran). No stage reads the options.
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
from .stages import project, transform
from .shading import face_colours
from .shading.choice import choose_shading
from .model.batch import FaceTable, Polys, from_scene
from .model.derived import ahead, derived
from .model.scene import coincident_vertices
from .errors import RenderError, RenderWarning
from .enums import Need
from .kernels.geometry import fan_triangles, used_bounds
from .runtime.memory import check_size
from .enums import HSR, ClipPlanes, Frame, Shading
from .options import RenderOptions
from .stages.view import Viewing, carried, resolve

#: how many times each stage has run in this process (for tests and reports)
STAGE_RUNS: Counter = Counter()
#: called as hook(work, stage) after each stage has run (progress bars)
STAGE_HOOKS: list = []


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


@dataclass(frozen=True)
class Setup:
    """What ``prepare`` decided for one render: the derived scene, the view model carried
    onto it and resolved against its bounds (``viewing``), the backend, shading, culling and
    clipping choices, the image size in samples (``width`` x ``height`` = size x ssaa), the
    lighting, the per-vertex attribute columns, and every option value a stage reads. No
    stage reads the options; none changes this."""

    scene: object
    viewing: Viewing
    view_model: object
    backend: HSR | None
    shading: Shading
    cull_back: bool
    #: --cull / --no-cull as given (None: decided by the scene's closedness)
    cull_asked: bool | None
    one_sided: np.ndarray | None
    mask: int
    width: int
    height: int
    ssaa: int
    size: tuple
    framing: Frame
    margin: float
    lighting: shade.Lighting
    attr: np.ndarray
    attr_names: tuple
    mesh: object
    edges: bool
    front_to_back: bool
    seed: int
    hsr_budget: float
    depth_bits: int
    background: tuple
    line_color: tuple
    line_width: float
    crease: float | None
    fill: tuple | None
    #: --hidden-lines ('none', 'dashed', 'solid'), their colour, and --lines-only
    hidden_lines: str
    hidden_line_color: tuple
    lines_only: bool
    #: the lights a 3D file holds (the scene's and the options'), and whether it asks for
    #: a headlight
    lights: tuple
    headlight: bool
    vrml_ortho: bool
    #: --threads: how many threads the kernels use (None: numba's count)
    threads: int | None = None
    #: the output format's name, and how a vector picture is drawn (None for the others)
    format_name: str = "png"
    vector_style: object = None


@dataclass(frozen=True)
class Flow:
    """The products of the stages run so far for one render (``run`` adds each stage's),
    with its set-up: an attribute that is no product is the set-up's."""

    setup: Setup
    stats: dict
    visible: np.ndarray | None = None
    polys: Polys | None = None
    codes: np.ndarray | None = None
    tree: object = None
    workstation: project.Workstation | None = None
    raster: object = None
    rgba: np.ndarray | None = None
    fragments: object = None
    picture: object = None

    def __getattr__(self, name):
        if name == "setup" or name.startswith("__"):  # not made yet (a copy being built)
            raise AttributeError(name)
        return getattr(self.setup, name)

    def adding(self, products: dict) -> "Flow":
        """This flow with ``products`` (fields of it) added or replaced: a new Flow, made
        without the dataclass's checks (a stage's products are per frame)."""
        flow = object.__new__(Flow)
        flow.__dict__.update(self.__dict__)
        flow.__dict__.update(products)
        return flow

    @property
    def frame(self):
        """The raster stage's visibility buffer (``raster.Frame``), None before it."""
        return None if self.raster is None else self.raster.frame



@dataclass(frozen=True)
class Stage:
    """A named stage: ``run(setup, *inputs) -> {product: value}``, its inputs the products
    named by ``takes``, its products those named by ``gives`` (``stats`` adds entries to the
    render's stats)."""

    name: str
    run: Callable
    takes: tuple = ()
    gives: tuple = ()


def prepare(scene, options: RenderOptions = RenderOptions(), front_to_back: bool = False) -> Flow:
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
    # a standard perspective is the house's, carried onto this scene (SPEC §3)
    vm = carried(options.view_model, scene.bounds())
    if vm is not options.view_model:
        options = options.replace(view_model=vm)
    shading = choose_shading(scene, options)
    # outlines by default with flat shading, and in a drawing of lines only
    edges = (options.edges if options.edges is not None
             else shading is Shading.FLAT or options.lines_only)
    _start_joints(scene, options, edges)
    cull_back = scene.closed if options.cull is None else bool(options.cull)
    # glTF's single-sided materials cull their own back faces, unless --no-cull says not to
    one_sided = None if cull_back or options.cull is False else single_sided_faces(scene)
    lights = light_mod.render_lights(scene.lights, options)
    if scene.linear:
        from .kernels.srgb import linear_lights

        lights = linear_lights(lights)
    lights = light_mod.light_table(lights)
    vector = _draws_vectors(options)
    # a vector picture fills each path with one colour (``vector``): its textures are never
    # sampled, so they are not packed
    if vector:
        atlas, texture_index, textured = None, None, False
    else:
        atlas, texture_index = attributes.scene_textures(scene)
        textured = atlas is not None and bool(attributes.textured_faces(scene).any())
    # smooth, lit per vertex, crease, textured (by position: what the layout is kept by)
    mesh, attr, attr_names = attributes.layout(
        scene, shading is not Shading.FLAT, shading is Shading.GOURAUD, options.crease,
        textured)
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
    file_lights = tuple(scene.lights) + tuple(options.lights or ()) + (
        tuple(options.light_file.lights) if options.light_file is not None else ())
    style = None
    if vector:
        from .export.vector import VectorStyle

        style = VectorStyle.of(options)
    setup = Setup(
        scene=scene, viewing=viewing, view_model=vm, backend=options.backend,
        shading=shading, cull_back=cull_back, cull_asked=options.cull, one_sided=one_sided,
        mask=mask, width=width * ssaa, height=height * ssaa, ssaa=ssaa, size=(width, height),
        framing=options.framing, margin=options.margin, lighting=lighting, attr=attr,
        attr_names=attr_names, mesh=mesh, edges=bool(edges), front_to_back=front_to_back,
        seed=options.seed, hsr_budget=options.hsr_budget, depth_bits=options.depth_bits,
        background=tuple(options.background), line_color=tuple(options.line_color),
        line_width=options.line_width, crease=options.crease, fill=options.fill,
        hidden_lines=str(options.hidden_lines or "none"),
        hidden_line_color=tuple(options.hidden_line_color), lines_only=bool(options.lines_only),
        lights=file_lights,
        headlight=bool(options.headlight if options.headlight is not None
                       else not file_lights),
        vrml_ortho=bool(options.vrml_ortho), format_name=options.exporter.name,
        vector_style=style, threads=options.threads)
    stats = {"seconds": {}, "triangles_in": scene.n_triangles(),
             "polygons_in": scene.n_faces, "view": vm.name, "shading": shading.value}
    if scene is not source:
        stats["operations"] = operations.summary(source, options)
    return Flow(setup=setup, stats=stats)


#: a scene of fewer points hashes them in less time than a thread takes to start
AHEAD_POINTS = 1 << 16


def _start_joints(scene, options: RenderOptions, edges) -> None:
    """The outlines' coincident vertices (a serial hash of every point) made on a thread of
    their own while this one decides closedness and the faces' normals: a raster picture
    with outlines reads them in its shade stage."""
    if (edges and options.line_color[3] > 0 and options.exporter.needs is Need.RASTER
            and scene.n_vertices >= AHEAD_POINTS):
        ahead(scene, coincident_vertices)


def stages(work: Flow, need: Need = Need.RASTER) -> list[Stage]:
    """The stages of one render, in order, without those that would do nothing."""
    s = work.setup
    # a 3D output keeps the scene itself: its stages only frame the view (no backend)
    hsr = None if need is Need.WORLD else s.backend
    ps = s.scene.part_start
    out = []
    if ps is not None and len(ps) > 2:
        out.append(Stage("parts", _parts, (), ("visible", "stats")))
    if hsr is HSR.BSP:
        out.append(Stage("bsp", _bsp, ("visible",), ("polys", "tree", "stats")))
    else:
        out.append(Stage("world", _world, ("visible",), ("polys",)))
    if need is Need.RASTER and s.shading is Shading.GOURAUD and not s.lighting.unlit:
        out.append(Stage("light", _light, ("polys", "tree"), ("polys",)))
    out += [Stage("view", _view, ("polys",), ("polys", "codes")),
            Stage("clip", _clip, ("polys", "codes"), ("polys", "stats")),
            Stage("project", _project, ("polys",), ("polys",)),
            Stage("cull", _cull, ("polys",), ("polys", "stats"))]
    if hsr is HSR.DEPTHSORT:
        out.append(Stage("depthsort", _depthsort, ("polys",), ("polys", "stats")))
    out.append(Stage("device", _device, ("polys",), ("workstation",)))
    if need is Need.RASTER:
        out += [Stage("raster", _raster, ("polys", "workstation"), ("raster", "stats")),
                Stage("shade", _shade, ("raster",), ("rgba",))]
    elif need is Need.FRAGMENTS:
        out.append(Stage("fragments", _fragments, ("polys", "workstation"), ("fragments",)))
    elif need is Need.ORDERED:
        out.append(Stage("ordered", _ordered, ("polys", "workstation"), ("polys",)))
    if need in (Need.FRAGMENTS, Need.ORDERED) and s.vector_style is not None:
        out.append(Stage("colour", _colour, ("polys", "fragments", "workstation", "stats"),
                         ("picture",)))
    return out


def run(work: Flow, stage_list: list[Stage]) -> Flow:
    """The stages run in turn, each on the products it takes, timing each one; the flow
    with every stage's products."""
    from .runtime.jit import thread_count

    with thread_count(work.setup.threads):
        return _run(work, stage_list)


def _run(work: Flow, stage_list: list[Stage]) -> Flow:
    flow = work
    seconds = flow.stats["seconds"]
    flow.stats["stages"] = [s.name for s in stage_list]
    t = time.perf_counter()
    for stage in stage_list:
        products = stage.run(flow.setup, *(getattr(flow, k) for k in stage.takes))
        products = dict(products or {})
        flow.stats.update(products.pop("stats", {}))
        assert set(products) <= set(stage.gives), (stage.name, sorted(products))
        flow = flow.adding(products)
        STAGE_RUNS[stage.name] += 1
        for hook in STAGE_HOOKS:
            hook(flow, stage)
        now = time.perf_counter()
        seconds[stage.name] = seconds.get(stage.name, 0.0) + now - t
        t = now
    seconds["total"] = sum(v for k, v in seconds.items() if k != "total")
    return flow


def _prepared(scene, options: RenderOptions, front_to_back: bool = False) -> Flow:
    t = time.perf_counter()
    work = prepare(scene, options, front_to_back)
    work.stats["seconds"]["setup"] = time.perf_counter() - t
    return work


def render(scene, options: RenderOptions = RenderOptions()) -> Result:
    """Render one view of a scene into an RGBA picture."""
    work = _prepared(scene, options)
    flow = run(work, stages(work, Need.RASTER))
    flow.stats["pixels"] = flow.width * flow.height
    # the stages' own array (a read-only one of the scene is copied): no gather to hand out
    tri_face = picture.triangle_faces(flow.raster)
    if flow.scene.source_face is not None:
        # the faces of the scene the caller gave, not of the one the operations derived
        tri_face = flow.scene.source_face[tri_face]
    return Result(rgba=flow.rgba, tri_id=flow.frame.tri_id, tri_face=tri_face,
                  depth=flow.frame.depth, stats=flow.stats)


def _object_space(options, what: str) -> None:
    if options.backend is HSR.ZBUFFER:
        raise RenderError(f"{what} need{'s' if what.startswith('a ') else ''} an "
                          "object-space backend (--hsr bsp or --hsr depthsort)")


def fragments(scene, options: RenderOptions = RenderOptions()):
    """The exact visible fragments of a view in device coordinates (Script 10.3.7): the
    polygons front to back, each minus the apparent boundary of those before it."""
    _object_space(options, "visible fragments")
    work = _prepared(scene, options, front_to_back=True)
    flow = run(work, stages(work, Need.FRAGMENTS))
    frags = flow.fragments
    frags.stats.update(flow.stats)
    return frags


def ordered(scene, options: RenderOptions = RenderOptions()) -> Flow:
    """The visible-side polygons of a view in device coordinates, back to front (what a
    painter draws), with the flow that made them (its lighting and stats)."""
    _object_space(options, "polygons in order")
    work = _prepared(scene, options)
    return run(work, stages(work, Need.ORDERED))


def vector_picture(scene, options: RenderOptions):
    """The vector picture of a view (``vector.VectorPicture``): the exact visible fragments,
    or every polygon back to front when ``--vector painter`` or a translucent fill asks
    for it, coloured by the shading stage."""
    from .export.vector import painter_needed

    _object_space(options, "a vector picture")
    painter = painter_needed(scene, options)
    work = _prepared(scene, options, front_to_back=not painter)
    return run(work, stages(work, Need.ORDERED if painter else Need.FRAGMENTS)).picture


def world_view(scene, options: RenderOptions):
    """The scene with the view framed as the picture of these options would frame it
    (``camera.SceneView``), for 3D outputs."""
    from .stages.camera import SceneView

    work = _prepared(scene, options)
    flow = run(work, stages(work, Need.WORLD))
    return SceneView.of(flow.setup, flow.workstation, flow.stats)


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


# ---- the stages: each run(setup, *what it takes) -> {what it gives} -----------------------

def _parts(s: Setup):
    stats = {}
    visible = _parts_in_view(s.scene, s.viewing.clip_from_world, s.mask, stats)
    return {"visible": visible, "stats": stats}


def _world(s: Setup, visible):
    scene, mesh = s.scene, s.mesh
    start, vert, face = batch_polygons(scene, mesh, s.attr_names)
    polys = Polys(xyzw=mesh.positions, attr=s.attr, start=start, vert=vert, face=face,
                  space="world", attr_names=s.attr_names, faces=face_table(scene))
    return {"polys": polys if visible is None else polys.select(visible[face])}


def _bsp(s: Setup, visible):
    # the tree is built once per scene in world space and traversed from the eye; back
    # faces of a closed mesh are left out by the traversal already (the cull stage still
    # decides those too close to call); the order survives clipping and culling, which keep
    # the polygons' sequence
    tree = bsp_tree(s.scene, s.attr, s.attr_names, s.seed, s.hsr_budget, mesh=s.mesh)
    ordered = tree.order(s.view_model.eye_world(), front_to_back=s.front_to_back,
                         cull_back=s.cull_back)
    ordered = ordered.replace(faces=face_table(s.scene))
    polys = ordered if visible is None else ordered.select(visible[ordered.face])
    return {"polys": polys, "tree": tree, "stats": {"bsp": dict(tree.stats)}}


def _light(s: Setup, polys, tree):
    # Gouraud's vertex colours (eq. 10.13), lit in world space before clipping or a backend
    # cuts a polygon: a vertex made on an edge takes the colours of the edge's ends,
    # interpolated as the polygon's pixels are (§10.6), and is never lit on its own; the
    # colours replace the normals, which nothing after needs
    lighting = s.lighting
    if tree is not None:
        # the tree's vertices come from the scene's: light those, and carry them through
        # the splits and seams that made the others
        mesh = Polys(xyzw=s.mesh.positions, attr=s.attr, start=s.scene.poly_start,
                     vert=s.mesh.poly_vert, face=face_ids(s.scene), space="world",
                     attr_names=s.attr_names, faces=face_table(s.scene))
        lit = shade.light_vertices(mesh, lighting, mesh.xyzw, shade.vertex_materials(mesh))
        columns, names = shade.vertex_light_columns(lit)
        columns = tree.carry(columns)
    else:
        lit = shade.light_vertices(polys, lighting, np.asarray(polys.xyzw)[:, :3],
                                   shade.vertex_materials(polys))
        columns, names = shade.vertex_light_columns(lit)
    keep = [k for k, n in enumerate(polys.attr_names) if n not in attributes.NORMAL_COLUMNS]
    return {"polys": polys.replace(attr=np.column_stack([polys.attr[:, keep], columns]),
                                   attr_names=tuple(polys.attr_names[k] for k in keep) + names)}


def _view(s: Setup, polys):
    polys, codes = transform.to_clip(polys, s.viewing.clip_from_world, s.mask)
    return {"polys": polys, "codes": codes}


def _clip(s: Setup, polys, codes):
    polys, cstats = clip_mod.clip(polys, s.mask, codes)
    cstats["triangles_out"] = polys.n_triangles()
    return {"polys": polys, "stats": {"clip": cstats}}


def _project(s: Setup, polys):
    # the clip-space positions are the view stage's (or the clipper's) own new array
    affine = bool(np.array_equal(s.viewing.clip_from_world[3], [0.0, 0.0, 0.0, 1.0]))
    return {"polys": project.to_npc(polys, in_place=True, unit_w=affine)}


def _cull(s: Setup, polys):
    n_in = polys.n_faces
    polys, kstats = cull_mod.cull(polys, back_faces=s.cull_back, one_sided=s.one_sided)
    kstats["back_face_culling"] = s.cull_back
    if s.one_sided is not None:
        kstats["single_sided_faces"] = int(s.one_sided.sum())
    if s.cull_back and n_in and kstats["culled"] == n_in and s.cull_asked is None:
        warnings.warn("every face in view was culled as a back face, so the picture is "
                      "empty: is the eye inside the closed mesh? --no-cull draws the inside",
                      RenderWarning, stacklevel=2)
    elif s.one_sided is not None and n_in and kstats["culled"] == n_in:
        warnings.warn("every face in view is the back of a single-sided material (glTF's "
                      "doubleSided false), culled, so the picture is empty: the view looks "
                      "at the model from behind; --no-cull draws the backs",
                      RenderWarning, stacklevel=2)
    return {"polys": polys, "stats": {"cull": kstats}}


def _depthsort(s: Setup, polys):
    from .hsr import depthsort

    sorted_polys, dstats = depthsort.depth_sort(
        polys, max_work=depthsort.work_limit(polys.n_faces, s.hsr_budget),
        max_splits=depthsort.split_limit(polys.n_faces, s.hsr_budget))
    if s.front_to_back:
        sorted_polys = sorted_polys.select(np.arange(sorted_polys.n_faces - 1, -1, -1))
    return {"polys": sorted_polys, "stats": {"depthsort": dstats}}


def _device(s: Setup, polys):
    if s.framing is Frame.WINDOW:
        umin, vmin, umax, vmax = s.view_model.window
        ws = project.window_workstation(s.width, s.height, (umax - umin) / (vmax - vmin))
    else:
        box = used_bounds(polys.xyzw, polys.vert)[:, :2]
        ws = project.fit_workstation(box, s.width, s.height, s.margin)
    return {"workstation": ws}


def _raster(s: Setup, polys, workstation):
    # the workstation transformation is applied while snapping vertices to the pixel grid;
    # transparent triangles are kept for the shade stage, which peels them
    r = picture.rasterize(s, polys, workstation)
    return {"raster": r, "stats": {"triangles_raster": len(r.tri)}}


def _shade(s: Setup, r):
    return {"rgba": picture.shade_frame(s, r)}


def _fragments(s: Setup, polys, workstation):
    from .hsr.fragments import pair_limit, visible_fragments

    device = project.to_device(polys, workstation)
    return {"fragments": visible_fragments(device, max_pairs=pair_limit(device.n_faces,
                                                                        s.hsr_budget))}


def _ordered(s: Setup, polys, workstation):
    return {"polys": project.to_device(polys, workstation)}


def _colour(s: Setup, polys, fragments, workstation, stats):
    from .export.vector import colour

    return {"picture": colour(s, polys, fragments, workstation, stats)}


def _draws_vectors(options) -> bool:
    """Whether the options' output format draws a vector picture (the colour stage)."""
    return options.exporter.needs in (Need.FRAGMENTS, Need.ORDERED)


# ---- per-scene data, computed once and kept with the scene ---------------------------------

@derived
def face_table(scene) -> FaceTable:
    """The scene's faces as the batch carries them: the unit normals they are lit with
    (their source faces', ``source_faces.lit_normals``) and materials."""
    from .model.source_faces import lit_normals

    return FaceTable(normal=lit_normals(scene), material=scene.face_material)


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
    start, vert, face, _ = fanned_cells(scene, id(mesh), mesh=mesh)
    return start, vert, face


@derived
def fanned_cells(scene, mesh_id: int, mesh) -> tuple:
    """The fan triangles of the scene's cells over the vertices of ``mesh`` (named by its
    id, and kept with them so that the id stays its): CSR offsets, vertex indices, scene
    face ids, the mesh."""
    tri, poly = fan_triangles(np.ascontiguousarray(scene.poly_start, np.int64),
                              np.ascontiguousarray(mesh.poly_vert, np.int64))
    start = np.arange(0, 3 * len(tri) + 1, 3, dtype=np.int64)
    return start, np.ascontiguousarray(tri.reshape(-1)), poly, mesh


def fans_cells(scene, attr_names: tuple) -> bool:
    """Whether the world batch of a layout with columns ``attr_names`` holds the fan
    triangles of the scene's cells (``batch_polygons``)."""
    return bool(attr_names) and scene.n_triangles() != scene.n_faces
@derived
def single_sided_faces(scene) -> np.ndarray | None:
    """(F,) bool of the faces whose material culls its back faces (glTF's doubleSided
    false), or None when none does."""
    sided = np.array([m.single_sided for m in scene.materials], bool)
    faces = sided[scene.face_material] if sided.any() else None
    return faces if faces is not None and faces.any() else None


@derived
def face_ids(scene) -> np.ndarray:
    """(F,) int64 0, 1, ..., F - 1, read-only (the world batch's ``face``, kept: a new 8 MB
    array per frame of a million faces otherwise)."""
    ids = np.arange(scene.n_faces, dtype=np.int64)
    ids.setflags(write=False)
    return ids


def bsp_tree(scene, attr, attr_names: tuple, seed: int, budget: float = 1.0, mesh=None):
    """The scene's BSP tree for this attribute layout (``attr`` per vertex of ``mesh``, a
    ``normals.ShadingMesh``, or of the scene), built on first use (within ``budget`` times the
    default work limits) and kept."""
    split = mesh is not None and mesh.source is not None
    return scene_tree(scene, seed, tuple(attr_names), id(mesh) if split else None, attr=attr,
                     budget=budget, mesh=mesh)


@derived
def scene_tree(scene, seed: int, attr_names: tuple, split_mesh_id, attr, budget, mesh):
    """``bsp_tree``'s tree, kept per seed, layout and split shading mesh (by its id)."""
    from .hsr.bsp import BSPTree

    world = from_scene(scene, attr, attr_names)
    if split_mesh_id is not None:
        xyzw = np.ones((len(mesh.positions), 4))
        xyzw[:, :3] = mesh.positions
        world = world.replace(xyzw=xyzw, vert=mesh.poly_vert)
    if mesh is not None and fans_cells(scene, attr_names):
        start, vert, face = batch_polygons(scene, mesh, attr_names)
        world = world.replace(start=start, vert=vert, face=face)
    STAGE_RUNS["bsp build"] += 1
    return BSPTree.build(world, seed=seed, budget=budget)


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


@derived
def part_boxes(scene) -> np.ndarray:
    """(P, 2, 3) bounding box of each part's vertices."""
    ps = scene.part_start
    boxes = np.zeros((len(ps) - 1, 2, 3))
    for p in range(len(ps) - 1):  # one step per scene-graph node, not per polygon
        v = scene.poly_vert[scene.poly_start[ps[p]]:scene.poly_start[ps[p + 1]]]
        boxes[p] = used_bounds(scene.positions, v)
    return boxes

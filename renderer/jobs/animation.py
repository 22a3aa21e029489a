"""Animations: the frames of an orbit about a scene, or one frame per named view.

An orbit turns the whole camera rigidly (vrp, vpn and the eye) about the axis through the
centre of the scene's bounding box (the scene as the frames draw it: after the up-axis turn
and the other scene operations) along the view model's up vector (vuv), so the projection
kind of the view model is kept: an isometric stays an orthogonal axonometric, a cabinet stays
oblique, a perspective keeps its prp. ``elevation`` first tilts the camera, about the same
centre, to that angle above the plane normal to the up axis.

Every frame of an orbit sees the scene from the same distance, so a window that holds the
projection of the scene's bounding sphere in the first frame holds it in all of them: the
frames use that window literally (``frame = window``) and the scene keeps its size on screen
instead of being fitted anew, frame by frame.

A static scene's BSP tree serves every view (§10.3.3, scene coherence): the frames share the
scene, hence its cached tree, which is built once and traversed once per frame.
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from ..model import operations
from ..errors import OptionError
from ..options import Frame, RenderOptions
from ..stages.view import ViewModel, carried, vrc_from_world

#: how many points of the bounding sphere are projected to size the steady window; the
#: window is then widened by the largest gap between neighbouring samples
SPHERE_SAMPLES = 4096
#: the least cosine between the view plane normal and the horizontal after a tilt: closer to
#: the up axis the picture's up direction is lost in rounding
UPRIGHT = 1e-6
#: an eye closer to the scene's centre than this many bounding radii sees no whole sphere:
#: the steady window cannot be sized, and each frame is fitted instead
MIN_EYE_DISTANCE = 1.05


def view_frames(options: RenderOptions, views) -> list[RenderOptions]:
    """One RenderOptions per named view (any case), the other options as given."""
    if isinstance(views, str):
        views = [v for v in (p.strip() for p in views.split(",")) if v]
    if not views:
        raise OptionError("--views needs at least one view name")
    return [options.replace(view=v) for v in views]


def orbit_frames(scene, options: RenderOptions, frames: int, turns: float = 1.0,
                 elevation: float | None = None, steady: bool = True) -> list[RenderOptions]:
    """The RenderOptions of ``frames`` steps of an orbit of ``turns`` turns.

    Frame k turns the camera by 360 * turns * k / frames degrees about the scene's up axis
    (the last frame stops one step short of where the first began, so a loop is seamless).
    ``elevation`` (degrees, strictly between -90 and 90) sets the angle of the eye above the
    plane normal to the up axis; None keeps the view model's. ``steady`` frames every step
    with one window that holds the scene's bounding sphere (see the module's docstring);
    False fits each frame as a single render would.
    """
    if frames < 1:
        raise OptionError("--frames must be at least 1")
    if elevation is not None and not -90.0 < elevation < 90.0:
        raise OptionError(f"--elevation {elevation:g} is not between -90 and 90 degrees")
    # the scene the frames will show: after the up-axis turn and the other operations,
    # which move it (a y-up model's bounds as read are not where it is drawn)
    box = np.asarray(operations.apply(scene, options).bounds(), float)
    vm = carried(options.view_model, box)
    centre = box.mean(axis=0)
    radius = float(np.linalg.norm(box[1] - box[0])) / 2.0 or 1.0
    up = np.asarray(vm.vuv, float)
    up = up / np.linalg.norm(up)
    if elevation is not None:
        vm = _tilted(vm, centre, up, math.radians(elevation))
    framing = options.frame
    if steady:
        held = _steady_window(vm, centre, radius, options)
        if held is None:
            warnings.warn("the eye is inside the scene's bounding sphere: each frame of the "
                          "orbit is fitted on its own")
            framing = Frame.FIT
        else:
            vm, framing = held, Frame.WINDOW
    # each frame is the turned view model itself: the options that made it are spent
    spent = ("vrp", "vpn", "vuv", "prp", "window", "front", "back", "projection", "eye",
             "target", "up", "fov", "fov_axis", "view_file")
    if steady and framing is Frame.WINDOW:
        spent += ("margin",)  # in the steady window already
    plain = {k: None for k in spent}
    explicit = (options.explicit - set(spent)) | {"view", "frame"}
    out = []
    for k in range(frames):
        angle = 2.0 * math.pi * turns * k / frames
        turned = _moved(vm, centre, rotation(up, angle), f"{vm.name}@{math.degrees(angle):.6g}")
        out.append(options.replace(view=turned, frame=framing, explicit=explicit, **plain))
    return out


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` radians about the unit vector ``axis`` (Rodrigues)."""
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def eye_elevation(vm: ViewModel) -> float:
    """Degrees of the direction towards the eye above the plane normal to vuv."""
    up = np.asarray(vm.vuv, float)
    up = up / np.linalg.norm(up)
    towards_eye = -vm.dop_world()
    return math.degrees(math.asin(max(-1.0, min(1.0, float(towards_eye @ up)))))


def _moved(vm: ViewModel, centre, turn: np.ndarray, name: str, **changes) -> ViewModel:
    """``vm`` with the camera turned by the rotation ``turn`` about ``centre``; vuv is the
    axis of the orbit and stays as it is."""
    vrp = centre + turn @ (np.asarray(vm.vrp, float) - centre)
    vpn = turn @ np.asarray(vm.vpn, float)
    fields = dict(name=name, vrp=tuple(vrp), vpn=tuple(vpn), vuv=vm.vuv, prp=vm.prp,
                  window=vm.window, front=vm.front, back=vm.back, projection=vm.projection,
                  kind=vm.kind)
    fields.update(changes)
    return ViewModel(**fields)


def _tilted(vm: ViewModel, centre, up, elevation: float) -> ViewModel:
    """The camera turned rigidly about its horizontal axis u (through ``centre``) until the
    eye is ``elevation`` radians above the plane normal to ``up``. An oblique projection's
    eye is off the view plane normal, so it reaches only the elevations for which the view
    plane normal stays below the up axis (the picture upright)."""
    u = vm.uvn()[0]
    h = np.cross(up, u)  # horizontal, in the plane of the turn; a turn about u takes h to up
    n = vm.uvn()[2]
    towards_eye = -vm.dop_world()
    in_plane = math.hypot(float(towards_eye @ h), float(towards_eye @ up))
    now = math.atan2(float(towards_eye @ up), float(towards_eye @ h))
    normal = math.atan2(float(n @ up), float(n @ h))
    turns = []
    if abs(math.sin(elevation)) < in_plane:
        rise = math.asin(math.sin(elevation) / in_plane)
        for wanted in (rise, math.pi - rise):
            delta = math.remainder(wanted - now, 2 * math.pi)
            # the picture stays upright (v = n x u has v . up = -cos of the normal's angle)
            # and the normal short of the up axis, where vuv parallel to vpn has no picture
            if -math.cos(normal + delta) > UPRIGHT:
                turns.append(delta)
    if not turns:
        raise OptionError(f"--elevation {math.degrees(elevation):g}: the eye of view "
                          f"{vm.name} cannot rise so far (its direction of projection is "
                          f"{math.degrees(math.acos(min(1.0, abs(float(towards_eye @ n))))):.4g}"
                          " degrees off the view plane normal)")
    return _moved(vm, centre, rotation(u, min(turns, key=abs)), vm.name)


def _steady_window(vm: ViewModel, centre, radius: float, options) -> ViewModel:
    """``vm`` with a window, of the image's aspect, that holds the projection of the sphere
    (centre, radius) with the options' margin; for a parallel projection prp moves with the
    window centre so that the direction of projection is kept. None when the eye is too
    close to the scene for a whole sphere to be seen."""
    m = vrc_from_world(vm)
    points = centre + radius * _sphere_points(SPHERE_SAMPLES)
    uvn = points @ m[:3, :3].T + m[:3, 3]
    pu, pv, pn = vm.prp
    if vm.is_perspective:
        eye_to_centre = float(np.linalg.norm(vm.cop_world() - centre))
        if eye_to_centre < MIN_EYE_DISTANCE * radius:
            return None
        scale = pn / (pn - uvn[:, 2])
        u = pu + (uvn[:, 0] - pu) * scale
        v = pv + (uvn[:, 1] - pv) * scale
    else:
        du, dv, dn = vm.dop_vrc()
        u = uvn[:, 0] - du / dn * uvn[:, 2]
        v = uvn[:, 1] - dv / dn * uvn[:, 2]
    # samples ~ 3.6/sqrt(N) radians apart: widen by that much of the radius' image
    gap = 3.6 / math.sqrt(SPHERE_SAMPLES) * max(np.ptp(u), np.ptp(v)) / 2.0
    half_u = (np.ptp(u) / 2.0 + gap) / (1.0 - 2.0 * options.margin)
    half_v = (np.ptp(v) / 2.0 + gap) / (1.0 - 2.0 * options.margin)
    width, height = options.size
    aspect = width / height
    half_v = max(half_v, half_u / aspect)
    half_u = half_v * aspect
    cu, cv = (u.max() + u.min()) / 2.0, (v.max() + v.min()) / 2.0
    prp = vm.prp
    if not vm.is_perspective:
        old = vm.window_centre()
        prp = (pu + cu - old[0], pv + cv - old[1], pn)
    return _moved(vm, np.zeros(3), np.eye(3), vm.name, prp=prp,
                  window=(cu - half_u, cv - half_v, cu + half_u, cv + half_v))


def _sphere_points(n: int) -> np.ndarray:
    """(n, 3) points spread evenly over the unit sphere (a Fibonacci lattice)."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(1.0 - z * z)
    phi = i * math.pi * (3.0 - math.sqrt(5.0))
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)

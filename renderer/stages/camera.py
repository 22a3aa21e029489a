"""A view model as a 3D browser's camera: what VRML97 and X3D files carry of the view.

A browser's ``Viewpoint`` is a pinhole camera looking down its -z axis, centred on the
image, with ``fieldOfView`` the angle of the image's smaller side; X3D's ``OrthoViewpoint``
is the parallel camera, ``fieldOfView`` its window (minX, minY, maxX, maxY). The pictures of
§10.2 need more: a window off the axis (PLaSM fits the projected scene to the image, so the
picture's centre is rarely on the axis of projection), oblique parallel projections
(cavalier, cabinet: a shear along the direction of projection, eq. 10.2's mapping), and
windows that are not square. None of these is a camera, but each is a linear map of the
scene in the camera's frame that keeps depth, so :func:`camera` bakes it into one top-level
``Transform`` (a linear map of positive determinant is rotation x scaleOrientation x scale
x scaleOrientation^-1, the polar decomposition) and the viewpoint that remains is a plain one:

- perspective: in the frame (X, Y, Z) of the eye (prp in VRC), a point's image is
  ``F X' / -Z`` with ``X' = X - (dx / F) Z`` (a shear that moves the window's centre onto the
  axis, F the focal length in pixels) and ``Y' = k Y - (dy / F) Z`` (k the window's aspect);
- parallel: ``X' = u + shu n``, ``Y' = k (v + shv n)`` (the view mapping's shear), seen by an
  OrthoViewpoint whose window is the image at S pixels per unit.

The picture a browser then shows from the file's viewpoint is the one ``render`` draws for
the same view at the same ``--size``: the same silhouettes (lighting differs where the map
is not a rotation, since the browser lights the mapped scene). VRML97 has no parallel camera:
its files approximate one with a Viewpoint DISTANCE times the scene's size away, with the
narrow field of view that frames the same picture at the scene's middle depth (scales vary
by about 1/DISTANCE across the scene's depth).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import RenderError

#: how far the camera that approximates a parallel projection stands, in scene sizes: the
#: image scale varies by 1/DISTANCE from the scene's front to its back
DISTANCE = 25.0
#: the narrowest field of view written: Castle's browsers widen narrower ones (a distant
#: camera for a small window comes closer instead)
MIN_FIELD_OF_VIEW = 0.02
#: a baked map this close to the identity (largest entry of L - I) is left out
IDENTITY_TOLERANCE = 1e-12


@dataclass(frozen=True)
class SceneView:
    """The product of the pipeline for a 3D output: the scene and the view framed as the
    picture of the same options (``pipeline.world_view``).

    scene : the world scene. viewing : view.Viewing (model and matrices). workstation :
    project.Workstation (NPC -> pixels, fitted as for the picture). width, height : pixels.
    cull_back : back faces are culled (the mesh is ``solid``). shading : options.Shading
    (flat or Gouraud). background : RGBA. headlight : bool. vrml_ortho : bool. lights : the
    scene's lights and those the options add (``--light``, ``--light-file``), which the file
    carries; the headlight is NavigationInfo's, on by default when there are none.
    """

    scene: object
    viewing: object
    workstation: object
    width: int
    height: int
    cull_back: bool
    shading: object
    background: tuple
    headlight: bool
    vrml_ortho: bool
    stats: dict = field(default_factory=dict, compare=False)
    lights: tuple = ()
    #: single-sided materials (glTF's doubleSided false) have their back faces culled
    #: (``--no-cull`` says not to)
    cull_single_sided: bool = True

    @classmethod
    def of(cls, setup, workstation, stats: dict) -> "SceneView":
        """The view of a render's set-up (``pipeline.Setup``) framed by its device stage."""
        return cls(scene=setup.scene, viewing=setup.viewing, workstation=workstation,
                   width=setup.size[0], height=setup.size[1], cull_back=setup.cull_back,
                   shading=setup.shading, background=tuple(setup.background),
                   headlight=setup.headlight, vrml_ortho=setup.vrml_ortho, stats=stats,
                   lights=setup.lights, cull_single_sided=setup.cull_asked is not False)


@dataclass(frozen=True)
class Transform:
    """A VRML Transform about ``center``: rotation, scale, scaleOrientation (axis-angle
    (4,) arrays, scale (3,)); ``matrix`` is its (3, 3) linear part."""

    center: np.ndarray
    rotation: np.ndarray
    scale: np.ndarray
    scale_orientation: np.ndarray
    matrix: np.ndarray

    def apply(self, points: np.ndarray) -> np.ndarray:
        return (np.asarray(points, float) - self.center) @ self.matrix.T + self.center


@dataclass(frozen=True)
class Camera:
    """What a file carries of a view: the baked ``transform`` (None for none), and a
    viewpoint: ``position`` (3,), ``orientation`` axis-angle (4,), and ``field_of_view`` in
    radians for a perspective Viewpoint (for a parallel view, the approximating one's);
    ``ortho`` the OrthoViewpoint's window (minX, minY, maxX, maxY) and ``ortho_position``
    for a parallel view, else None."""

    transform: Transform | None
    position: np.ndarray
    orientation: np.ndarray
    field_of_view: float
    ortho: tuple | None = None
    ortho_position: np.ndarray | None = None
    name: str = ""


def axis_angle(r: np.ndarray) -> np.ndarray:
    """(4,) axis x, y, z and angle of a (3, 3) rotation matrix."""
    r = np.asarray(r, float)
    cos = max(-1.0, min(1.0, (np.trace(r) - 1.0) / 2.0))
    skew = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    # |skew| = 2 sin(angle): the arc tangent of the two keeps small angles exact, where the
    # arc cosine of a cosine near 1 loses half the digits
    angle = math.atan2(np.linalg.norm(skew) / 2.0, (np.trace(r) - 1.0) / 2.0)
    if np.linalg.norm(skew) > 1e-9 and angle < math.pi - 1e-6:
        axis = skew / np.linalg.norm(skew)
    elif angle < 1e-9:
        return np.array([0.0, 0.0, 1.0, 0.0])
    else:
        # a half turn: the axis is the eigenvector of eigenvalue 1
        w, v = np.linalg.eigh((r + r.T) / 2.0)
        axis = v[:, int(np.argmax(w))]
        axis = axis / np.linalg.norm(axis)
        angle = math.pi if cos < 0 else angle
        # the sign of the axis is free at a half turn; the skew part fixes it near one
        if np.dot(axis, skew) < 0:
            axis = -axis
    return np.array([axis[0], axis[1], axis[2], angle])


def polar(m: np.ndarray, center) -> Transform:
    """The Transform of the linear map ``m`` (det > 0) about ``center``:
    m = U P with U = rotation and P = V diag(scale) V^T (scaleOrientation V)."""
    w, sigma, vt = np.linalg.svd(m)
    v = vt.T
    if np.linalg.det(v) < 0:
        # m = W S V^T holds with one column of each turned: det W = det V = +1
        v[:, 2] = -v[:, 2]
        w[:, 2] = -w[:, 2]
    u = w @ v.T
    if np.linalg.det(u) < 0:
        raise RenderError("a view that mirrors the scene cannot be written as a Transform")
    return Transform(center=np.asarray(center, float), rotation=axis_angle(u), scale=sigma,
                     scale_orientation=axis_angle(v), matrix=np.asarray(m, float))


def camera(view: SceneView) -> Camera:
    """The baked map and the viewpoint that show ``view`` as the picture draws it."""
    vm = view.viewing.model
    ws = view.workstation
    W, H = view.width, view.height
    q = vm.uvn().T                       # columns u, v, n: the camera's axes in world
    umin, vmin, umax, vmax = vm.window
    su, sv = 2.0 / (umax - umin), 2.0 / (vmax - vmin)
    cu, cv = (umin + umax) / 2.0, (vmin + vmax) / 2.0
    ax, ay = ws.scale_x * su, ws.scale_y * sv          # pixels per VRC unit on the view plane
    k = ay / ax
    bounds = view.scene.bounds()
    size = float(np.max(bounds[1] - bounds[0])) or 1.0
    corners = np.array([[bounds[(i >> a) & 1][a] for a in range(3)] for i in range(8)])
    n_of = (corners - np.asarray(vm.vrp, float)) @ q[:, 2]
    if vm.is_perspective:
        pu, pv, pn = vm.prp
        focal = ax * pn
        dx = ax * (pu - cu) + ws.offset_x - W / 2.0
        dy = ay * (pv - cv) + H / 2.0 - ws.offset_y
        linear = np.array([[1.0, 0.0, -dx / focal], [0.0, k, -dy / focal], [0.0, 0.0, 1.0]])
        half = math.atan((min(W, H) / 2.0) / focal)
        if not 0.0 < 2.0 * half < math.pi:
            raise RenderError(f"view {vm.name}: the picture's field of view cannot be written")
        eye = vm.cop_world()
        return Camera(transform=_baked(q, linear, eye), position=eye,
                      orientation=axis_angle(q), field_of_view=2.0 * half, name=vm.name)
    du, dv, dn = vm.dop_vrc()
    shu, shv = -du / dn, -dv / dn
    linear = np.array([[1.0, 0.0, shu], [0.0, k, k * shv], [0.0, 0.0, 1.0]])
    scale = ax                                   # pixels per unit of the camera's window
    tx = cu - (ws.offset_x - W / 2.0) / scale
    ty = k * cv - (H / 2.0 - ws.offset_y) / scale
    vrp = np.asarray(vm.vrp, float)
    front = float(n_of.max()) + size
    ortho_position = vrp + q @ np.array([tx, ty, front])
    middle = float(n_of.min() + n_of.max()) / 2.0
    half_side = min(W, H) / 2.0 / scale
    far = min(DISTANCE * size, half_side / math.tan(MIN_FIELD_OF_VIEW / 2.0))
    position = vrp + q @ np.array([tx, ty, middle + far])
    fov = 2.0 * math.atan(half_side / far)
    window = (-W / 2.0 / scale, -H / 2.0 / scale, W / 2.0 / scale, H / 2.0 / scale)
    return Camera(transform=_baked(q, linear, vrp), position=position,
                  orientation=axis_angle(q), field_of_view=fov, ortho=window,
                  ortho_position=ortho_position, name=vm.name)


def _baked(q: np.ndarray, linear: np.ndarray, center) -> Transform | None:
    """The world Transform of the map ``linear`` in the camera's frame (axes ``q``),
    about ``center``; None when it is the identity."""
    if np.max(np.abs(linear - np.eye(3))) <= IDENTITY_TOLERANCE:
        return None
    return polar(q @ linear @ q.T, center)

"""View models (§10.1–10.2, Script 10.2.1) and the matrices of the viewing pipeline.

A view model is the PHIGS septuple ``vrp, vpn, vuv, prp, window, front, back``: vrp, vpn, vuv
in world coordinates (WC3); prp, window = (umin, vmin, umax, vmax), front and back in view
reference coordinates (VRC, the uvn system). The projection is central (perspective) when prp
is a centre of projection, parallel otherwise with DOP = window centre - prp.

Spaces and the matrices between them (xFromY names):

    world --vrc_from_world--> VRC --clip_from_vrc--> clip (homogeneous) --divide--> NPC

NPC is right-handed with the eye at the point at infinity of +z: x, y in [-1, 1] over the
window, z the perspective depth in [0, 1], 1 at the near plane and 0 at the far one, so that a
larger z is nearer the viewer. Clip space is the homogeneous form of NPC: -w <= x, y <= w and
0 <= z <= w inside the view volume.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import RenderError

PERSPECTIVE = "perspective"
PARALLEL = "parallel"


def arc(degrees: float, cents: float = 0.0) -> float:
    """Script 10.2.1: degrees and sixtieths to radians."""
    return (degrees + cents / 60.0) * math.pi / 180.0


@dataclass(frozen=True)
class ViewModel:
    """The PHIGS septuple plus the projection type and a description."""

    name: str
    vrp: tuple
    vpn: tuple
    vuv: tuple
    prp: tuple
    window: tuple = (-1.0, -1.0, 1.0, 1.0)
    front: float = 1.0
    back: float = -1.0
    projection: str = PARALLEL
    kind: str = ""

    def __post_init__(self):
        for label in ("vrp", "vpn", "vuv", "prp"):
            v = np.asarray(getattr(self, label), dtype=float)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise RenderError(f"view {self.name}: {label} must be three finite numbers")
            object.__setattr__(self, label, tuple(float(x) for x in v))
        w = np.asarray(self.window, dtype=float)
        if w.shape != (4,) or not np.all(np.isfinite(w)) or w[2] <= w[0] or w[3] <= w[1]:
            raise RenderError(f"view {self.name}: window must be umin,vmin,umax,vmax "
                              "with umin < umax and vmin < vmax")
        object.__setattr__(self, "window", tuple(float(x) for x in w))
        if np.linalg.norm(self.vpn) == 0:
            raise RenderError(f"view {self.name}: vpn must not be the zero vector")
        if np.linalg.norm(np.cross(self.vuv, self.vpn)) < 1e-12 * np.linalg.norm(self.vuv) * \
                np.linalg.norm(self.vpn) or np.linalg.norm(self.vuv) == 0:
            raise RenderError(f"view {self.name}: vuv must not be parallel to vpn (§10.8.1)")
        if self.projection not in (PERSPECTIVE, PARALLEL):
            raise RenderError(f"view {self.name}: projection must be perspective or parallel")
        if self.projection == PERSPECTIVE and self.prp[2] <= 0:
            raise RenderError(f"view {self.name}: a perspective needs prp with n > 0 "
                              "(the eye in front of the view plane)")
        if self.projection == PARALLEL and abs(self.dop_vrc()[2]) < 1e-12:
            raise RenderError(f"view {self.name}: the direction of projection "
                              "(window centre - prp) is parallel to the view plane")
        if not math.isfinite(self.front) or not math.isfinite(self.back):
            raise RenderError(f"view {self.name}: front and back must be finite")

    # ---- derived quantities -------------------------------------------------------------
    @property
    def is_perspective(self) -> bool:
        return self.projection == PERSPECTIVE

    def uvn(self) -> np.ndarray:
        """(3, 3) rows u, v, n: the VRC axes in world coordinates (§10.1.1)."""
        n = np.asarray(self.vpn, float)
        n = n / np.linalg.norm(n)
        u = np.cross(np.asarray(self.vuv, float), n)
        u = u / np.linalg.norm(u)
        v = np.cross(n, u)
        return np.array([u, v, n])

    def window_centre(self) -> np.ndarray:
        umin, vmin, umax, vmax = self.window
        return np.array([(umin + umax) / 2, (vmin + vmax) / 2, 0.0])

    def dop_vrc(self) -> np.ndarray:
        """Direction of projection in VRC: window centre - prp."""
        return self.window_centre() - np.asarray(self.prp, float)

    def dop_world(self) -> np.ndarray:
        """Unit direction of projection in world coordinates (from the eye into the scene)."""
        if self.is_perspective:
            d = -self.uvn()[2]
        else:
            d = self.dop_vrc() @ self.uvn()
        return d / np.linalg.norm(d)

    def cop_world(self) -> np.ndarray:
        """Centre of projection in world coordinates (perspective only)."""
        return np.asarray(self.vrp, float) + np.asarray(self.prp, float) @ self.uvn()

    def eye_world(self) -> np.ndarray:
        """The eye as a homogeneous world point: the COP, or the point at infinity of -DOP."""
        if self.is_perspective:
            return np.append(self.cop_world(), 1.0)
        return np.append(-self.dop_world(), 0.0)

    def describe(self) -> dict:
        return {"name": self.name, "kind": self.kind, "projection": self.projection,
                "vrp": self.vrp, "vpn": self.vpn, "vuv": self.vuv, "prp": self.prp,
                "window": self.window, "front": self.front, "back": self.back}


# ---- the matrices -------------------------------------------------------------------------

def vrc_from_world(vm: ViewModel) -> np.ndarray:
    """(4, 4) view orientation matrix: translate vrp to the origin, rotate uvn onto xyz."""
    r = np.eye(4)
    r[:3, :3] = vm.uvn()
    t = np.eye(4)
    t[:3, 3] = -np.asarray(vm.vrp, float)
    return r @ t


def clip_from_vrc(vm: ViewModel, n_near: float, n_far: float) -> np.ndarray:
    """(4, 4) view mapping from VRC to clip space, for depths n_far < n_near along n.

    Parallel: shear along the DOP onto the view plane, window to [-1, 1], n to [0, 1].
    Perspective: project from prp onto the view plane n = 0 (w = distance to the eye / prp_n,
    so that w = 1 on the view plane) and make z the perspective depth, affine in 1/distance.
    """
    umin, vmin, umax, vmax = vm.window
    su, sv = 2.0 / (umax - umin), 2.0 / (vmax - vmin)
    cu, cv = (umin + umax) / 2.0, (vmin + vmax) / 2.0
    m = np.zeros((4, 4))
    if not vm.is_perspective:
        du, dv, dn = vm.dop_vrc()
        shu, shv = -du / dn, -dv / dn  # u' = u + shu * n moves a point along the DOP to n = 0
        depth = n_near - n_far
        m[0] = [su, 0.0, su * shu, -su * cu]
        m[1] = [0.0, sv, sv * shv, -sv * cv]
        m[2] = [0.0, 0.0, 1.0 / depth, -n_far / depth]
        m[3] = [0.0, 0.0, 0.0, 1.0]
        return m
    pu, pv, pn = vm.prp
    # a point (u, v, n) at distance d = pn - n in front of the eye meets the view plane at
    # u' = pu + (u - pu) * pn / d; with w = d / pn, u' * w = u - pu * n / pn is linear.
    d_near, d_far = pn - n_near, pn - n_far
    k = 1.0 / d_near - 1.0 / d_far
    scale = d_far * pn * k
    if not (k > 0.0 and math.isfinite(k) and scale != 0.0 and math.isfinite(1.0 / scale)):
        raise RenderError(f"view {vm.name}: the front and back planes (n = {n_near:g}, "
                          f"{n_far:g}) are too close together for their distance from the eye")
    m[0] = [su, 0.0, -su * (pu - cu) / pn, -su * cu]
    m[1] = [0.0, sv, -sv * (pv - cv) / pn, -sv * cv]
    # z_npc = (1/d - 1/d_far) / k, times w = d / pn: (1 - d / d_far) / (pn k), d = pn - n
    m[2] = [0.0, 0.0, 1.0 / (d_far * pn * k), (1.0 - pn / d_far) / (pn * k)]
    m[3] = [0.0, 0.0, -1.0 / pn, 1.0]
    return m


# ---- the fifteen standard view models of Script 10.2.1 ------------------------------------

def _models():
    s3, s2 = math.sqrt(3.0), math.sqrt(2.0)
    sa = lambda d, c: math.sin(arc(d, c))  # noqa: E731
    P, O = PERSPECTIVE, PARALLEL
    w = (-1.0, -1.0, 1.0, 1.0)
    rows = [
        ("onepoint", (0, 5, 4), (1, 0, 0), (0, 0, 1), (0, 0, 35), 0, -1, P, "1-point perspective"),
        ("twopoints", (0, 0, 4), (3, 2, 0), (0, 0, 1), (0, 0, 35), 0, -1, P, "2-point perspective"),
        ("threepoints", (0, 0, 4), (3, 2, 1), (0, 0, 1), (0, 0, 35), 0, -1, P,
         "3-point perspective"),
        ("orthox", (0, 0, 0), (1, 0, 0), (0, 0, 1), (0, 0, 1), 1, -1, O, "orthographic"),
        ("orthoy", (0, 0, 0), (0, 1, 0), (0, 0, 1), (0, 0, 1), 1, -1, O, "orthographic"),
        ("orthoz", (0, 0, 0), (0, 0, 1), (0, -1, 0), (0, 0, 1), 1, -1, O, "orthographic"),
        ("isometric", (0, 0, 0), (sa(35, 20),) * 3, (0, 0, 1), (0, 0, 25), 1, -1, O,
         "orthogonal axonometric (isometric)"),
        ("dimetric", (0, 0, 0), (sa(19, 32), sa(61, 50), sa(19, 32)), (0, 0, 1), (0, 0, 25),
         1, -1, O, "orthogonal axonometric (dimetric)"),
        ("trimetric", (0, 0, 0), (sa(27, 30), sa(60, 30), sa(9, 50)), (0, 0, 1), (0, 0, 25),
         1, -1, O, "orthogonal axonometric (trimetric)"),
        ("centralCavalier", (0, 0, 0), (0, 0, 1), (-1, -1, 0), (0, -1, 1), 1, -1, O,
         "oblique (military cavalier)"),
        ("leftCavalier", (0, 0, 0), (0, 0, 1), (-0.5, -s3 / 2, 0), (0, -1, 1), 1, -1, O,
         "oblique (military cavalier)"),
        ("rightCavalier", (0, 0, 0), (0, 0, 1), (-s3 / 2, -0.5, 0), (0, -1, 1), 1, -1, O,
         "oblique (military cavalier)"),
        ("cabinet", (0, 0, 0), (0, 1, 0), (0, 0, 1), (-s2 / 4, s2 / 4, 1), 1, -1, O,
         "oblique (cabinet)"),
        ("xCavalier", (0, 0, 0), (0, 0, 1), (0, -1, 0), (0, -1, 1), 1, -1, O,
         "oblique (side cavalier)"),
        ("yCavalier", (0, 0, 0), (0, 0, 1), (-1, 0, 0), (0, -1, 1), 1, -1, O,
         "oblique (front cavalier)"),
    ]
    return {r[0]: ViewModel(name=r[0], vrp=r[1], vpn=r[2], vuv=r[3], prp=r[4], window=w,
                            front=float(r[5]), back=float(r[6]), projection=r[7], kind=r[8])
            for r in rows}


STANDARD_VIEWS: dict[str, ViewModel] = _models()


def standard_view(name: str) -> ViewModel:
    """A standard view model by name, matched case-insensitively."""
    for key, vm in STANDARD_VIEWS.items():
        if key.lower() == name.lower():
            return vm
    raise KeyError(name)


#: the scene the standard view models were written for: the bounding box of the house of
#: Script 10.8.2 (SPEC §2: walls at x = 0 and 14, y = 0 and 10, 7 high on the ground z = 0)
HOUSE_BOX = ((0.0, 0.0, 0.0), (14.0, 10.0, 7.0))


def bounding_sphere(box) -> tuple[np.ndarray, float]:
    """The centre and radius of the sphere about a bounding box (min, max): its centre and
    half its diagonal."""
    lo, hi = (np.asarray(c, float) for c in box)
    return (lo + hi) / 2.0, float(np.linalg.norm(hi - lo)) / 2.0


def carried(vm: ViewModel, box) -> ViewModel:
    """A standard perspective view model carried from the house to a scene (SPEC §3).

    The standard models are the house's: onepoint, twopoints and threepoints stand their
    eye at n = 35 from a vrp beside the house. For another scene they are carried by the
    similarity that maps the house's bounding sphere (c0, r0) onto the scene's (c, r),
    p -> s (p - c0) + c with s = r / r0: vrp' = s (vrp - c0) + c, the directions vpn and
    vuv kept, and prp, window, front and back (lengths in VRC, whose origin is vrp) times
    s, so the scene is seen as the house is, whatever its size and place. The house maps
    onto itself: it gets ``vm`` itself, the seed's pictures exactly. Any other model (a
    parallel one, whose fitted picture does not depend on the scene's size or place and
    whose window is kept literal for ``--frame window``; a septuple or camera the user
    gave, whose coordinates mean what they say) is returned as it is.
    """
    if not vm.is_perspective or STANDARD_VIEWS.get(vm.name) != vm:
        return vm
    c0, r0 = bounding_sphere(HOUSE_BOX)
    c, r = bounding_sphere(box)
    if not r > 0.0:
        r = r0  # a single point: the house's size about it
    if r == r0 and np.array_equal(c, c0):
        return vm
    s = r / r0
    vrp = s * (np.asarray(vm.vrp, float) - c0) + c
    return ViewModel(name=vm.name, vrp=tuple(vrp), vpn=vm.vpn, vuv=vm.vuv,
                     prp=tuple(s * np.asarray(vm.prp, float)),
                     window=tuple(s * np.asarray(vm.window, float)),
                     front=s * vm.front, back=s * vm.back, projection=vm.projection,
                     kind=vm.kind)


CAMERA_KIND = "perspective (camera)"


def camera(eye, target=None, up=None, fov_degrees=None, aspect: float = 1.0,
           fov_axis: str = "vertical", name: str = "camera") -> ViewModel:
    """The camera form (SPEC §3): a perspective from ``eye`` looking at ``target`` (default
    the origin) with ``up`` (default +z) and a field of view (default 40 degrees) spanning
    the image's height, or its width with ``fov_axis='horizontal'``.

    The view plane passes through the target; the window has the image's ``aspect`` (width
    over height) and spans the field of view there, so that mapped onto the whole image it
    shows exactly the camera's cone (a point at angle a off the axis lands at
    tan(a) / tan(fov / 2) of the half-image from the centre). Without an ``up``, a view
    straight along +-z takes +y as up instead, as §10.8.1 allows (any vuv not parallel to
    vpn), and says so.
    """
    eye = np.asarray(eye, float)
    target = np.zeros(3) if target is None else np.asarray(target, float)
    fov = 40.0 if fov_degrees is None else float(fov_degrees)
    d = float(np.linalg.norm(eye - target))
    if d == 0 or not math.isfinite(d):
        raise RenderError("eye and target must be distinct finite points")
    if not 0 < fov < 180:
        raise RenderError("field of view must be between 0 and 180 degrees")
    vpn = eye - target
    if up is None:
        up = np.array([0.0, 0.0, 1.0])
        if np.linalg.norm(np.cross(up, vpn)) < 1e-9 * d:
            up = np.array([0.0, 1.0, 0.0])
            import warnings

            from ..errors import RenderWarning

            warnings.warn("the camera looks straight along the z axis, parallel to the default "
                          "up (0,0,1): +y is up in the picture instead (§10.8.1: any vuv not "
                          "parallel to vpn); give --up to choose another", RenderWarning,
                          stacklevel=2)
    elif np.linalg.norm(np.cross(np.asarray(up, float), vpn)) <= 1e-12 * d * \
            np.linalg.norm(up):
        raise RenderError(f"--up {','.join(f'{x:g}' for x in up)} is parallel to the "
                          "direction from the target to the eye; vuv must not be parallel "
                          "to vpn (§10.8.1): give another --up")
    half = d * math.tan(math.radians(fov) / 2)
    if fov_axis == "horizontal":
        hu, hv = half, half / aspect
    else:
        hu, hv = half * aspect, half
    return ViewModel(name=name, vrp=tuple(target), vpn=tuple(vpn), vuv=tuple(up),
                     prp=(0.0, 0.0, d), window=(-hu, -hv, hu, hv), front=d * 0.999,
                     back=-d * 1e3, projection=PERSPECTIVE, kind=CAMERA_KIND)


def look_at(eye, target, up=(0.0, 0.0, 1.0), fov_degrees: float = 40.0,
            name: str = "custom") -> ViewModel:
    """A camera with a square window: perspective from eye E looking at T with up U and a
    field of view F (``camera`` with aspect 1)."""
    return camera(eye, target, up, fov_degrees, aspect=1.0, name=name)


#: below this sine of the angle between the plane's normal and +z, +z is taken as parallel
#: to the normal and cannot be the view up vector (§10.8.1: VUV x VPN != 0); far above
#: rounding, and the picture of so nearly horizontal a plane turns little either way
ONTO_UP_PARALLEL = 1e-6


def onto_plane(plane) -> ViewModel:
    """§10.8.1: the orthogonal projection onto the plane a x + b y + c z + d = 0.

    VPN = DOP = (a, b, c); VRP the point of the plane nearest the origin (the seed's VRP = 0
    when d = 0); VUV +z, the up axis, as in the standard orthographic views, or (0, -1, 0)
    (as ``orthoz``) when the plane is horizontal and +z would be parallel to VPN. The window
    is the standard one, (-1, -1, 1, 1) about VRP: a fitted picture fills the image anyway.
    ``onto_plane((1, 0, 0, 0))`` is ``orthox``'s septuple, ``(0, 0, 1, 0)`` ``orthoz``'s.
    """
    a, b, c, d = (float(x) for x in plane)
    n = np.array([a, b, c])
    length = float(np.linalg.norm(n))
    if length == 0.0 or not math.isfinite(length):
        raise RenderError("the plane's normal (a, b, c) must be a finite non-zero vector")
    up = np.array([0.0, 0.0, 1.0])
    if np.linalg.norm(np.cross(up, n / length)) < ONTO_UP_PARALLEL:
        up = np.array([0.0, -1.0, 0.0])
    vrp = -d * n / (length * length)
    return ViewModel(name="onto", vrp=tuple(vrp + 0.0), vpn=(a, b, c), vuv=tuple(up),
                     prp=(0.0, 0.0, 1.0), window=(-1.0, -1.0, 1.0, 1.0), front=1.0, back=-1.0,
                     projection=PARALLEL,
                     kind=f"orthogonal onto {a:g}x{b:+g}y{c:+g}z{d:+g}=0")


def with_fields(base: ViewModel, name: str = "custom", **fields) -> ViewModel:
    """``base`` with some fields of the septuple replaced (the one place where options, view
    files and a view file's ``base`` override a view model field by field)."""
    merged = base.describe()
    merged.update(fields)
    merged.pop("kind")
    merged["name"] = name
    return ViewModel(kind=f"custom {merged['projection']}", **merged)


def view_from_mapping(data: dict, name: str = "custom") -> ViewModel:
    """A view model from a dict (TOML/JSON view file): either the septuple or eye/target."""
    data = {k.lower(): v for k, v in data.items()}
    name = data.get("name", name)
    if "eye" in data:
        return camera(data["eye"], data.get("target"), data.get("up"), data.get("fov"),
                      name=name)
    fields = {k: data[k] for k in ("vrp", "vpn", "vuv", "prp", "window", "front", "back",
                                   "projection") if k in data}
    for key in ("front", "back"):
        if key in fields:
            try:
                fields[key] = float(fields[key])
            except (TypeError, ValueError):
                raise RenderError("front and back must be numbers") from None
    if "base" in data:
        try:
            base = standard_view(str(data["base"]))
        except KeyError:
            raise RenderError(f"unknown base view '{data['base']}'") from None
        return with_fields(base, name=name, **fields)
    missing = [k for k in ("vpn", "prp") if k not in fields]
    if missing:
        raise RenderError(f"view file lacks {', '.join(missing)}")
    defaults = dict(vrp=(0, 0, 0), vuv=(0, 0, 1), window=(-1, -1, 1, 1), front=1.0,
                    back=-1.0, projection=PARALLEL)
    fields = {**defaults, **fields}
    return ViewModel(name=name, kind="custom " + str(fields["projection"]), **fields)


def read_view_file(path) -> dict:
    """The table of a TOML or JSON view file (a ``[view]`` table or the top level); a
    RenderError naming the file when it cannot be read or parsed."""
    import pathlib

    from ..parse import read_table

    p = pathlib.Path(path)
    data = read_table(p, "view file")
    if not isinstance(data, dict):
        raise RenderError(f"{p}: a view file holds a table of view parameters")
    if "view" in data and isinstance(data["view"], dict):
        data = data["view"]
    return data


@dataclass(frozen=True)
class Viewing:
    """A view model resolved against a scene: matrices and depth range for one render."""

    model: ViewModel
    vrc_from_world: np.ndarray
    clip_from_vrc: np.ndarray
    n_near: float
    n_far: float
    clip_front: bool = False
    clip_back: bool = False

    @property
    def clip_from_world(self) -> np.ndarray:
        return self.clip_from_vrc @ self.vrc_from_world


def resolve(vm: ViewModel, bounds_points: np.ndarray, clip_front=False, clip_back=False,
            ) -> Viewing:
    """Choose the near and far depths for a scene and build the matrices.

    Without front/back clipping the depth range is fitted to the scene, so that depth
    precision is spent where geometry is. A perspective always keeps a near plane in front of
    the eye (§10.2.1 "Interior perspective"): nothing behind the viewer is projected.
    """
    m = vrc_from_world(vm)
    pts = np.asarray(bounds_points, float).reshape(-1, 3)
    if len(pts) == 2:
        # a bounding box (min, max): its eight corners, whatever the direction of n
        lo, hi = pts
        pts = np.array([[(lo, hi)[i & 1][0], (lo, hi)[(i >> 1) & 1][1], (lo, hi)[i >> 2][2]]
                        for i in range(8)])
    n = (pts @ m[:3, :3].T + m[:3, 3])[:, 2]
    lo, hi = float(n.min()), float(n.max())
    # every floor relative to the scene, none absolute: a scene scaled by 2^k gets the same
    # depths (an absolute floor of 1e-13 swamped the depth range of very small scenes)
    size = float(np.ptp(pts, axis=0).max())
    # depths are rounded relative to their distance from the eye in a perspective
    reach = abs(vm.prp[2]) if vm.is_perspective else 0.0
    pad = max(hi - lo, 1e-9 * max(abs(hi), abs(lo), size, reach)) * 1e-4 or 1e-4
    n_near, n_far = hi + pad, lo - pad
    if vm.is_perspective:
        pn = vm.prp[2]
        if lo >= pn and not clip_front and not clip_back:
            raise RenderError(f"view {vm.name}: the whole scene is behind the eye (at n = "
                              f"{pn:g}, the scene at n = {lo:g} to {hi:g}); nothing to see")
        span = max(pn - n_far, 1e-9 * max(abs(pn), size), 1e-300)
        # the nearest allowed depth: not closer to the eye than 1e-4 of the scene's depth
        n_near = min(n_near, pn - span * 1e-4)
    if clip_front:
        n_near = vm.front if not vm.is_perspective else min(vm.front, vm.prp[2] - 1e-9)
    if clip_back:
        n_far = vm.back
    if n_near <= n_far:
        raise RenderError(f"view {vm.name}: the front plane (n = {n_near:g}) is not in front "
                          f"of the back plane (n = {n_far:g})")
    if vm.is_perspective and not clip_back:
        d_near, d_far = vm.prp[2] - n_near, vm.prp[2] - n_far
        if d_far < d_near * (1.0 + 1e-6):
            # a scene very thin for its distance from the eye: 1/d would not tell its near
            # side from its far side (a zero division); deepen the volume behind it
            n_far = vm.prp[2] - d_near * (1.0 + 1e-6)
    return Viewing(vm, m, clip_from_vrc(vm, n_near, n_far), n_near, n_far,
                   clip_front, clip_back)

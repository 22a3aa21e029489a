"""The illumination model (§10.4, eq. 10.11) with VRML97's light semantics (§10.7.1).

At a point p with unit normal N, unit vector V towards the eye, and a material with diffuse
colour OD, ambientIntensity Oa, specular colour OS, emissive colour OE and exponent
n = 128 x shininess, the colour is

    I = OE + sum_i on_i att_i spot_i [ IAi OD Oa + ILi OD max(N.L_i, 0) + ILi OS spec_i ]

with, for light i: ILi its colour times its intensity, IAi its colour times its
ambientIntensity, L_i the unit vector towards it (minus its direction for a directional
light), att_i = 1 / max(a0 + a1 d + a2 d^2, 1) at distance d (1 for directional lights; 0
beyond the radius), spot_i = 1 inside beamWidth, 0 outside cutOffAngle, the linear ramp
(angle - cutOffAngle) / (beamWidth - cutOffAngle) between (1 for the other kinds), and

    spec_i = (N.H)^n, H the unit half vector of L_i and V     (VRML97's form), or
    spec_i = (R.V)^n, R = 2 (N.L_i) N - L_i                   (the reflection vector, eq. 10.10),

zero where N.L_i <= 0. The kernels return the two factors ``D`` (what multiplies OD) and ``S``
(what multiplies OS), so that a texture can replace OD per pixel after the lighting was
interpolated (Gouraud) or computed once per face (flat). Two-sided surfaces turn N towards the
viewer first. Everything is in world coordinates: lighting never sees NPC, where the
perspective transformation has bent the angles.
"""
from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from ..kernels.scalars import larger, smaller
from ..model.batch import table_and_column
from ..runtime.blocks import over_items
from ..runtime.jit import inline_kernel, items_kernel

#: columns of the material table (``material_table``): VRML's fields, the packed texture,
#: then glTF's: unlit (1 or 0), the alpha mode (``ALPHA_CODES``), the alpha cutoff,
#: modulate (1: the texture and vertex colours multiply the diffuse colour), the packed
#: emissive texture
MATERIAL_COLUMNS = ("dr", "dg", "db", "ka", "sr", "sg", "sb", "er", "eg", "eb", "exponent",
                    "transparency", "texture", "unlit", "alpha_mode", "cutoff", "modulate",
                    "emissive_texture")
UNLIT_COLUMN, ALPHA_COLUMN, CUTOFF_COLUMN, MODULATE_COLUMN, EMISSIVE_TEXTURE_COLUMN = \
    13, 14, 15, 16, 17
#: alpha modes as the kernels number them
BLEND, OPAQUE, MASK = 0, 1, 2
ALPHA_CODES = {"BLEND": BLEND, "OPAQUE": OPAQUE, "MASK": MASK}
#: VRML97 maps shininess in 0..1 to the exponent 128 x shininess
SHININESS_SCALE = 128.0
HALFWAY, REFLECTION = 0, 1


def material_table(materials, texture_index) -> np.ndarray:
    """(M, 18) float64 of the scene's materials, columns ``MATERIAL_COLUMNS``;
    ``texture_index[m]`` is the packed texture of material m, or -1, or a pair (its base
    colour texture, its emissive texture). The exponent is -1 for a material without a
    specular colour (the kernels then skip the term)."""
    rows = []
    for k, m in enumerate(materials):
        t = texture_index[k]
        base, emissive = (t, -1) if np.ndim(t) == 0 else (t[0], t[1])
        rows.append([*m.diffuse, m.ambient_intensity, *m.specular, *m.emissive,
                     SHININESS_SCALE * m.shininess if any(m.specular) else -1.0,
                     m.transparency, base, float(m.unlit), ALPHA_CODES[m.alpha_mode],
                     m.alpha_cutoff, float(m.modulate), emissive])
    return np.asarray(rows, np.float64).reshape(-1, len(MATERIAL_COLUMNS))


@inline_kernel
def _towards_light(lights, i, px, py, pz):
    """(reaches, L, att) of light i at point p: whether it lights p at all (within its
    radius, inside a spot's cutOffAngle), the unit vector L towards it, and att_i spot_i."""
    kind = int(lights[i, 0])
    if kind == 0:
        return True, -lights[i, 10], -lights[i, 11], -lights[i, 12], 1.0
    lx = lights[i, 7] - px
    ly = lights[i, 8] - py
    lz = lights[i, 9] - pz
    d = math.sqrt(lx * lx + ly * ly + lz * lz)
    if d > lights[i, 13]:
        return False, lx, ly, lz, 0.0  # beyond the light's radius: not lit by it at all
    if d > 0.0:
        lx /= d
        ly /= d
        lz /= d
    att = 1.0 / larger(lights[i, 14] + lights[i, 15] * d + lights[i, 16] * d * d, 1.0)
    if kind == 2:
        cos_s = -(lx * lights[i, 10] + ly * lights[i, 11] + lz * lights[i, 12])
        angle = math.acos(smaller(larger(cos_s, -1.0), 1.0))
        beam, cutoff = lights[i, 17], lights[i, 18]
        if angle >= cutoff:
            return False, lx, ly, lz, att
        if angle > beam:
            att *= (angle - cutoff) / (beam - cutoff)
    return True, lx, ly, lz, att


@inline_kernel
def _specular_cosine(n, lx, ly, lz, v, ndl, spec_mode):
    """N.H with H the unit half vector of L and V (HALFWAY, VRML97), or R.V with R the
    reflection of L about N (REFLECTION, eq. 10.10)."""
    nx, ny, nz = n
    vx, vy, vz = v
    if spec_mode == 0:
        hx, hy, hz = lx + vx, ly + vy, lz + vz
        hl = math.sqrt(hx * hx + hy * hy + hz * hz)
        return (nx * hx + ny * hy + nz * hz) / hl if hl > 0.0 else 0.0
    rx = 2.0 * ndl * nx - lx
    ry = 2.0 * ndl * ny - ly
    rz = 2.0 * ndl * nz - lz
    return rx * vx + ry * vy + rz * vz


# ``illuminate``, ``view_vector`` and ``colour_of`` are inlined into the loops that call them
# once per point or pixel: called as kernels of their own from a serial loop, the calls cost
# as much as the lighting (1M points: 118 ms against 64 ms inlined, one thread)
@inline_kernel
def illuminate(n, p, v, ka, exponent, lights, spec_mode):
    """The factors of eq. 10.11 at one point: (D_r, D_g, D_b, S_r, S_g, S_b), D multiplying
    OD and S multiplying OS. n and v are (x, y, z) unit vectors; p the point (world)."""
    nx, ny, nz = n
    d0 = d1 = d2 = s0 = s1 = s2 = 0.0
    for i in range(lights.shape[0]):
        reaches, lx, ly, lz, att = _towards_light(lights, i, p[0], p[1], p[2])
        if not reaches:
            continue
        ndl = nx * lx + ny * ly + nz * lz
        lam = ndl if ndl > 0.0 else 0.0
        d0 += att * (lights[i, 4] * ka + lights[i, 1] * lam)
        d1 += att * (lights[i, 5] * ka + lights[i, 2] * lam)
        d2 += att * (lights[i, 6] * ka + lights[i, 3] * lam)
        if ndl > 0.0 and exponent >= 0.0:
            cs = _specular_cosine(n, lx, ly, lz, v, ndl, spec_mode)
            if cs > 0.0:
                sp = att * cs ** exponent
                s0 += sp * lights[i, 1]
                s1 += sp * lights[i, 2]
                s2 += sp * lights[i, 3]
    return d0, d1, d2, s0, s1, s2


@inline_kernel
def unit(x, y, z):
    """(x, y, z) over its length (as it is when the length is 0)."""
    ln = math.sqrt(x * x + y * y + z * z)
    if ln > 0.0:
        return x / ln, y / ln, z / ln
    return x, y, z


@inline_kernel
def view_vector(eye, px, py, pz):
    """Unit vector from p towards the eye (a homogeneous point: w = 0 is a direction)."""
    if eye[3] == 0.0:
        vx, vy, vz = eye[0], eye[1], eye[2]
    else:
        vx, vy, vz = eye[0] - px, eye[1] - py, eye[2] - pz
    n = math.sqrt(vx * vx + vy * vy + vz * vz)
    if n > 0.0:
        return vx / n, vy / n, vz / n
    return 0.0, 0.0, 1.0


@items_kernel
def shade_colour(od_r, od_g, od_b, mat, m, f, out, c0):
    """out[c0:c0+3] = OE + OD D + OS S from the factors f[0:6] of ``illuminate``."""
    out[c0] = mat[m, 7] + od_r * f[0] + mat[m, 4] * f[3]
    out[c0 + 1] = mat[m, 8] + od_g * f[1] + mat[m, 5] * f[4]
    out[c0 + 2] = mat[m, 9] + od_b * f[2] + mat[m, 6] * f[5]


@inline_kernel
def colour_of(od_r, od_g, od_b, mat, m, d0, d1, d2, s0, s1, s2):
    """OE + OD D + OS S from the factors of ``illuminate``, as three numbers."""
    return (mat[m, 7] + od_r * d0 + mat[m, 4] * s0, mat[m, 8] + od_g * d1 + mat[m, 5] * s1,
            mat[m, 9] + od_b * d2 + mat[m, 6] * s2)


#: the points ``_light_points`` lights: normals (n, K) with point j's normal at columns
#: normal_col..normal_col+2 of row j, points (n, 3) or none, base (n, K) colours or none, at
#: columns base_col.., material (n,) or (1,) int32, only (S,) int64 or none (a batch's
#: columns are read in its attribute table: ``batch.table_and_column``)
Points = namedtuple("Points", "normals normal_col points base base_col material only")
#: the lights as the kernels read them: table (L, 19) (``light.COLUMNS``), eye (4,) the
#: homogeneous eye point, spec_mode HALFWAY or REFLECTION
Lights = namedtuple("Lights", "table eye spec_mode")
#: what ``_light_points`` writes: lit (n, 3), factors (n, 6) or none, facing (n,) bool
LitPoints = namedtuple("LitPoints", "lit factors facing")


@inline_kernel
def _lit_colour(pts, j, mats, m, f):
    """OE + OD D + OS S at point j from the factors f of ``illuminate``, OD its base colour
    (its material's diffuse colour without one); the base colour as it is for an unlit
    material (KHR_materials_unlit), whose factors are then zero."""
    c = pts.base_col
    if pts.base.shape[0] > 0:
        r, g, b = (np.float64(pts.base[j, c]), np.float64(pts.base[j, c + 1]),
                   np.float64(pts.base[j, c + 2]))
    else:
        r, g, b = mats[m, 0], mats[m, 1], mats[m, 2]
    if mats[m, 13] != 0.0:
        return r, g, b, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    d0, d1, d2, s0, s1, s2 = f
    r, g, b = colour_of(r, g, b, mats, m, d0, d1, d2, s0, s1, s2)
    return r, g, b, f


@items_kernel
def _light_points(pts, mats, lights, side, clamp, out, lo, hi):
    """Light points lo..hi-1 (a block of ``over_items``): ``out.lit`` (n, 3) the colour
    (clamped to 0..1 with ``clamp``), ``out.factors`` (n, 6) D and S (when it has rows).
    side: +1 the front, -1 the back, 0 the side towards the viewer (``out.facing``: the
    front). Without ``pts.points`` rows the lighting does not depend on the position
    (directional lights, a viewer at infinity); without ``pts.base`` rows the base colour is
    the material's diffuse colour. With ``pts.only`` rows, output i is point only[i]."""
    normals, nc, points, _, _, material, only = pts
    lit, factors, facing = out
    # the lights' fields taken out of their tuple once, not at each point
    table, eye, spec_mode = lights
    have_points = points.shape[0] > 0
    want = factors.shape[0] > 0
    some = only.shape[0] > 0
    for i in range(lo, hi):
        j = only[i] if some else np.int64(i)
        m = material[j] if material.shape[0] > 1 else material[0]
        nx, ny, nz = unit(normals[j, nc], normals[j, nc + 1], normals[j, nc + 2])
        px = py = pz = 0.0
        if have_points:
            px, py, pz = points[j, 0], points[j, 1], points[j, 2]
        v = view_vector(eye, px, py, pz)
        flip = side < 0
        if side == 0:
            flip = (nx * v[0] + ny * v[1] + nz * v[2]) < 0.0
            facing[i] = not flip
        if flip:
            nx, ny, nz = -nx, -ny, -nz
        f = illuminate((nx, ny, nz), (px, py, pz), v, mats[m, 3], mats[m, 10], table,
                       spec_mode)
        r, g, b, f = _lit_colour(pts, j, mats, m, f)
        if clamp:
            r = smaller(larger(r, 0.0), 1.0)
            g = smaller(larger(g, 0.0), 1.0)
            b = smaller(larger(b, 0.0), 1.0)
        lit[i, 0], lit[i, 1], lit[i, 2] = r, g, b
        if want:
            for c in range(6):
                factors[i, c] = f[c]


def needs_positions(lights: np.ndarray, mats: np.ndarray, eye, two_sided=False) -> bool:
    """Whether lighting depends on where a point is: point and spot lights, or a specular
    term or the side a two-sided surface turns to the viewer, seen from a viewer at a finite
    distance."""
    near_viewer = eye[3] != 0 and (two_sided or (mats[:, 10] >= 0).any())
    return bool((lights[:, 0] != 0).any() or near_viewer)


def light_points(normals, points, base, material, mats, lights, eye, *, side, spec_mode,
                 want_factors=False, clamp32=False, only=None):
    """Eq. 10.11 at n points: returns (lit (n, 3), factors (n, 6) or empty, facing (n,) bool:
    the front was lit, for ``side`` 0: the side towards the viewer). ``points`` and ``base``
    may have no rows (see ``_light_points``); ``material`` is int32 (other types are
    converted), one row per point or one row for all; ``clamp32``: lit is float32 in 0..1.
    ``only``: (n,) int64 indices of the points to light, in that order (all of them when
    None)."""
    n = len(normals) if only is None else len(only)
    only = np.zeros(0, np.int64) if only is None else np.ascontiguousarray(only, np.int64)
    lit = np.empty((n, 3), np.float32 if clamp32 else np.float64)
    factors = np.empty((n if want_factors else 0, 6))
    facing = np.ones(n, np.bool_)
    if n:
        normals, normal_col = table_and_column(normals)
        base, base_col = table_and_column(base)
        over_items(_light_points, n,
                   Points(normals, normal_col, np.ascontiguousarray(points, np.float64), base,
                          base_col, np.ascontiguousarray(material, np.int32), only),
                   mats, Lights(lights, np.asarray(eye, np.float64), int(spec_mode)),
                   int(side), bool(clamp32), LitPoints(lit, factors, facing))
    return lit, factors, facing

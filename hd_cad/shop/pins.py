"""The dimension over (or between) two pins and the tooth thickness on the pitch circle,
from the exact flank (pure numpy/scipy).

The pin centre lies on the centre line of the space (:attr:`ShopGear.space_axis_rad`) at the
radius R where its exact distance to the right flank is d_p / 2; by symmetry the pin then
touches the left flank too. The sensitivity dM/ds follows from implicit differentiation of
that condition: with the foot point F, the unit normal n from F to the pin centre P = R e
and the flank turned about the axis by theta, dR/dtheta = R n.(J e) / (n.e) (J: a quarter
turn counter-clockwise); thickening the tooth by ds on the reference circle turns the right
flank by -ds / (2 r) (external) or +ds / (2 r) (internal).

The reference circle is the pitch circle when it cuts the flank, else (a dynamic spline,
whose teeth lie wholly outside its nominal pitch circle) the middle of the working band
rounded to 0.01 mm: :func:`reference_radius_mm`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from hd_cad.errors import DesignError
from hd_cad.sections.biarc import distance_to, end_tangent, start_tangent
from hd_cad.sections.primitives import Arc, Line, Primitive
from hd_cad.shop.gears import ShopGear, point_tangent, space_normals

#: The default pin diameter is rounded to this step (mm).
PIN_ROUNDING_MM = 1.0e-3
#: The reference circle of a gear whose flank misses its pitch circle: the middle of the
#: working band rounded to this step (mm).
REFERENCE_ROUNDING_MM = 1.0e-2
#: A foot point closer than this to an end of the flank counts as on that corner (mm).
CORNER_TOL_MM = 1.0e-9
#: A joint of the flank whose tangent turns by more than this is a corner (rad).
KINK_TOL_RAD = 1.0e-6
ROOT_WALL = "root wall"


@dataclass(frozen=True)
class PinDimension:
    """One gear's pin measurement (mm; gear frame).

    ``kind``: "over pins" (external gear: M = 2 R + d_p for an even tooth count) or
    "between pins" (internal: M = 2 R - d_p); ``pin_diameter_mm`` d_p and whether it is the
    default (touching near the pitch circle); ``pin_centre_radius_mm`` R; ``dimension_mm``
    M; ``contact_radius_mm`` the radius where the pin touches the flank; ``dM_ds`` the
    change of M per unit change of the tooth thickness on the pitch circle (mm/mm);
    ``tooth_thickness_mm`` / ``space_width_mm`` the arc tooth thickness and space width on
    the pitch circle; ``chordal_thickness_mm`` the chord of the tooth thickness and
    ``chordal_height_mm`` the radial distance from the tip circle to that chord.

    ``reference_radius_mm``: the circle those thicknesses (and s in dM/ds) are taken on: the
    pitch circle, unless the flank misses it (see :func:`reference_radius_mm`)."""

    gear: str
    internal: bool
    kind: str
    pin_diameter_mm: float
    default_pin: bool
    pin_centre_radius_mm: float
    dimension_mm: float
    contact_radius_mm: float
    dM_ds: float
    tooth_thickness_mm: float
    space_width_mm: float
    chordal_thickness_mm: float
    chordal_height_mm: float
    reference_radius_mm: float

    def to_dict(self) -> dict:
        from dataclasses import asdict
        return asdict(self)


@dataclass(frozen=True)
class ToothThickness:
    """Tooth thickness and space width on the circle of radius ``radius_mm`` (mm): arc
    ``tooth_mm`` and ``space_mm`` (they add up to one circular pitch), ``chordal_mm`` the
    chord of the tooth, ``chordal_height_mm`` from the tip circle to that chord on the tooth
    centre line; ``flank_point`` (x, y) the right flank's point on that circle."""

    radius_mm: float
    tooth_mm: float
    space_mm: float
    chordal_mm: float
    chordal_height_mm: float
    flank_point: tuple[float, float]


# --------------------------------------------------------------------------- helpers

def pin_key(gear: ShopGear) -> str:
    """The design key that names a gear's pin diameter, e.g. ``shop.flexspline_pin_diameter_mm``."""
    return f"shop.{gear.name}_pin_diameter_mm"


def _flank_items(gear: ShopGear) -> tuple[Primitive, ...]:
    """The right flank without its root wall (the surfaces a pin may touch)."""
    return tuple(p for p, k in zip(gear.right_flank, gear.flank_kinds) if k != ROOT_WALL)


def _axis(gear: ShopGear) -> np.ndarray:
    a = gear.space_axis_rad
    return np.array([math.cos(a), math.sin(a)])


def _foot(p: Primitive, q: np.ndarray) -> tuple[float, np.ndarray, float]:
    """Nearest point of primitive ``p`` to the point ``q`` (2,): (distance mm, foot (2,),
    parameter u in [0, 1] as in :func:`point_tangent`). Closed form for lines and arcs,
    Newton on the foot-point equation for B-splines."""
    if isinstance(p, Line):
        a, b = np.asarray(p.start, float), np.asarray(p.end, float)
        d = b - a
        u = float(np.clip((q - a) @ d / (d @ d), 0.0, 1.0))
        f = a + u * d
        return float(np.hypot(*(q - f))), f, u
    if isinstance(p, Arc):
        c = np.asarray(p.center, float)
        rel = q - c
        ang = math.atan2(rel[1], rel[0])
        tau = (math.copysign(1.0, p.sweep) * (ang - p.theta0)) % (2.0 * math.pi)
        if tau <= abs(p.sweep):
            f = c + p.radius * rel / math.hypot(*rel)
            return float(np.hypot(*(q - f))), f, tau / abs(p.sweep)
        ends = [(float(np.hypot(*(q - np.asarray(e)))), np.asarray(e, float), u)
                for e, u in ((p.start, 0.0), (p.end, 1.0))]
        return min(ends, key=lambda t: t[0])
    c = p._curve()
    d1, d2 = c.derivative(1), c.derivative(2)
    k = np.unique(np.asarray(p.knots))
    t = np.unique(np.concatenate([np.linspace(a, b, 65) for a, b in zip(k[:-1], k[1:])]))
    t0 = float(t[np.argmin(np.sum((c(t) - q) ** 2, axis=1))])
    for _ in range(30):
        e = c(t0) - q
        g = float(e @ d1(t0))
        h = float(d1(t0) @ d1(t0) + e @ d2(t0))
        step = g / h if h > 0 else 0.0
        t0 = float(np.clip(t0 - step, k[0], k[-1]))
        if abs(step) < 1e-16 * max(1.0, abs(k[-1] - k[0])):
            break
    cands = [(t0, c(t0)), (k[0], c(k[0])), (k[-1], c(k[-1]))]
    tb, fb = min(cands, key=lambda tf: float(np.hypot(*(tf[1] - q))))
    return float(np.hypot(*(fb - q))), np.asarray(fb, float), (tb - k[0]) / (k[-1] - k[0])


def _chain_foot(items, q) -> tuple[float, np.ndarray, int, float]:
    """Nearest point of a chain: (distance, foot, item index, u)."""
    best = None
    for i, p in enumerate(items):
        d, f, u = _foot(p, q)
        if best is None or d < best[0]:
            best = (d, f, i, u)
    return best


def flank_corners(gear: ShopGear) -> list[tuple[np.ndarray, str, str, float]]:
    """The joints of the right flank (root wall excluded) where its tangent turns by more
    than :data:`KINK_TOL_RAD`: (point (2,) mm, kind before, kind after, signed turn rad)."""
    items = _flank_items(gear)
    out = []
    for i in range(len(items) - 1):
        a, b = end_tangent(items[i]), start_tangent(items[i + 1])
        turn = math.atan2(a[0] * b[1] - a[1] * b[0], a @ b)
        if abs(turn) > KINK_TOL_RAD:
            out.append((np.asarray(items[i].end, float), gear.flank_kinds[i],
                        gear.flank_kinds[i + 1], float(turn)))
    return out


def _radius_at(p: Primitive, u: float) -> float:
    xy, _ = point_tangent(p, np.array([u]))
    return float(np.hypot(*xy[0]))


def flank_point_at_radius(gear: ShopGear, radius_mm: float
                          ) -> tuple[np.ndarray, np.ndarray, int, float]:
    """The right flank's point at ``radius_mm`` (root find of the radius along the
    primitive that spans it): (xy (2,), unit tangent (2,) in the direction of travel, item
    index, u). Raises ValueError when the flank (root wall excluded) misses that circle."""
    items = _flank_items(gear)
    for i, p in enumerate(items):
        r0, r1 = _radius_at(p, 0.0), _radius_at(p, 1.0)
        if min(r0, r1) <= radius_mm <= max(r0, r1):
            if radius_mm == r0:
                u = 0.0
            elif radius_mm == r1:
                u = 1.0
            else:
                u = brentq(lambda v: _radius_at(p, v) - radius_mm, 0.0, 1.0,
                           xtol=1e-15, rtol=8.9e-16, maxiter=200)
            xy, t = point_tangent(p, np.array([u]))
            return xy[0], t[0], i, float(u)
    raise ValueError(f"the {gear.label}'s flank does not reach r = {radius_mm} mm")


def reference_radius_mm(gear: ShopGear) -> float:
    """The circle the tooth thickness is stated on (mm): the pitch circle when it cuts the
    flank (root wall excluded) strictly between its ends; otherwise the middle of the
    working band rounded to :data:`REFERENCE_ROUNDING_MM`."""
    items = _flank_items(gear)
    r_lo, r_hi = _radius_at(items[0], 0.0), _radius_at(items[-1], 1.0)
    if min(r_lo, r_hi) < gear.pitch_radius_mm < max(r_lo, r_hi):
        return float(gear.pitch_radius_mm)
    mid = 0.5 * sum(gear.working_radii_mm)
    return float(round(mid / REFERENCE_ROUNDING_MM) * REFERENCE_ROUNDING_MM)


def tooth_thickness(gear: ShopGear, radius_mm: float | None = None) -> ToothThickness:
    """Arc and chordal tooth thickness, space width and chordal height on the circle of
    ``radius_mm`` (default :func:`reference_radius_mm`), exact (root find of the right
    flank's radius)."""
    r = reference_radius_mm(gear) if radius_mm is None else float(radius_mm)
    f, _, _, _ = flank_point_at_radius(gear, r)
    half = math.pi / 2.0 - math.atan2(f[1], f[0])   # half the angle from +Y to the flank
    pitch_arc = r * gear.pitch_rad
    if gear.internal:                               # +Y is the middle of space 0
        space = 2.0 * r * half
        tooth = pitch_arc - space
    else:                                           # +Y is the middle of tooth 0
        tooth = 2.0 * r * half
        space = pitch_arc - tooth
    psi = tooth / (2.0 * r)
    chord = 2.0 * r * math.sin(psi)
    height = (r * math.cos(psi) - gear.tip_radius_mm if gear.internal
              else gear.tip_radius_mm - r * math.cos(psi))
    return ToothThickness(r, tooth, space, chord, height, (float(f[0]), float(f[1])))


def pitch_pin_diameter_mm(gear: ShopGear, radius_mm: float | None = None) -> float:
    """The (unrounded) pin diameter that touches the flank at ``radius_mm`` (default the
    reference circle): twice the distance along the flank normal from that point to the
    space centre line."""
    r = reference_radius_mm(gear) if radius_mm is None else float(radius_mm)
    f, t, _, _ = flank_point_at_radius(gear, r)
    n, e = space_normals(gear, t), _axis(gear)
    # F + t n = lambda e  ->  cross(F, e) + t cross(n, e) = 0
    cr = n[0] * e[1] - n[1] * e[0]
    return float(-2.0 * (f[0] * e[1] - f[1] * e[0]) / cr)


def default_pin_diameter_mm(gear: ShopGear) -> float:
    """:func:`pitch_pin_diameter_mm` rounded to the nearest :data:`PIN_ROUNDING_MM`."""
    d = pitch_pin_diameter_mm(gear)
    return float(round(d / PIN_ROUNDING_MM) * PIN_ROUNDING_MM)


# --------------------------------------------------------------------------- the pin

def pin_centre_radius_mm(gear: ShopGear, pin_diameter_mm: float,
                         key: str | None = None) -> tuple[float, np.ndarray, np.ndarray]:
    """Where a pin of diameter ``pin_diameter_mm`` rests in the space: (R mm, foot point
    (2,), unit normal (2,) from the foot to the pin centre). The pin comes in from the tip
    side (from outside for an external gear, from the axis for an internal one) along the
    space centre line and stops at the first R where it touches the flank or the root land
    (brentq on the exact distance); a rest anywhere but on the flank (the tip corner, a
    corner between flank pieces, the root corner, land or wall) raises DesignError naming
    ``key``."""
    key = key or pin_key(gear)
    try:
        d = float(pin_diameter_mm)
    except (TypeError, ValueError):
        d = math.nan
    if not (math.isfinite(d) and d > 0.0):
        raise DesignError(f"{key} = {pin_diameter_mm}: the pin diameter must be a positive "
                          "number (mm)")
    rp = 0.5 * d
    e = _axis(gear)
    chain = gear.right_flank
    r_root = gear.root_radius_mm
    sgn = 1.0 if gear.internal else -1.0            # the direction the pin moves along e
    r_start = gear.tip_radius_mm - sgn * rp         # clear of every flank point
    r_end = r_root - sgn * 0.999 * rp               # here it is into the root land
    if not gear.internal and r_end <= 0.0:
        raise DesignError(f"{key} = {pin_diameter_mm}: the pin is larger than the gear")

    def clearance(radii):
        radii = np.atleast_1d(radii)
        dist = distance_to(radii[:, None] * e[None, :], chain)
        return np.minimum(dist, np.abs(radii - r_root)) - rp

    grid = np.linspace(r_start, r_end, 257)
    c = clearance(grid)
    hit = np.flatnonzero(c <= 0.0)
    i = int(hit[0])
    if i == 0:
        R = float(grid[0])
    else:
        R = float(brentq(lambda x: float(clearance(x)[0]), grid[i - 1], grid[i],
                         xtol=1e-13, rtol=8.9e-16, maxiter=200))
    q = R * e
    dist, foot, k, u = _chain_foot(chain, q)
    hint = _Hint(gear)
    if abs(R - r_root) < dist - 1e-12:
        raise DesignError(f"{key} = {pin_diameter_mm}: the pin rests on the root land, not "
                          f"on the flanks; the pin is too small{hint}")
    kinds = gear.flank_kinds
    n_flank = len(_flank_items(gear))
    tip_end = np.asarray(chain[0].start if gear.internal else chain[-1].end)
    root_end = np.asarray(chain[n_flank - 1].end if gear.internal else chain[0].start)
    if kinds[k] == ROOT_WALL or np.hypot(*(foot - root_end)) <= CORNER_TOL_MM:
        where = "root wall" if gear.internal else "root corner"
        raise DesignError(f"{key} = {pin_diameter_mm}: the pin rests on the {where}, not on "
                          f"the flanks; the pin is too small{hint}")
    if np.hypot(*(foot - tip_end)) <= CORNER_TOL_MM:
        raise DesignError(f"{key} = {pin_diameter_mm}: the pin rests on the tooth tips, not "
                          f"on the flanks; the pin is too large{hint}")
    for xy, before, after, _ in flank_corners(gear):
        if np.hypot(*(foot - xy)) <= CORNER_TOL_MM:
            raise DesignError(
                f"{key} = {pin_diameter_mm}: the pin rests on the corner between the "
                f"{before} and the {after} pieces of the flank (r = {np.hypot(*xy):.4f} mm), "
                f"not on a flank; choose another pin{hint}")
    n = (q - foot) / dist
    if abs(float(n @ e)) < 1e-9:
        raise DesignError(f"{key} = {pin_diameter_mm}: the pin jams (the flank normal is "
                          f"perpendicular to the space centre line){hint}")
    return R, foot, n


class _Hint:
    """The default pin, for error messages (worked out only when formatted)."""

    def __init__(self, gear: ShopGear):
        self.gear = gear

    def __format__(self, spec: str) -> str:
        try:
            return (f" (a pin of {default_pin_diameter_mm(self.gear):.3f} mm touches near "
                    f"the r = {reference_radius_mm(self.gear):g} mm circle)")
        except (ValueError, ZeroDivisionError):
            return ""


def pin_dimension(gear: ShopGear, pin_diameter_mm: float | None = None, *,
                  key: str | None = None) -> PinDimension:
    """The dimension over two pins (external gear) or between two pins (internal) of
    diameter ``pin_diameter_mm`` (default :func:`default_pin_diameter_mm`) in opposite
    spaces, with dM/ds and the tooth thickness on the reference circle (mm). ``key``
    (default :func:`pin_key`) names the pin diameter in error messages."""
    key = key or pin_key(gear)
    default = pin_diameter_mm is None
    d = default_pin_diameter_mm(gear) if default else pin_diameter_mm
    R, foot, n = pin_centre_radius_mm(gear, d, key)
    d = float(d)
    z = gear.teeth
    factor = 1.0 if z % 2 == 0 else math.cos(math.pi / (2.0 * z))
    sgn = -1.0 if gear.internal else 1.0
    M = 2.0 * R * factor + sgn * d
    th = tooth_thickness(gear)
    e = _axis(gear)
    je = np.array([-e[1], e[0]])
    dR_dtheta = R * float(n @ je) / float(n @ e)
    # the right flank turned by theta = -/+ ds / (2 r) thickens the tooth by ds
    dtheta_ds = (1.0 if gear.internal else -1.0) / (2.0 * th.radius_mm)
    dM_ds = 2.0 * factor * dR_dtheta * dtheta_ds
    return PinDimension(
        gear=gear.name, internal=gear.internal,
        kind="between pins" if gear.internal else "over pins",
        pin_diameter_mm=d, default_pin=default, pin_centre_radius_mm=R, dimension_mm=M,
        contact_radius_mm=float(np.hypot(*foot)), dM_ds=dM_ds,
        tooth_thickness_mm=th.tooth_mm, space_width_mm=th.space_mm,
        chordal_thickness_mm=th.chordal_mm, chordal_height_mm=th.chordal_height_mm,
        reference_radius_mm=th.radius_mm)

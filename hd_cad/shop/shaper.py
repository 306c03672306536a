"""The pinion-type shaper cutter for an internal gear, the gear it re-cuts, and the two
interference checks of internal gears with few teeth of difference (pure numpy/scipy).

Generating frame (gear frame, mm, rad): gear centre at the origin, its tooth space 0 on +Y;
the cutter (``z_c`` teeth, pitch radius r_c = m z_c / 2) centred at (0, a) with
a = R - r_c, R = m z / 2; the pitch point (0, R). Gear and cutter turn the same way, the
gear by psi and the cutter by psi_c = R psi / r_c (pitch circles rolling). A gear point p
with unit normal n (out of the material into the space) touches the cutter at the psi where
its normal passes through the pitch point: in the gear frame the normal line meets the
pitch circle |q| = R at q (the root nearer p, the real contact), and Rot(psi) q = (0, R).
The cutter's tooth 0 (centred on +Y of the cutter frame) is the envelope of the gear's
space 0 seen from the cutter, from the root up: the trajectory of the gear's tooth-tip
corner (the cutter's root fillet, tangent to the root circle R_tip - a), the envelope of
each flank piece with the trajectories of the salient corners between them, up to the
cutter's tip circle R_root - a. Where the gear's normal line misses the pitch circle (the
radial root wall above R) the gear has no generating position: the cutter's tip corner
cuts it (a trochoidal fillet, material left on the wall).

The re-cut is the inverse map of the fitted cutter (normal line to the cutter pitch circle,
psi_c, back to the gear frame); the checks place the sampled cutter outline at generating
positions and test it against the design gear's material (polar graph) with the exact
distance to the material boundary as the depth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import BSpline as _ScipyBSpline
from scipy.optimize import brentq
from scipy.spatial import cKDTree

from hd_cad.errors import DesignError
from hd_cad.sections.biarc import fit_bspline
from hd_cad.sections.primitives import Arc, BSpline, Primitive
from hd_cad.shop.gears import ShopGear, mirror, point_tangent, sample_chain
from hd_cad.shop.gears import rotate as _rot
from hd_cad.shop.recut import Recut, make_recut

#: Clearance (in modules) added to the whole tooth depth for the withdrawal of the trimming
#: check.
RETRACT_CLEARANCE_MODULES = 0.25
#: Interference deeper than this (mm) makes a cutter unsafe.
CHECK_TOLERANCE_MM = 1.0e-3


# --------------------------------------------------------------------------- helpers

def _cross(a: np.ndarray, b: np.ndarray):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _pitch_hit(p: np.ndarray, n: np.ndarray, radius: float, far=None):
    """Where the normal lines p + t n (p, n (k, 2), n unit) meet the circle |q| = radius:
    the root nearer p (or, where ``far`` (k,) is True, the farther one). Returns
    (q (k, 2), ok (k,) bool: the line meets the circle)."""
    pn = np.sum(p * n, -1)
    disc = pn * pn - np.sum(p * p, -1) + radius * radius
    sq = np.sqrt(np.maximum(disc, 0.0))
    t1, t2 = -pn + sq, -pn - sq
    near = np.abs(t1) <= np.abs(t2)
    if far is not None:
        near = near ^ np.asarray(far, bool)
    t = np.where(near, t1, t2)
    return p + t[..., None] * n, disc >= -1e-12 * radius * radius


def _angle_from_y(q: np.ndarray) -> np.ndarray:
    """Polar angle measured from +Y towards +X (rad), shape (...)."""
    return np.arctan2(q[..., 0], q[..., 1])


# --------------------------------------------------------------------------- the cutter

@dataclass(frozen=True)
class ShaperCutter:
    """A pinion-type shaper cutter for one internal gear (mm, rad; cutter frame, origin on
    its axis, tooth 0 centred on +Y).

    ``teeth`` z_c; ``pitch_radius_mm`` r_c; ``centre_distance_mm`` a = R - r_c at full
    depth; ``tip_radius_mm`` R_root - a and ``root_radius_mm`` R_tip - a (R_root, R_tip: the
    gear's); ``envelope_xy_mm`` (n, 2) the exact envelope of the right flank of tooth 0,
    root to tip, ``envelope_normal`` (n, 2) its unit normals out of the cutter material,
    ``envelope_psi_rad`` (n,) the gear's generating angle of each point and
    ``envelope_source`` (n,) what gear feature generated it ("tip corner J0", "tip path",
    "conjugate", "corner J2", ...); ``flank`` the right flank fitted as one clamped cubic
    B-spline (root to tip, G1 with the root circle) within ``tolerance_mm``,
    ``fit_deviation_mm`` its worst deviation from the envelope points; ``tip_corner_mm``
    the corner where the flank meets the tip circle, ``root_point_mm`` where it leaves the
    root circle."""

    gear: str
    gear_teeth: int
    teeth: int
    module_mm: float
    pitch_radius_mm: float
    centre_distance_mm: float
    tip_radius_mm: float
    root_radius_mm: float
    tolerance_mm: float
    envelope_xy_mm: np.ndarray = field(repr=False)
    envelope_normal: np.ndarray = field(repr=False)
    envelope_psi_rad: np.ndarray = field(repr=False)
    envelope_source: np.ndarray = field(repr=False)
    flank: BSpline = field(repr=False)
    fit_deviation_mm: float
    tip_corner_mm: tuple[float, float]
    root_point_mm: tuple[float, float]

    @property
    def pitch_rad(self) -> float:
        """Angular pitch 2 pi / z_c."""
        return 2.0 * math.pi / self.teeth

    def tooth(self) -> tuple[Primitive, ...]:
        """Tooth 0 counter-clockwise, from the middle of the space on its right to the
        middle of the space on its left: root arc, right flank, tip arc, left flank, root
        arc."""
        half = math.pi / self.teeth
        a_root = math.atan2(self.root_point_mm[1], self.root_point_mm[0])
        a_tip = math.atan2(self.tip_corner_mm[1], self.tip_corner_mm[0])
        r0, rt = self.root_radius_mm, self.tip_radius_mm
        left = mirror(self.flank).reversed()
        return (Arc((0.0, 0.0), r0, math.pi / 2 - half, a_root - (math.pi / 2 - half)),
                self.flank,
                Arc((0.0, 0.0), rt, a_tip, 2.0 * (math.pi / 2 - a_tip)),
                left,
                Arc((0.0, 0.0), r0, math.pi - a_root, a_root - (math.pi / 2 - half)))

    def profile(self, whole: bool = True) -> tuple[Primitive, ...]:
        """The cutter outline as primitives, counter-clockwise: every tooth (``whole``)
        or tooth 0 only (for a DXF of the tooth form)."""
        one = self.tooth()
        if not whole:
            return one
        return tuple(p.transformed(k * self.pitch_rad) for k in range(self.teeth)
                     for p in one)

    def outline_points(self, spacing_mm: float = 0.005, whole: bool = False) -> np.ndarray:
        """Points along the outline of tooth 0 (or the whole cutter), shape (N, 2), about
        ``spacing_mm`` apart, counter-clockwise, no point repeated."""
        pts = []
        for p in self.tooth():
            length = _length(p)
            n = max(int(math.ceil(length / spacing_mm)) + 1, 3)
            pts.append(p.sample(n)[:-1])
        one = np.vstack(pts)
        if not whole:
            return one
        return np.vstack([_rot(one, k * self.pitch_rad) for k in range(self.teeth)])

    def arrays(self) -> dict[str, np.ndarray]:
        """Columns for a CSV of the right flank's envelope points (mm, rad, deg)."""
        xy = self.envelope_xy_mm
        return {"x_mm": xy[:, 0], "y_mm": xy[:, 1], "radius_mm": np.hypot(*xy.T),
                "normal_x": self.envelope_normal[:, 0],
                "normal_y": self.envelope_normal[:, 1],
                "generating_angle_deg": np.degrees(self.envelope_psi_rad),
                "source": self.envelope_source}

    def to_dict(self) -> dict:
        """The summary for JSON (mm, deg)."""
        sp = self.flank
        return {"gear": self.gear, "gear_teeth": self.gear_teeth, "cutter_teeth": self.teeth,
                "module_mm": self.module_mm, "pitch_radius_mm": self.pitch_radius_mm,
                "pitch_diameter_mm": 2.0 * self.pitch_radius_mm,
                "centre_distance_mm": self.centre_distance_mm,
                "tip_radius_mm": self.tip_radius_mm, "root_radius_mm": self.root_radius_mm,
                "tip_corner_mm": list(self.tip_corner_mm),
                "root_point_mm": list(self.root_point_mm),
                "tolerance_mm": self.tolerance_mm,
                "fit_deviation_mm": self.fit_deviation_mm,
                "envelope_points": int(len(self.envelope_xy_mm)),
                "flank_bspline": {"degree": sp.degree, "knots": list(sp.knots),
                                  "control_mm": [list(c) for c in sp.control]}}


def _length(p: Primitive) -> float:
    if isinstance(p, Arc):
        return abs(p.radius * p.sweep)
    xy = p.sample(200)
    return float(np.hypot(*np.diff(xy, axis=0).T).sum())


def _check_teeth(gear: ShopGear, z_c: int, key: str = "shop.cutter_teeth") -> None:
    if not gear.internal:
        raise DesignError(f"{key}: a shaper cutter is made here for an internal gear only, "
                          f"not the {gear.label}")
    if int(z_c) != z_c or z_c < 6:
        raise DesignError(f"{key} = {z_c}: a shaper cutter needs a whole number of teeth, "
                          f"at least 6")
    if z_c >= gear.teeth:
        raise DesignError(f"{key} = {z_c}: the shaper cutter must have fewer teeth than "
                          f"the {gear.label} (z = {gear.teeth}) it cuts inside")


def _gear_to_cutter(p, n, R, r_c, a, far=None):
    """Map gear-frame points p with normals n (into the space) to the cutter frame: (c,
    cutter outward normals, psi, ok); ``far`` as in :func:`_pitch_hit`."""
    q, ok = _pitch_hit(p, n, R, far)
    psi = _angle_from_y(q)                  # Rot(psi) q lies on +Y
    psi_c = psi * R / r_c
    world = _rot(p, psi) - np.array([0.0, a])
    c = _rot(world, -psi_c)
    nc = -_rot(n, psi - psi_c)
    return c, nc, psi, ok


def _cutter_to_gear(c, nc, R, r_c, a):
    """Map cutter-frame points c with outward normals nc to the gear frame: (g, psi, ok)."""
    q, ok = _pitch_hit(c, nc, r_c)
    psi_c = _angle_from_y(q)
    psi = psi_c * r_c / R
    world = _rot(c, psi_c) + np.array([0.0, a])
    return _rot(world, -psi), psi, ok


def _sources(gear: ShopGear, n_per: int):
    """The gear features of the space's right flank in order from the tip circle: a list of
    (label, sampler(u) -> (p (k, 2), n (k, 2))) with u in [0, 1]; salient corners (the
    tooth-tip corner J0 and the joints) as fans of normals at one point."""
    prims = gear.right_flank
    out = []

    def normals(p, u):
        xy, t = point_tangent(p, np.asarray(u, float))
        return xy, np.column_stack([-t[:, 1], t[:, 0]])

    def fan(label, pt, na, nb):
        d = math.atan2(float(_cross(na, nb)), float(na @ nb))
        if d >= 0.0:                       # re-entrant (or smooth) corner: no fan
            return
        th0 = math.atan2(na[1], na[0])
        pt = np.asarray(pt, float)
        R2 = gear.pitch_radius_mm ** 2

        def disc(u):
            th = th0 + d * u
            pn = pt[0] * math.cos(th) + pt[1] * math.sin(th)
            return pn * pn - pt @ pt + R2
        # the corner's trajectory: the nearer roots while the normal line meets the pitch
        # circle, then (past the tangent, an inflection of the path) the farther ones back
        u_star = 1.0 if disc(1.0) >= 0.0 else brentq(disc, 0.0, 1.0, xtol=1e-15)

        def f(u, pt=pt, th0=th0, d=d, u_star=u_star):
            u = np.asarray(u, float)
            if u_star < 1.0:
                back = u > 0.5
                w = np.where(back, 2.0 - 2.0 * u, 2.0 * u) * u_star
            else:
                back, w = np.zeros(u.shape, bool), u
            th = th0 + d * w
            return (np.tile(pt, (th.size, 1)), np.column_stack([np.cos(th), np.sin(th)]),
                    back)
        out.append((label, f, max(8, int(abs(d) / math.pi * n_per))
                    * (2 if u_star < 1.0 else 1)))

    j0, _ = normals(prims[0], [0.0])
    fan("tip corner J0", j0[0], -j0[0] / np.linalg.norm(j0[0]), normals(prims[0], [0.0])[1][0])
    for i, p in enumerate(prims):
        if i > 0:
            _, na = normals(prims[i - 1], [1.0])
            xy, nb = normals(p, [0.0])
            fan(f"corner J{i}", xy[0], na[0], nb[0])
        out.append((gear.flank_kinds[i], lambda u, p=p: normals(p, u) + (None,), n_per))
    return out


def shaper_cutter(gear: ShopGear, z_c: int, *, tolerance_mm: float = 1e-4,
                  n_per_piece: int = 400, key: str = "shop.cutter_teeth") -> ShaperCutter:
    """The shaper cutter of ``z_c`` teeth that generates the internal ``gear``'s space: the
    envelope of its right flank in the cutter frame, fitted within ``tolerance_mm`` (see
    the module notes). ``n_per_piece`` envelope points per flank piece."""
    _check_teeth(gear, z_c, key)
    m, z = gear.module_mm, gear.teeth
    R, r_c = gear.pitch_radius_mm, m * z_c / 2.0
    a = R - r_c
    r_tip, r_root = gear.root_radius_mm - a, gear.tip_radius_mm - a
    xs, ns, psis, labels = [], [], [], []
    done = False
    for label, f, n in _sources(gear, n_per_piece):
        u = np.linspace(0.0, 1.0, n)
        p, nn, far = f(u)
        c, nc, psi, ok = _gear_to_cutter(p, nn, R, r_c, a, far)
        rad = np.hypot(*c.T)
        over = np.nonzero(rad >= r_tip)[0]
        stop = over[0] if over.size else n
        if not ok[:stop].all():
            bad = p[np.nonzero(~ok[:stop])[0][0]]
            raise DesignError(
                f"{key} = {z_c}: the {gear.label}'s {label} at radius "
                f"{math.hypot(*bad):.4f} mm has no generating position below the cutter's "
                f"tip circle; no shaper cutter generates this flank")
        if over.size:
            if stop == 0:                   # crossing exactly at the start
                keep = 0
                uc = 0.0
            else:                           # bisection for the tip circle crossing
                lo, hi = u[stop - 1], u[stop]
                for _ in range(60):
                    mid = 0.5 * (lo + hi)
                    pm, nm, fm = f(np.array([mid]))
                    cm = _gear_to_cutter(pm, nm, R, r_c, a, fm)[0]
                    if math.hypot(*cm[0]) >= r_tip:
                        hi = mid
                    else:
                        lo = mid
                keep, uc = stop, hi
            pe, ne, fe = f(np.array([uc]))
            ce, nce, psie, _ = _gear_to_cutter(pe, ne, R, r_c, a, fe)
            c = np.vstack([c[:keep], ce])
            nc = np.vstack([nc[:keep], nce])
            psi = np.concatenate([psi[:keep], psie])
            done = True
        xs.append(c)
        ns.append(nc)
        psis.append(psi)
        labels += [label] * len(c)
        if done:
            break
    if not done:
        raise DesignError(f"{key} = {z_c}: the envelope of the {gear.label}'s flank never "
                          f"reaches the cutter's tip circle (radius {r_tip:.4f} mm)")
    xy, nrm, psi = np.vstack(xs), np.vstack(ns), np.concatenate(psis)
    src = np.asarray(labels)
    step = np.hypot(*np.diff(xy, axis=0).T)
    keep = np.r_[True, step > 1e-9]
    xy, nrm, psi, src = xy[keep], nrm[keep], psi[keep], src[keep]
    # a usable tooth: radius rising and polar angle from +Y falling from root to tip
    r, ang = np.hypot(*xy.T), _angle_from_y(xy)
    if np.any(np.diff(r) <= 0) or np.any(np.diff(ang) > 1e-12) or ang[-1] <= 0:
        i = int(np.argmax((np.diff(r) <= 0) | (np.diff(ang) > 1e-12)))
        raise DesignError(
            f"{key} = {z_c}: the shaper cutter's envelope folds back (undercut of the "
            f"cutter tooth near cutter radius {r[i]:.4f} mm); choose another tooth count")
    if ang[0] >= math.pi / z_c:
        raise DesignError(f"{key} = {z_c}: the shaper cutter's teeth meet at the root "
                          f"(no root land); choose more teeth")
    tangents = np.column_stack([-nrm[:, 1], nrm[:, 0]])
    try:
        fit = fit_bspline(xy, tolerance_mm, tangents=tangents)
    except ValueError as e:
        raise DesignError(f"{key} = {z_c}: the shaper cutter's flank cannot be fitted "
                          f"({e})") from None
    return ShaperCutter(
        gear=gear.name, gear_teeth=z, teeth=int(z_c), module_mm=m, pitch_radius_mm=r_c,
        centre_distance_mm=a, tip_radius_mm=r_tip, root_radius_mm=r_root,
        tolerance_mm=float(tolerance_mm), envelope_xy_mm=xy, envelope_normal=nrm,
        envelope_psi_rad=psi, envelope_source=src, flank=fit.spline,
        fit_deviation_mm=max(fit.worst_deviation_mm, fit.worst_between_mm),
        tip_corner_mm=tuple(map(float, xy[-1])), root_point_mm=tuple(map(float, xy[0])))


# --------------------------------------------------------------------------- the re-cut

def _flank_eval(sp: BSpline, u: np.ndarray):
    """Points (k, 2) and unit outward normals (k, 2) of a cutter right flank (root to tip,
    material on the left) at parameters ``u`` in [0, 1]."""
    c = _ScipyBSpline(np.asarray(sp.knots), np.asarray(sp.control), sp.degree)
    k0, k1 = sp.knots[0], sp.knots[-1]
    t = k0 + (k1 - k0) * np.asarray(u, float)
    d = c.derivative()(t)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    return c(t), np.column_stack([d[:, 1], -d[:, 0]])


def recut_internal(gear: ShopGear, cutter: ShaperCutter, n: int = 3001) -> Recut:
    """The right flank of space 0 as the FITTED cutter cuts it: the envelope in the gear
    frame of the cutter's flank B-spline (``n`` points at parameters off the fit's nodes)
    and of its tip corner (a fan of normals: the trochoidal fillet where the design has its
    root wall; the cutter's tip arc cuts the root circle, not part of the flank); only the outer branch of the envelope is kept (where the
    envelope loops, the inner branch lies in the region the cutter sweeps)."""
    R, r_c, a = gear.pitch_radius_mm, cutter.pitch_radius_mm, cutter.centre_distance_mm
    u = (np.arange(n) + 0.5 + 0.1234 * np.sin(np.arange(n))) / n   # not the nodes
    c, nc = _flank_eval(cutter.flank, u)
    k = np.asarray(cutter.tip_corner_mm)
    ne = _flank_eval(cutter.flank, np.array([1.0]))[1][0]
    nr = k / np.linalg.norm(k)
    d = math.atan2(float(_cross(ne, nr)), float(ne @ nr))
    th = math.atan2(ne[1], ne[0]) + d * np.linspace(0.0, 1.0, max(n // 10, 20))
    fan_n = np.column_stack([np.cos(th), np.sin(th)])
    pts = np.vstack([c, np.tile(k, (len(th), 1))])
    nrm = np.vstack([nc, fan_n])
    g, _, ok = _cutter_to_gear(pts, nrm, R, r_c, a)
    g = g[ok]
    return make_recut(gear, f"shaper cutter z_c = {cutter.teeth}", g[_outer(g)])


def _outer(xy: np.ndarray, tol_rad: float = 1e-10) -> np.ndarray:
    """Which points (n, 2) of an ordered envelope of a right flank lie on its outer branch:
    none of the envelope's chords at the same radius reaches a larger polar angle from +Y
    (a point below one is inside the region the cutter sweeps: a loop of the envelope, not
    the cut surface). Returns (n,) bool."""
    r, b = np.hypot(*xy.T), _angle_from_y(xy)
    r0, r1, b0, b1 = r[:-1], r[1:], b[:-1], b[1:]
    lo, hi = np.minimum(r0, r1), np.maximum(r0, r1)
    keep = np.ones(len(xy), bool)
    for start in range(0, len(xy), 1024):
        rr = r[start:start + 1024, None]
        span = (rr >= lo) & (rr <= hi) & (hi > lo)
        t = np.where(span, (rr - r0) / np.where(hi > lo, r1 - r0, 1.0), 0.0)
        bm = np.where(span, b0 + t * (b1 - b0), -np.inf).max(axis=1)
        keep[start:start + 1024] = b[start:start + 1024] >= bm - tol_rad
    return keep


# --------------------------------------------------------------------------- the checks

class _GearMaterial:
    """The design gear's material (internal gear, gear frame) as a polar graph, with the
    distance of points to its boundary (exact to a dense polyline of the exact flank)."""

    def __init__(self, gear: ShopGear, spacing_mm: float = 2e-4):
        self.gear = gear
        self.pitch = gear.pitch_rad
        self.r_tip, self.r_root = gear.tip_radius_mm, gear.root_radius_mm
        length = sum(_length(p) for p in gear.right_flank)
        fp = sample_chain(gear.right_flank, max(int(length / spacing_mm /
                                                    len(gear.right_flank)), 50))
        xy = fp.xy[np.r_[True, np.hypot(*np.diff(fp.xy, axis=0).T) > 1e-12]]
        r, b = np.hypot(*xy.T), _angle_from_y(xy)
        order = np.argsort(r)
        self.r_f, self.b_f = r[order], b[order]
        half = math.pi / gear.teeth
        b0, b3 = b[0], b[-1]
        nt = max(int((half - b0) * self.r_tip / spacing_mm), 4)
        nr = max(int(b3 * self.r_root / spacing_mm), 4)
        tip = self.r_tip * np.column_stack([np.sin(np.linspace(half, b0, nt)),
                                            np.cos(np.linspace(half, b0, nt))])
        root = self.r_root * np.column_stack([np.sin(np.linspace(b3, 0.0, nr)),
                                              np.cos(np.linspace(b3, 0.0, nr))])
        wedge = np.vstack([tip[:-1], xy, root[1:]])
        copies = [wedge, wedge * [-1.0, 1.0], _rot(wedge * [-1.0, 1.0], -2.0 * half)]
        self.poly = np.vstack(copies)
        self.copy = np.repeat(np.arange(3), len(wedge))
        self.tree = cKDTree(self.poly)

    def reduce(self, xy: np.ndarray) -> np.ndarray:
        """Points turned by whole pitches onto space 0 and mirrored to x >= 0 (n, 2)."""
        ang = _angle_from_y(xy)
        k = np.round(ang / self.pitch)
        q = _rot(xy, k * self.pitch)        # onto space 0
        return np.column_stack([np.abs(q[:, 0]), q[:, 1]])

    def inside(self, q: np.ndarray) -> np.ndarray:
        """For reduced points q: True inside the material."""
        r, b = np.hypot(*q.T), _angle_from_y(q)
        bf = np.interp(r, self.r_f, self.b_f)
        return (r >= self.r_root) | ((r >= self.r_tip) & (b > bf))

    def distance(self, q: np.ndarray) -> np.ndarray:
        """Distance of reduced points q (n, 2) to the material boundary (mm)."""
        _, i = self.tree.query(q)
        best = np.hypot(*(self.poly[i] - q).T)
        for j in (i - 1, i + 1):
            j = np.clip(j, 0, len(self.poly) - 1)
            same = self.copy[j] == self.copy[i]
            a, b = self.poly[i], self.poly[j]
            d = b - a
            dd = np.maximum(np.sum(d * d, 1), 1e-300)
            t = np.clip(np.sum((q - a) * d, 1) / dd, 0.0, 1.0)
            e = np.hypot(*(a + t[:, None] * d - q).T)
            best = np.where(same, np.minimum(best, e), best)
        return best

    def worst(self, xy: np.ndarray, batch: int = 4096) -> tuple[float, int]:
        """The largest depth of gear-frame points (n, 2) inside the material (mm) and the
        index of that point (0.0, 0 when none is inside). Exact distances are taken in
        order of an upper bound (the arc to the flank at the same radius, plus the
        radial excess over the root circle) until the bound falls below the best."""
        q = self.reduce(xy)
        ins = np.nonzero(self.inside(q))[0]
        if not ins.size:
            return 0.0, 0
        qi = q[ins]
        r, b = np.hypot(*qi.T), _angle_from_y(qi)
        rr = np.minimum(r, self.r_root)
        ub = rr * np.abs(b - np.interp(rr, self.r_f, self.b_f)) + (r - rr)
        order = np.argsort(-ub)
        best, where = -1.0, 0
        for start in range(0, len(order), batch):
            idx = order[start:start + batch]
            if ub[idx[0]] < best:
                break
            d = self.distance(qi[idx])
            j = int(np.argmax(d))
            if d[j] > best:
                best, where = float(d[j]), int(ins[idx[j]])
        return best, where

    def depth(self, xy: np.ndarray) -> np.ndarray:
        """How deep gear-frame points (n, 2) lie inside the material (mm; 0 outside)."""
        q = self.reduce(xy)
        ins = self.inside(q)
        out = np.zeros(len(xy))
        if ins.any():
            out[ins] = self.distance(q[ins])
        return out


@dataclass(frozen=True)
class Interference:
    """The worst cut of the cutter into the design gear's material in one check (mm, deg):
    ``depth_mm`` the largest distance of a cutter point inside the material from the
    material's boundary (0: none); where: ``radius_mm`` and ``angle_deg`` (polar angle
    from +Y counter-clockwise, gear frame) of that point, ``space`` the index of the tooth
    space nearest it (space k centred at k 2 pi / z; 0: the one generated at psi = 0), ``generating_angle_deg`` the gear's angle
    psi and ``withdrawal_mm`` the cutter's withdrawal from full depth."""

    depth_mm: float
    radius_mm: float
    angle_deg: float
    space: int
    generating_angle_deg: float
    withdrawal_mm: float

    def describe(self) -> str:
        if self.depth_mm <= 0.0:
            return "no cut"
        return (f"{self.depth_mm * 1e3:.1f} um deep at radius {self.radius_mm:.3f} mm, "
                f"{self.angle_deg:+.2f} deg, generating angle "
                f"{self.generating_angle_deg:+.2f} deg"
                + (f", withdrawn {self.withdrawal_mm:.3f} mm" if self.withdrawal_mm else ""))


@dataclass(frozen=True)
class CutterCheck:
    """Both interference checks of one cutter against one internal gear.

    ``tip``: the cutter at full depth through the whole generating motion (its teeth
    against every gear tooth: tip interference, including tip-to-tip on entry and exit);
    ``trimming``: the cutter withdrawn along the line of centres from full depth by
    ``withdrawal_mm`` (whole depth + clearance) at generating positions over one cutter
    pitch; ``tolerance_mm`` the depth allowed (the fit's own error cuts a little);
    ``safe`` both within it; ``resolution_mm`` the sampling step of the check (the largest
    move of a sampled cutter point between positions, and the spacing along the
    outline)."""

    gear: str
    cutter_teeth: int
    tip: Interference
    trimming: Interference
    withdrawal_mm: float
    tolerance_mm: float
    resolution_mm: float
    safe: bool

    def to_dict(self) -> dict:
        from dataclasses import asdict
        return asdict(self)


def _interference(mat, xy, psi, s) -> Interference:
    depth, i = mat.worst(xy)
    p = xy[i]
    ang = _angle_from_y(p[None])[0]
    return Interference(depth, float(math.hypot(*p)), float(-math.degrees(ang)),
                        int(np.round(-ang / mat.pitch)), float(math.degrees(psi[i])),
                        float(s[i]))


def _place(c, psi, z_c, z, a, s=0.0, k=0):
    """Cutter-frame points c (p, 2) of tooth k at gear angles psi (m,) and withdrawal s
    (m,) -> gear-frame points (m, p, 2)."""
    psi = np.asarray(psi, float)[:, None]
    psi_c = psi * z / z_c + k * 2.0 * math.pi / z_c
    s = np.broadcast_to(np.asarray(s, float), psi.shape[:1])[:, None]
    w = _rot(c[None], psi_c)
    w = w + np.stack([np.zeros_like(s), a - s], -1)
    return _rot(w, -psi)


def cutter_check(gear: ShopGear, cutter: ShaperCutter, *,
                 tolerance_mm: float = CHECK_TOLERANCE_MM, resolution_mm: float = 0.01,
                 clearance_mm: float | None = None, n_trim_positions: int = 8
                 ) -> CutterCheck:
    """Tip interference and trimming on retraction of ``cutter`` against ``gear``.

    The outline of tooth 0 (points ``resolution_mm`` apart) is placed at generating
    positions ``resolution_mm`` of relative travel apart; at the worst position both are
    refined tenfold around it. Tip check: tooth 0 over every position where it reaches
    the gear's tip circle (by symmetry tooth k at psi is tooth 0 at psi + k 2 pi / z).
    Trimming: each tooth that reaches into the gear, the cutter withdrawn by 0 ..
    whole depth + ``clearance_mm`` (default 0.25 m) in steps of 4 ``resolution_mm`` at
    ``n_trim_positions`` generating positions over one cutter pitch."""
    z, z_c = gear.teeth, cutter.teeth
    a, rho_t = cutter.centre_distance_mm, cutter.tip_radius_mm
    mat = _GearMaterial(gear)
    h = resolution_mm
    clearance = RETRACT_CLEARANCE_MODULES * gear.module_mm if clearance_mm is None \
        else clearance_mm
    withdrawal = gear.root_radius_mm - gear.tip_radius_mm + clearance
    reach = rho_t + cutter.pitch_radius_mm            # bound on a point's distance to P
    rel = abs(1.0 - z_c / z)                          # relative turn per cutter turn
    # --- tip interference, full depth
    kappa = (gear.tip_radius_mm ** 2 - a * a - rho_t ** 2) / (2.0 * a * rho_t)
    phi = math.pi if kappa <= -1.0 else min(math.pi, math.acos(min(kappa, 1.0))
                                            + 2.0 * math.pi / z_c)
    psi_max = phi * z_c / z

    def tip_scan(c, psi):
        g = _place(c, psi, z_c, z, a).reshape(-1, 2)
        return _interference(mat, g, np.repeat(psi, len(c)), np.zeros(len(g)))

    c = cutter.outline_points(h)
    n = max(int(math.ceil(2 * psi_max * z / z_c * rel * reach / h)), 16)
    psi = np.linspace(-psi_max, psi_max, n)
    tip = tip_scan(c, psi)
    if tip.depth_mm > 0.0:                            # refine around the worst
        dpsi = psi[1] - psi[0]
        p0 = math.radians(tip.generating_angle_deg)
        c2 = cutter.outline_points(h / 10.0)
        tip = max(tip, tip_scan(c2, np.linspace(p0 - dpsi, p0 + dpsi, 41)),
                  key=lambda t: t.depth_mm)
    # --- trimming on retraction
    # kappa: the cosine of the cutter angle where its tip circle meets the gear's tip circle
    phi0 = math.pi if kappa <= -1.0 else math.acos(min(kappa, 1.0)) + 2 * math.pi / z_c
    ks = [k for k in range(-(z_c // 2), z_c - z_c // 2)
          if abs(k * 2 * math.pi / z_c) <= phi0 + 2 * math.pi / z_c]
    n_psi = n_trim_positions
    n_s = max(int(math.ceil(withdrawal / (4.0 * h))), 8)

    def trim_scan(c, psi1, s1, ks):
        P, S = np.meshgrid(psi1, s1, indexing="ij")
        P, S = P.ravel(), S.ravel()
        best = None
        for k in ks:
            g = _place(c, P, z_c, z, a, S, k).reshape(-1, 2)
            it = _interference(mat, g, np.repeat(P, len(c)), np.repeat(S, len(c)))
            if best is None or it.depth_mm > best.depth_mm:
                best, kb = it, k
        return best, kb

    psi1 = np.linspace(0.0, 2 * math.pi / z, n_psi, endpoint=False)
    s1 = np.linspace(0.0, withdrawal, n_s)
    trim, kb = trim_scan(c, psi1, s1[1:], ks)
    if trim.depth_mm > 0.0:
        p0, s0 = math.radians(trim.generating_angle_deg), trim.withdrawal_mm
        dp, ds = psi1[1] - psi1[0], s1[1] - s1[0]
        c2 = cutter.outline_points(h / 10.0)
        t2, _ = trim_scan(c2, np.linspace(p0 - dp, p0 + dp, 21),
                          np.clip(np.linspace(s0 - ds, s0 + ds, 21), ds / 10, withdrawal),
                          [kb])
        if t2.depth_mm > trim.depth_mm:
            trim = t2
    safe = tip.depth_mm <= tolerance_mm and trim.depth_mm <= tolerance_mm
    return CutterCheck(gear=gear.name, cutter_teeth=z_c, tip=tip, trimming=trim,
                       withdrawal_mm=withdrawal, tolerance_mm=tolerance_mm,
                       resolution_mm=h, safe=bool(safe))


# --------------------------------------------------------------------------- choosing z_c

@dataclass(frozen=True)
class CutterRow:
    """One line of :func:`cutter_table`: ``cutter_teeth`` z_c, the tip-interference and
    trimming depths (mm; None when no cutter could be made), ``safe``, and ``note`` (why
    not, or "")."""

    cutter_teeth: int
    pitch_diameter_mm: float
    tip_interference_mm: float | None
    trimming_mm: float | None
    safe: bool
    note: str = ""


def cutter_table(gear: ShopGear, z_candidates, *, tolerance_mm: float = 2e-4,
                 resolution_mm: float = 0.02) -> tuple[CutterRow, ...]:
    """Each candidate tooth count z_c built (fit ``tolerance_mm``) and checked
    (:func:`cutter_check`); candidates at or beyond the gear's z are not made."""
    rows = []
    for z_c in z_candidates:
        z_c = int(z_c)
        d_p = gear.module_mm * z_c
        try:
            cut = shaper_cutter(gear, z_c, tolerance_mm=tolerance_mm, n_per_piece=200)
        except DesignError as e:
            rows.append(CutterRow(z_c, d_p, None, None, False, str(e).split(": ", 1)[-1]))
            continue
        ck = cutter_check(gear, cut, resolution_mm=resolution_mm)
        note = "" if ck.safe else "; ".join(
            f"{name}: {it.describe()}" for name, it in
            (("tip interference", ck.tip), ("trimming", ck.trimming))
            if it.depth_mm > ck.tolerance_mm)
        rows.append(CutterRow(z_c, d_p, ck.tip.depth_mm, ck.trimming.depth_mm, ck.safe,
                              note))
    return tuple(rows)


#: Nominal pitch diameters (mm) of the fine-module disc shaper cutters tried, in order of
#: preference (the common 50 mm disc, then the smaller 38 and 25 mm ones).
NOMINAL_PITCH_DIAMETERS_MM = (50.0, 38.0, 25.0)


def default_cutter_teeth(gear: ShopGear) -> int:
    """A sensible z_c: the first of :data:`NOMINAL_PITCH_DIAMETERS_MM` whose tooth count
    (d / m, rounded) is below z and safe for ``gear`` (checked), else the largest safe z_c
    of a scan below the smallest."""
    m, z = gear.module_mm, gear.teeth
    tried = set()
    for d in NOMINAL_PITCH_DIAMETERS_MM:
        z_c = int(round(d / m))
        if z_c >= z or z_c < 6 or z_c in tried:
            continue
        tried.add(z_c)
        if cutter_table(gear, [z_c])[0].safe:
            return z_c
    for z_c in range(min(z - 1, int(round(min(NOMINAL_PITCH_DIAMETERS_MM) / m))), 5, -1):
        if z_c not in tried and cutter_table(gear, [z_c])[0].safe:
            return z_c
    raise DesignError(f"shop.cutter_teeth: no shaper cutter tooth count is safe for the "
                      f"{gear.label} (z = {z})")


def require_safe_cutter(gear: ShopGear, z_c: int, key: str = "shop.cutter_teeth",
                        candidates=None) -> CutterCheck:
    """The check of cutter ``z_c`` for ``gear``; raises :class:`DesignError` naming ``key``
    and ``z_c`` when it cannot be made or interferes, with the safe values among
    ``candidates`` (default: a scan of z_c from 20 to z - 1)."""
    _check_teeth(gear, z_c, key)
    try:
        cut = shaper_cutter(gear, z_c, key=key)
        ck = cutter_check(gear, cut)
        reason = None if ck.safe else "; ".join(
            f"{name} {it.describe()}" for name, it in
            (("tip interference", ck.tip), ("trimming on retraction", ck.trimming))
            if it.depth_mm > ck.tolerance_mm)
    except DesignError as e:
        reason, ck = str(e).split(": ", 1)[-1], None
    if reason is None:
        return ck
    what = "interferes with" if ck is not None else "cannot be made for"
    rows = cutter_table(gear, candidates if candidates is not None else
                        scan_teeth(gear))
    safe = [r.cutter_teeth for r in rows if r.safe]
    if safe and any(not r.safe for r in rows if safe[0] < r.cutter_teeth < safe[-1]):
        safe_text = ", ".join(map(str, safe))
    else:
        safe_text = _ranges(safe)
    raise DesignError(f"{key} = {z_c}: the shaper cutter {what} the {gear.label} "
                      f"({reason}); safe values here: {safe_text or 'none'}")


def scan_teeth(gear: ShopGear) -> list[int]:
    """Candidate tooth counts for a scan: 20 .. z - 30 every 10, then every 2 up to z - 4
    (closer to z every cutter interferes and the check of each takes seconds)."""
    z = gear.teeth
    return sorted(set(range(20, z - 29, 10)) | set(range(max(20, z - 30), z - 3, 2)))


def _ranges(values) -> str:
    """'20-60 (scanned), 64' style: runs of consecutive scanned safe values joined."""
    if not values:
        return ""
    return f"{values[0]}..{values[-1]} of those scanned" if len(values) > 1 else \
        str(values[0])

"""The hob (basic rack) that generates the flexspline's tooth, and the flexspline it cuts
(pure numpy/scipy).

The flexspline is hobbed on the undeformed blank: its pitch circle r_p = m z1 / 2 rolls on
the rack's pitch line. Frames (mm, rad): the gear centre at the origin, tooth 0 on +Y; the
rack above, its pitch line tangent to the pitch circle at the pitch point (0, r_p). The gear
turned by phi (counter-clockwise) goes with the rack translated by -r_p phi along x. Rack
coordinates: x along the pitch line (0 on the centre of the rack space that forms tooth 0
at phi = 0), y = 0 on the pitch line, positive away from the gear; the rack tooth that cuts
the space beside tooth 0 is centred on x = pi m / 2.

Meshing condition (Willis): at a contact the common normal passes through the pitch
point. A gear point p with unit normal n touches the rack when the line p + t n meets the
pitch circle at q = (r_p sin phi, r_p cos phi); the rack point is then
R(phi) p + (r_p phi, -r_p). Back (re-cut): a rack point Q with normal N touches the gear
when the rack is shifted by s = -Q_x + Q_y N_x / N_y (phi = -s / r_p); the gear point is
R(-phi) (Q_x + s, Q_y + r_p). Where the line misses the pitch circle (gear side) or N is
parallel to the pitch line (rack side) there is no generating position.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from hd_cad.errors import DesignError
from hd_cad.sections.biarc import fit_bspline
from hd_cad.sections.primitives import Arc, BSpline, Line, Primitive
from hd_cad.shop.gears import ShopGear, point_tangent
from hd_cad.shop.gears import rotate as _rot
from hd_cad.shop.recut import Recut, make_recut, polar_from_axis_rad, signed_deviation_mm

#: Default clearance (in modules) between the rack's root line and the flexspline's tip circle.
CLEARANCE_MODULES = 0.25
#: Default margin (in modules) between the form radius and the working band's low end.
MARGIN_MODULES = 0.02


# --------------------------------------------------------------------------- kinematics

def gear_to_rack(p: np.ndarray, n: np.ndarray, r_p: float):
    """Generating rack points of gear points ``p`` (n, 2) with unit normals ``n`` (n, 2).

    Returns (rack points (n, 2), rack normals (n, 2) = R(phi) n, phi (n,) rad, ok (n,)):
    ``ok`` False where the normal line misses the pitch circle (no generating position; the
    other values there are NaN). Of the two meeting points the one nearer ``p``."""
    p, n = np.asarray(p, float), np.asarray(n, float)
    pn = np.sum(p * n, axis=1)
    disc = pn * pn - np.sum(p * p, axis=1) + r_p * r_p
    ok = disc >= 0.0
    sq = np.sqrt(np.where(ok, disc, np.nan))
    # the meeting point nearer p: the contact lies between it and the far side's
    t1, t2 = -pn + sq, -pn - sq
    t = np.where(np.abs(t1) <= np.abs(t2), t1, t2)
    q = p + t[:, None] * n
    phi = np.arctan2(q[:, 0], q[:, 1])
    x = _rot(p, phi) + np.column_stack([r_p * phi, np.full(phi.size, -r_p)])
    return x, _rot(n, phi), phi, ok


def rack_to_gear(q: np.ndarray, nq: np.ndarray, r_p: float):
    """Gear points cut by rack points ``q`` (n, 2) with unit normals ``nq`` (n, 2).

    Returns (gear points (n, 2), gear normals (n, 2), phi (n,) rad, ok (n,)): ``ok`` False
    where the normal is parallel to the pitch line off it (no generating position)."""
    q, nq = np.asarray(q, float), np.asarray(nq, float)
    ok = np.abs(nq[:, 1]) > 1e-12
    ny = np.where(ok, nq[:, 1], np.nan)
    s = -q[:, 0] + q[:, 1] * nq[:, 0] / ny
    phi = -s / r_p
    fixed = np.column_stack([q[:, 0] + s, q[:, 1] + r_p])
    return _rot(fixed, -phi), _rot(nq, -phi), phi, ok


def _flank_at(gear: ShopGear, k: int, u: np.ndarray):
    """Points, unit tangents (root -> tip) and unit normals out of the tooth into the space
    of the right flank's primitive ``k`` at parameters ``u``."""
    p, t = point_tangent(gear.right_flank[k], np.atleast_1d(np.asarray(u, float)))
    return p, t, np.column_stack([t[:, 1], -t[:, 0]])


def _curve_normals(item: Primitive, u: np.ndarray, material_side: float):
    """Points and unit normals of a rack curve: the tangent turned by -90 degrees times
    ``material_side`` (the sign that makes the normal point out of the rack's material)."""
    p, t = point_tangent(item, u)
    return p, material_side * np.column_stack([t[:, 1], -t[:, 0]])


# --------------------------------------------------------------------------- results

@dataclass(frozen=True)
class Singularity:
    """A singular point of the rack flank: ``kind`` "cusp" (the rack point's derivative
    along the flank changes sign) or "no generating position"; ``gear_radius_mm`` of the
    gear flank point there, ``rack_xy_mm`` its rack point (NaN when there is none)."""

    kind: str
    gear_radius_mm: float
    rack_xy_mm: tuple[float, float]


@dataclass(frozen=True)
class HobRack:
    """The basic rack of the flexspline's hob, in the rack frame (mm, rad; see the module).

    ``flank_xy_mm`` (n, 2): the exact envelope of the DCA right flank, root (bottom, near
    the tip line) to tip (top), ``flank_normal`` (n, 2) its unit normals out of the rack's
    material (towards the gear tooth), ``flank_phi_rad`` (n,) the roll angle of each contact
    and ``flank_gear_radius_mm`` (n,) the generating gear point's radius; ``flank`` the
    B-spline fitted to the used part (from the rounding's tangent point up) within
    ``fit_deviation_mm`` <= ``tolerance_mm``; ``top_extension``/``bottom_extension``: lines
    continuing the flank along its tangent to the root line / down to the rounding where
    the envelope does not reach them (None when not needed); ``rounding`` the tip rounding
    (None when its radius is 0: a sharp corner at ``corner_xy_mm``); ``tip_line_y_mm``
    (generates the root circle), ``root_line_y_mm`` (= tip circle + ``clearance_mm``);
    ``form_radius_mm``: where the generated fillet meets the generated flank;
    ``undercut_depth_mm``: the deepest cut into the design flank by the rack's tip (0 when
    none) at ``undercut_radius_mm``; ``working_band_touched``: the fillet or an undercut
    reaches into the gear's working band; ``singularities`` cusps and points without a
    generating position on the exact envelope; ``pointed_tip``: the rack tooth's flanks meet
    on its centre line above the tip line (the tip is that point, ``tip_line_y_mm`` its
    height, and there is no tip line)."""

    module_mm: float
    pitch_radius_mm: float
    tolerance_mm: float
    flank_xy_mm: np.ndarray = field(repr=False)
    flank_normal: np.ndarray = field(repr=False)
    flank_phi_rad: np.ndarray = field(repr=False)
    flank_gear_radius_mm: np.ndarray = field(repr=False)
    flank: BSpline = field(repr=False)
    fit_deviation_mm: float
    top_extension: Line | None = field(repr=False)
    bottom_extension: Line | None = field(repr=False)
    rounding: Arc | None = field(repr=False)
    corner_xy_mm: tuple[float, float]
    tip_rounding_radius_mm: float
    tip_rounding_rule: str
    tip_line_y_mm: float
    root_line_y_mm: float
    clearance_mm: float
    form_radius_mm: float
    working_radii_mm: tuple[float, float]
    undercut_depth_mm: float
    undercut_radius_mm: float
    working_band_touched: bool
    singularities: tuple[Singularity, ...]
    pointed_tip: bool = False

    @property
    def pitch_mm(self) -> float:
        """Rack pitch pi m."""
        return math.pi * self.module_mm

    def right_tooth_flank(self) -> tuple[Primitive, ...]:
        """The rack curves that cut the gear's right flank, top (root line) to bottom (tip
        line): extension, fitted flank, extension, rounding, half the tip line."""
        items: list[Primitive] = []
        if self.top_extension is not None:
            items.append(self.top_extension)
        items.append(self.flank.reversed())
        if self.bottom_extension is not None:
            items.append(self.bottom_extension)
        if self.rounding is not None:
            items.append(self.rounding)
        if not self.pointed_tip:
            start = self.rounding.end if self.rounding is not None else self.corner_xy_mm
            items.append(Line(tuple(map(float, start)),
                              (0.5 * self.pitch_mm, self.tip_line_y_mm)))
        return tuple(items)

    def profile(self) -> tuple[Primitive, ...]:
        """One rack pitch (pi m) in order from (0, root line) to (pi m, root line): half the
        root line, the flank down to the tip line, the tip line, the mirrored flank up, half
        the root line. Each item ends where the next begins."""
        half = self.right_tooth_flank()
        top = half[0].start
        items: list[Primitive] = [Line((0.0, self.root_line_y_mm), (float(top[0]), self.root_line_y_mm))]
        items += list(half)
        pm = self.pitch_mm
        for p in reversed(half):
            items.append(_mirror_x(p, pm).reversed())
        items.append(Line((pm - float(top[0]), self.root_line_y_mm), (pm, self.root_line_y_mm)))
        if self.pointed_tip:
            return tuple(items)
        # the two tip-line halves are one line
        i = len(half)
        merged = Line(items[i].start, items[i + 1].end)
        return tuple(items[:i] + [merged] + items[i + 2:])

    def flank_points(self) -> tuple[np.ndarray, np.ndarray]:
        """The exact rack flank points (n, 2) and unit normals (n, 2) for a CSV (mm)."""
        return self.flank_xy_mm, self.flank_normal

    def arrays(self) -> dict[str, np.ndarray]:
        """Columns for a CSV of the right rack flank's exact envelope points (rack frame,
        mm, deg): position, unit normal out of the rack, the roll angle and the radius of
        the flexspline point each one generates."""
        xy, nrm = self.flank_xy_mm, self.flank_normal
        return {"x_mm": xy[:, 0], "y_mm": xy[:, 1], "normal_x": nrm[:, 0],
                "normal_y": nrm[:, 1], "roll_angle_deg": np.degrees(self.flank_phi_rad),
                "gear_radius_mm": self.flank_gear_radius_mm}

    def to_dict(self) -> dict:
        """The summary for JSON (mm, rad)."""
        return {
            "module_mm": self.module_mm, "pitch_mm": self.pitch_mm,
            "pitch_radius_mm": self.pitch_radius_mm, "tolerance_mm": self.tolerance_mm,
            "flank_fit_deviation_mm": self.fit_deviation_mm,
            "flank_fit_poles": len(self.flank.control),
            "tip_line_y_mm": self.tip_line_y_mm, "root_line_y_mm": self.root_line_y_mm,
            "addendum_mm": -self.tip_line_y_mm, "dedendum_mm": self.root_line_y_mm,
            "clearance_mm": self.clearance_mm,
            "tip_rounding_radius_mm": self.tip_rounding_radius_mm,
            "tip_rounding_rule": self.tip_rounding_rule,
            "form_radius_mm": self.form_radius_mm,
            "working_radii_mm": list(self.working_radii_mm),
            "undercut_depth_mm": self.undercut_depth_mm,
            "undercut_radius_mm": self.undercut_radius_mm,
            "working_band_touched": self.working_band_touched,
            "top_extension_mm": _length(self.top_extension),
            "bottom_extension_mm": _length(self.bottom_extension),
            "pointed_tip": self.pointed_tip,
            "singular_points": [{"kind": s.kind, "gear_radius_mm": s.gear_radius_mm,
                                 "rack_xy_mm": list(s.rack_xy_mm)}
                                for s in self.singularities],
        }


def _length(ln: Line | None) -> float:
    return 0.0 if ln is None else float(math.dist(ln.start, ln.end))


def _mirror_x(p: Primitive, pm: float) -> Primitive:
    """``p`` mirrored about x = pm / 2 (start maps to start)."""
    if isinstance(p, Line):
        return Line((pm - p.start[0], p.start[1]), (pm - p.end[0], p.end[1]))
    if isinstance(p, Arc):
        return Arc((pm - p.center[0], p.center[1]), p.radius, math.pi - p.theta0, -p.sweep)
    return BSpline(tuple((pm - x, y) for x, y in p.control), p.knots, p.degree)


# --------------------------------------------------------------------------- the rack

def _chain(gear: ShopGear, n_per: int):
    """Exact flank samples root -> tip: parameter s in [0, len) (item + u), points,
    tangents, normals (into the space). Joints once."""
    ss, ps, ts, ns = [], [], [], []
    k_n = len(gear.right_flank)
    for k in range(k_n):
        u = np.linspace(0.0, 1.0, n_per)
        if k < k_n - 1:
            u = u[:-1]
        p, t, n = _flank_at(gear, k, u)
        ss.append(k + u), ps.append(p), ts.append(t), ns.append(n)
    return np.concatenate(ss), np.vstack(ps), np.vstack(ts), np.vstack(ns)


def _at_s(gear: ShopGear, s: float):
    k = min(int(math.floor(s)), len(gear.right_flank) - 1)
    return _flank_at(gear, k, np.array([s - k]))


def _rack_at_s(gear: ShopGear, s: float):
    p, _, n = _at_s(gear, s)
    x, nr, phi, ok = gear_to_rack(p, n, gear.pitch_radius_mm)
    return x[0], nr[0], float(phi[0]), float(np.hypot(*p[0]))


def hob_rack(gear: ShopGear, *, tolerance_mm: float = 1e-4, clearance_mm: float | None = None,
             tip_rounding_mm: float | None = None, margin_mm: float | None = None,
             n_samples: int = 600) -> HobRack:
    """The basic rack that hobs ``gear`` (the undeformed flexspline).

    ``tolerance_mm``: the flank's B-spline fit; ``clearance_mm``: root line above the tip
    circle (default 0.25 m); ``tip_rounding_mm``: the tip rounding radius, or None for the
    rule: the largest radius whose generated fillet meets the flank (the form radius) at
    least ``margin_mm`` (default 0.02 m) below the working band, and 0 (a sharp corner) when
    even a sharp tip's form radius is not that low; ``n_samples``: exact envelope points per
    flank primitive."""
    if gear.internal:
        raise DesignError(f"shop.hob: gear {gear.name!r} is internal; a rack hobs external "
                          "gears only")
    if not tolerance_mm > 0:
        raise DesignError(f"hob_rack(tolerance_mm) = {tolerance_mm}: must be > 0")
    m, r_p = gear.module_mm, gear.pitch_radius_mm
    clearance = CLEARANCE_MODULES * m if clearance_mm is None else float(clearance_mm)
    if not clearance >= 0:
        raise DesignError(f"hob_rack(clearance_mm) = {clearance_mm}: must be >= 0")
    margin = MARGIN_MODULES * m if margin_mm is None else float(margin_mm)
    if tip_rounding_mm is not None and not tip_rounding_mm >= 0:
        raise DesignError(f"hob_rack(tip_rounding_mm) = {tip_rounding_mm}: must be >= 0")
    y_tip = gear.root_radius_mm - r_p
    y_root = gear.tip_radius_mm - r_p + clearance

    s, p, t, n = _chain(gear, n_samples)
    X, N_in, phi, ok = gear_to_rack(p, n, r_p)
    radius = np.hypot(*p.T)
    sing = _singularities(X, N_in, ok, radius, t, phi)
    if not ok.all():
        bad = radius[~ok]
        raise DesignError(f"shop.hob: the flank has no generating position at radii "
                          f"{bad.min():.4f}..{bad.max():.4f} mm (normal misses the pitch "
                          "circle)")

    def bottom(rho: float):
        """(flank parameter s of the tangent point or None, tangent point, inward normal,
        extension line or None) for a rounding of radius rho."""
        def g(sv):
            q, mi, _, _ = _rack_at_s(gear, sv)
            return q[1] + rho * mi[1] - rho - y_tip   # rounding centre above the tip line
        g0 = g(0.0)
        if g0 <= 0.0:
            # the envelope reaches the rounding: the first crossing from the root
            vals = X[:, 1] + rho * N_in[:, 1] - rho - y_tip
            j = int(np.argmax(vals > 0.0))
            if vals[j] <= 0.0:
                raise DesignError("shop.hob: the rack flank never rises above its tip line")
            sv = brentq(g, s[j - 1] if j > 0 else 0.0, s[j], xtol=1e-15, rtol=1e-15)
            q, mi, _, _ = _rack_at_s(gear, sv)
            return sv, q, mi, None
        # the envelope stops above: continue the flank along its tangent downwards
        q0, mi, _, _ = _rack_at_s(gear, 0.0)
        d = np.array([mi[1], -mi[0]])                    # tangent, pointing down
        if d[1] > 0:
            d = -d
        L = (y_tip + rho - q0[1] - rho * mi[1]) / d[1]
        q = q0 + L * d
        return 0.0, q, mi, Line(tuple(map(float, q0)), tuple(map(float, q)))

    def form_radius(rho: float) -> float:
        sv, q, mi, ext = bottom(rho)
        g, _, _, _ = rack_to_gear(q[None], -mi[None], r_p)
        return float(np.hypot(*g[0]))

    w_lo = gear.working_radii_mm[0]
    if tip_rounding_mm is not None:
        rho = float(tip_rounding_mm)
        rule = "given"
    else:
        rho_max = _rho_limit(X, N_in, y_tip, 0.5 * math.pi * m)
        target = w_lo - margin
        if form_radius(0.0) > target:
            rho = 0.0
            rule = (f"sharp tip: even a sharp corner's form radius {form_radius(0.0):.4f} mm "
                    f"is above the working band's low end {w_lo:.4f} mm - margin "
                    f"{margin:.4f} mm")
        elif form_radius(rho_max) <= target:
            rho = rho_max
            rule = "the largest rounding the rack tip holds"
        else:
            rho = brentq(lambda r: form_radius(r) - target, 0.0, rho_max, xtol=1e-9)
            rule = (f"largest radius with the form radius {margin:.4f} mm below the working "
                    "band")
    sv, q_t, m_t, ext_bottom = bottom(rho)
    if rho > 0:
        c = q_t + rho * m_t
        a0 = math.atan2(-m_t[1], -m_t[0])
        a1 = -0.5 * math.pi
        sweep = (a1 - a0 + math.pi) % (2 * math.pi) - math.pi
        rounding = Arc((float(c[0]), float(c[1])), rho, a0, sweep)
        corner = (float(c[0]), float(y_tip))
    else:
        rounding, corner = None, (float(q_t[0]), float(q_t[1]))
    pointed = corner[0] >= 0.5 * math.pi * m
    if pointed and rho > 0:
        raise DesignError(f"hob_rack(tip_rounding_mm) = {rho}: the rounding runs past the "
                          "rack tooth's centre")
    if pointed:
        # the two flanks meet above the tip line: a pointed rack tooth, its tip the point
        # of the flank on the tooth's centre line
        half = 0.5 * math.pi * m
        j = int(np.argmax(X[:, 0] < half))
        sv = brentq(lambda v: _rack_at_s(gear, v)[0][0] - half, s[j - 1], s[j],
                    xtol=1e-15, rtol=1e-15)
        q_t, m_t, _, _ = _rack_at_s(gear, sv)
        corner = (float(q_t[0]), float(q_t[1]))
        y_tip = corner[1]
        rule += "; the rack tooth is pointed (its flanks meet above the tip line)"

    # the flank used: from the tangent point up, exact points with their exact tangents
    keep = s > sv
    pts = np.vstack([q_t[None] if ext_bottom is None else X[:1], X[keep]])
    if ext_bottom is not None:
        pts = X
    nrm = np.vstack([m_t[None], N_in[keep]]) if ext_bottom is None else N_in
    pts, nrm = _dedupe(pts, nrm)
    tan = np.column_stack([-nrm[:, 1], nrm[:, 0]])
    fit = fit_bspline(pts, tolerance_mm, tangents=tan)
    spline = fit.spline
    top = np.asarray(spline.end)
    # continue along the top tangent up to the root line
    d_top = np.array([-N_in[-1, 1], N_in[-1, 0]])
    if d_top[1] < 0:
        d_top = -d_top
    if y_root > top[1] and d_top[1] > 1e-12:
        e = top + (y_root - top[1]) / d_top[1] * d_top
        if e[0] < 0:
            raise DesignError(f"hob_rack(clearance_mm) = {clearance}: the rack flanks cross "
                              "below the root line; use a smaller clearance")
        ext_top = Line((float(e[0]), float(e[1])), (float(top[0]), float(top[1])))
    else:
        ext_top = None

    rack = HobRack(
        module_mm=m, pitch_radius_mm=r_p, tolerance_mm=float(tolerance_mm),
        flank_xy_mm=X, flank_normal=-N_in, flank_phi_rad=phi, flank_gear_radius_mm=radius,
        flank=spline, fit_deviation_mm=max(fit.worst_deviation_mm, fit.worst_between_mm),
        top_extension=ext_top, bottom_extension=ext_bottom, rounding=rounding,
        corner_xy_mm=corner, tip_rounding_radius_mm=rho, tip_rounding_rule=rule,
        tip_line_y_mm=y_tip, root_line_y_mm=y_root, clearance_mm=clearance,
        form_radius_mm=float("nan"), working_radii_mm=tuple(gear.working_radii_mm),
        undercut_depth_mm=0.0, undercut_radius_mm=float("nan"), working_band_touched=False,
        singularities=sing, pointed_tip=pointed)
    # undercut: the tip's swept cut against the design flank
    fillet = _generated(gear, rack, 400, tip_only=True)
    flank_cut = _generated(gear, rack, 400, flank_only=True)
    paths = _corner_paths(gear, rack, 4000)
    fil = np.vstack([fillet] + list(paths))
    fil = _trim(fil, [flank_cut, fillet] + paths)
    dev = signed_deviation_mm(gear, fil) if len(fil) else np.zeros(0)
    r_fil = np.hypot(*fil.T) if len(fil) else np.zeros(0)
    # cuts into the design flank, within its radial range (below its root end there is
    # no flank to cut into)
    r_flank0 = float(np.hypot(*gear.right_flank[0].start))
    inside = (dev < -0.1 * tolerance_mm) & (r_fil >= r_flank0)
    depth = float(-dev[inside].min()) if inside.any() else 0.0
    r_uc = float(r_fil[inside][np.argmin(dev[inside])]) if inside.any() else float("nan")
    g_t, _, _, _ = rack_to_gear(q_t[None], -m_t[None], r_p)
    form = float(np.hypot(*g_t[0]))
    if inside.any():
        # undercut: the tip's cut meets the flank where the undercut ends
        form = max(form, float(r_fil[inside].max()))
    touched = bool(form > w_lo or (inside & (r_fil >= w_lo)).any())
    return dataclasses.replace(rack, undercut_depth_mm=depth, undercut_radius_mm=r_uc,
                    form_radius_mm=form, working_band_touched=touched)


def _dedupe(pts, nrm):
    d = np.r_[np.inf, np.hypot(*np.diff(pts, axis=0).T)]
    k = d > 1e-12
    return pts[k], nrm[k]


def _rho_limit(X, N_in, y_tip, half_tooth):
    """A rounding radius bound: the tangent point on the tip line stays on this side of the
    rack tooth's centre (the rounding's centre x at most half_tooth)."""
    # the flank crossing of the tip line, and its inward normal
    j = int(np.argmax(X[:, 1] > y_tip))
    q, m = X[max(j, 0)], N_in[max(j, 0)]
    # centre x ~ q_x + rho (m_x + (1 - m_y) * tan-ish); bound generously and shrink
    ang = math.atan2(m[0], m[1])                         # flank normal from vertical
    k = math.tan(0.5 * abs(ang))
    return max(0.9 * (half_tooth - q[0]) / max(k, 1e-6), 0.0)


def _singularities(X, N_in, ok, radius, t, phi) -> tuple[Singularity, ...]:
    """Cusps (the rack point's motion along the flank reverses) and points without a
    generating position, on the exact samples."""
    out: list[Singularity] = []
    nan = (float("nan"), float("nan"))
    if (~ok).any():
        idx = np.flatnonzero(~ok)
        for grp in np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1):
            out.append(Singularity("no generating position", float(radius[grp[0]]), nan))
    good = np.flatnonzero(ok)
    if good.size > 2:
        tr = _rot(t[good], phi[good])                    # the rack tangent, root -> tip
        dX = np.diff(X[good], axis=0)
        w = np.sum(dX * 0.5 * (tr[1:] + tr[:-1]), axis=1)
        sg = np.sign(w)
        for i in np.flatnonzero(sg[1:] * sg[:-1] < 0):
            j = good[i + 1]
            out.append(Singularity("cusp", float(radius[j]), (float(X[j, 0]), float(X[j, 1]))))
    return tuple(out)


# --------------------------------------------------------------------------- re-cut

def _params(n: int) -> np.ndarray:
    """n parameters in (0, 1), off the fit nodes' regular grid (golden-ratio shifted)."""
    return (np.arange(n) + 0.5 + 0.1180339887) / (n + 1.0)


def _generated(gear: ShopGear, rack: HobRack, n: int, *, tip_only: bool = False,
               flank_only: bool = False) -> np.ndarray:
    """Gear points (k, 2) cut by the rack's curves, ``n`` samples per curve at parameters
    off the fit nodes: the flank (B-spline and top extension; ``flank_only``) and the tip
    (bottom extension, rounding or a sharp corner's normals, tip line; ``tip_only``)."""
    r_p = rack.pitch_radius_mm
    u = _params(n)
    pts, nrm = [], []
    if not tip_only:
        for item in (rack.top_extension, rack.flank.reversed()):
            if item is None:
                continue
            q, nq = _curve_normals(item, u, 1.0)
            pts.append(q), nrm.append(nq)
    if not flank_only:
        if rack.bottom_extension is not None:
            q, nq = _curve_normals(rack.bottom_extension, u, 1.0)
            pts.append(q), nrm.append(nq)
        if rack.rounding is not None:
            q, nq = _curve_normals(rack.rounding, u, 1.0)
            pts.append(q), nrm.append(nq)
            q0 = rack.rounding.end
        else:
            # a sharp corner: the point with every normal between the flank's and the tip's
            last = rack.bottom_extension or rack.flank.reversed()
            _, n_end = _curve_normals(last, np.array([1.0]), 1.0)
            a0 = math.atan2(n_end[0, 1], n_end[0, 0])
            a1 = -0.5 * math.pi
            da = (a1 - a0 + math.pi) % (2 * math.pi) - math.pi
            a = a0 + da * u
            nq = np.column_stack([np.cos(a), np.sin(a)])
            q0 = rack.corner_xy_mm
            pts.append(np.tile(np.asarray(q0), (n, 1))), nrm.append(nq)
        if not rack.pointed_tip:
            tip = Line(tuple(map(float, q0)), (0.5 * rack.pitch_mm, rack.tip_line_y_mm))
            q, nq = _curve_normals(tip, u, 1.0)
            pts.append(q), nrm.append(nq)
    q, nq = np.vstack(pts), np.vstack(nrm)
    # (the curves run top -> bottom with the material on their left: these normals point
    # out of it; only the normal's line matters to the meshing condition)
    g, _, _, ok = rack_to_gear(q, nq, r_p)
    return g[ok]


def _deepest_angle(curve: np.ndarray, r: np.ndarray) -> np.ndarray:
    """For radii ``r`` (m,), the largest polar angle from +Y (towards the tooth's centre
    line: the deepest cut) where the polyline ``curve`` (k, 2) crosses that radius; -inf
    where it does not."""
    rc, ac = np.hypot(*curve.T), polar_from_axis_rad(curve, 0.5 * math.pi)
    r0, r1, a0, a1 = rc[:-1], rc[1:], ac[:-1], ac[1:]
    lo_all, hi_all = np.minimum(r0, r1), np.maximum(r0, r1)
    out = np.full(r.size, -np.inf)
    order = np.argsort(r)
    for i in range(0, r.size, 256):
        sel = order[i:i + 256]
        rr = r[sel]
        seg = (hi_all >= rr[0]) & (lo_all <= rr[-1]) & (hi_all > lo_all)
        if not seg.any():
            continue
        s0, s1, b0, b1 = r0[seg], r1[seg], a0[seg], a1[seg]
        lo, hi = lo_all[seg], hi_all[seg]
        hit = (rr[:, None] >= lo) & (rr[:, None] <= hi)
        w = (rr[:, None] - s0) / (s1 - s0)
        a = np.where(hit, b0 + w * (b1 - b0), -np.inf)
        out[sel] = a.max(axis=1)
    return out


def _trim(xy: np.ndarray, others: list[np.ndarray]) -> np.ndarray:
    """Points of ``xy`` that the ``others`` (cut boundaries, ordered polylines) have not
    cut away: at the same radius no other boundary lies closer to the tooth's centre line
    (a larger polar angle from +Y on the right flank's side)."""
    if not len(xy):
        return xy
    r, a = np.hypot(*xy.T), polar_from_axis_rad(xy, 0.5 * math.pi)
    keep = np.ones(len(xy), bool)
    for o in others:
        if len(o) >= 2:
            keep &= ~(_deepest_angle(o, r) > a + 1e-12)
    return xy[keep]


def _corner_paths(gear: ShopGear, rack: HobRack, n: int) -> list[np.ndarray]:
    """Trajectories (gear frame) of the rack's tip corners (the sharp corner, or the
    rounding's ends, and the start of a bottom extension) over +-1.5 rack pitches of roll,
    ``n`` roll positions, each kept where it passes the tooth's flank region: a list of
    ordered polylines (k, 2). They cut the undercut, which the envelope of the corner's
    normals alone misses."""
    r_p = rack.pitch_radius_mm
    pts = [rack.corner_xy_mm]
    if rack.rounding is not None:
        pts = [rack.rounding.start, rack.rounding.end]
    if rack.bottom_extension is not None:
        pts.append(rack.bottom_extension.start)
    span = 1.5 * rack.pitch_mm / r_p
    phi = np.linspace(-span, span, n)
    out = []
    a_lo = float(np.arctan2(*gear.right_flank[-1].end)) - 0.25 * gear.pitch_rad
    a_hi = float(np.arctan2(*gear.right_flank[0].start)) + 0.25 * gear.pitch_rad
    for q in pts:
        fixed = np.column_stack([q[0] - r_p * phi, np.full(n, q[1] + r_p)])
        path = _rot(fixed, -phi)
        r, a = np.hypot(*path.T), np.arctan2(path[:, 0], path[:, 1])
        near = (r <= gear.tip_radius_mm) & (a >= a_lo) & (a <= a_hi)
        if near.sum() >= 2:
            idx = np.flatnonzero(near)
            out.append(path[idx[0]:idx[-1] + 1])
    return out


def recut_flexspline(gear: ShopGear, rack: HobRack, n: int = 1500) -> Recut:
    """The flexspline's right flank as the rack's fitted curves (flank B-spline and its
    extensions, tip rounding, tip line) cut it, ``n`` samples per curve at parameters off
    the fit nodes; the parts of one curve's cut that another cuts deeper are dropped."""
    flank = _generated(gear, rack, n, flank_only=True)
    tip = _generated(gear, rack, n, tip_only=True)
    r_root = rack.pitch_radius_mm + rack.tip_line_y_mm
    tip_curve = tip[np.hypot(*tip.T) > r_root + 1e-9]
    paths = _corner_paths(gear, rack, 4 * n)
    fl = _trim(flank, [tip_curve] + paths)
    tp = _trim(tip_curve, [flank] + paths)
    pa = (_trim(np.vstack(paths), [flank, tip_curve] + paths) if paths
          else np.zeros((0, 2)))
    # the root circle (the tip line's cut) is not part of the flank
    xy = np.vstack([tp, fl, pa])
    # the flank's angular range: points beyond the design's root corner (towards the space
    # centre line) lie over the root land, not on the flank
    a_root = float(np.arctan2(*gear.right_flank[0].start))
    xy = xy[np.arctan2(xy[:, 0], xy[:, 1]) <= a_root]
    xy = xy[np.argsort(np.hypot(*xy.T))]
    return make_recut(gear, "hob rack", xy)

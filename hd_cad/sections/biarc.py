"""Fitting an ordered planar point sequence to a tolerance (pure numpy/scipy, no CAD kernel).

Two representations of one smooth curve given by dense points (lengths in mm):

* :func:`fit_biarcs`: a G1 chain of circular arcs and lines (biarcs), what wire-cutting and
  shaping controllers take directly as G02/G03 moves. Greedy: from the current start point
  and the tangent the chain arrives with, the longest run of points that one arc, or else
  one biarc ending on the point's tangent, holds within the tolerance is taken, and the chain
  goes on from its end with that end's tangent. G1 therefore holds by construction at every
  joint (up to rounding), except before a :class:`Line` that replaces a nearly straight arc
  (radius above ``line_radius_mm``), where the tangent turns by at most L / (2 R).
* :func:`fit_bspline`: one clamped cubic B-spline interpolating a subset of the points,
  refined (the worst point of every interval out of tolerance is added) until every point is
  within the tolerance. Interpolating dense, smooth data with every point checked leaves no
  room for overshoot.

Deviations are true point-to-curve distances (closed form for arcs and lines, Newton on the
foot-point equation for splines). With ``check_between`` the curve between the points is
checked too: the midpoints of a chord-length cubic interpolant of all the points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import make_interp_spline

from hd_cad.sections.primitives import Arc, BSpline, Line, Primitive

#: Arcs of larger radius (mm) become lines: their end points would carry rounding errors of
#: R * 1e-16 and more, and their sagitta is below L^2 / (8 R).
LINE_RADIUS_MM = 1.0e6


@dataclass(frozen=True)
class ArcFit:
    """A G1 chain of arcs and lines from the first point to the last.

    ``worst_deviation_mm``: the largest distance of an input point from the chain;
    ``worst_between_mm``: the same for the interpolant's midpoints between the points
    (0 when not checked); ``tolerance_mm`` the tolerance asked for.
    """

    items: tuple[Arc | Line, ...]
    worst_deviation_mm: float
    worst_between_mm: float
    tolerance_mm: float

    def counts(self) -> dict[str, int]:
        return {"Line": sum(isinstance(p, Line) for p in self.items),
                "Arc": sum(isinstance(p, Arc) for p in self.items)}


@dataclass(frozen=True)
class SplineFit:
    """A clamped cubic B-spline through ``n_interpolated`` of the points (the first and the
    last exactly), with the worst deviations as in :class:`ArcFit`."""

    spline: BSpline
    worst_deviation_mm: float
    worst_between_mm: float
    n_interpolated: int
    tolerance_mm: float


# --------------------------------------------------------------------------- primitives

def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def start_tangent(item: Primitive) -> np.ndarray:
    """Unit tangent at the start, in the direction of travel."""
    if isinstance(item, Line):
        return _unit(np.subtract(item.end, item.start))
    if isinstance(item, Arc):
        th = item.theta0
        return math.copysign(1.0, item.sweep) * np.array([-math.sin(th), math.cos(th)])
    c = item._curve()
    return _unit(c.derivative()(item.knots[0]))


def end_tangent(item: Primitive) -> np.ndarray:
    """Unit tangent at the end, in the direction of travel."""
    if isinstance(item, Line):
        return _unit(np.subtract(item.end, item.start))
    if isinstance(item, Arc):
        th = item.theta0 + item.sweep
        return math.copysign(1.0, item.sweep) * np.array([-math.sin(th), math.cos(th)])
    c = item._curve()
    return _unit(c.derivative()(item.knots[-1]))


def arc_from_tangent(p, t, q, line_radius_mm: float = LINE_RADIUS_MM) -> Arc | Line:
    """The arc that leaves ``p`` along the unit tangent ``t`` and ends at ``q`` (a Line when
    its radius would exceed ``line_radius_mm``)."""
    p, t, q = np.asarray(p, float), np.asarray(t, float), np.asarray(q, float)
    w = q - p
    cr, dt = float(_cross(t, w)), float(t @ w)
    sweep = 2.0 * math.atan2(cr, dt)
    chord = math.hypot(*w)
    if chord == 0.0:
        raise ValueError("arc_from_tangent: start and end coincide")
    # radius = chord / (2 |sin(sweep / 2)|)
    half = abs(math.sin(0.5 * sweep))
    if half * line_radius_mm * 2.0 <= chord:
        return Line(tuple(map(float, p)), tuple(map(float, q)))
    r = chord / (2.0 * half)
    n = np.array([-t[1], t[0]]) * math.copysign(1.0, cr)       # towards the centre
    c = p + r * n
    theta0 = math.atan2(p[1] - c[1], p[0] - c[0])
    return Arc((float(c[0]), float(c[1])), float(r), theta0, sweep)


def biarc(p0, t0, p1, t1,
          line_radius_mm: float = LINE_RADIUS_MM) -> tuple[Arc | Line, ...] | None:
    """Two arcs from ``p0`` (unit tangent ``t0``) to ``p1`` (unit tangent ``t1``) meeting with
    a common tangent; the equal-tangent-length biarc. None when it degenerates."""
    p0, t0, p1, t1 = (np.asarray(a, float) for a in (p0, t0, p1, t1))
    v = p1 - p0
    vv = float(v @ v)
    a = 2.0 * (1.0 - float(t0 @ t1))
    b = 2.0 * float(v @ (t0 + t1))
    disc = b * b + 4.0 * a * vv
    den = b + math.sqrt(max(disc, 0.0))
    if not den > 1e-300 or vv == 0.0:
        return None
    d = 2.0 * vv / den
    q0, q1 = p0 + d * t0, p1 - d * t1
    pm = 0.5 * (q0 + q1)
    if math.dist(pm, p0) == 0.0 or math.dist(pm, p1) == 0.0:
        return None
    first = arc_from_tangent(p0, t0, pm, line_radius_mm)
    tm = end_tangent(first)
    second = arc_from_tangent(np.asarray(first.end), tm, p1, line_radius_mm)
    return first, second


# --------------------------------------------------------------------------- distances

def _dist_line(pts: np.ndarray, ln: Line) -> np.ndarray:
    a, b = np.asarray(ln.start), np.asarray(ln.end)
    d = b - a
    t = np.clip(((pts - a) @ d) / max(float(d @ d), 1e-300), 0.0, 1.0)
    return np.hypot(*(a + t[:, None] * d - pts).T)


def _dist_arc(pts: np.ndarray, arc: Arc) -> np.ndarray:
    c = np.asarray(arc.center)
    rel = pts - c
    rad = np.hypot(*rel.T)
    ang = np.arctan2(rel[:, 1], rel[:, 0])
    # angle travelled from the start, in the direction of the sweep, in [0, 2 pi)
    sgn = math.copysign(1.0, arc.sweep)
    tau = np.mod(sgn * (ang - arc.theta0), 2.0 * math.pi)
    inside = tau <= abs(arc.sweep)
    d_ends = np.minimum(np.hypot(*(pts - np.asarray(arc.start)).T),
                        np.hypot(*(pts - np.asarray(arc.end)).T))
    return np.where(inside, np.abs(rad - arc.radius), d_ends)


def _dist_spline(pts: np.ndarray, sp: BSpline, n_per_span: int = 24,
                 newton: int = 8) -> np.ndarray:
    c = sp._curve()
    d1, d2 = c.derivative(1), c.derivative(2)
    k = np.unique(np.asarray(sp.knots))
    u = np.unique(np.concatenate([np.linspace(a, b, n_per_span + 1) for a, b in
                                  zip(k[:-1], k[1:])]))
    samp = c(u)
    out = np.empty(len(pts))
    for start in range(0, len(pts), 2000):
        blk = pts[start:start + 2000]
        dd = np.sum((blk[:, None, :] - samp[None]) ** 2, axis=-1)
        ui = u[np.argmin(dd, axis=1)]
        for _ in range(newton):
            e = c(ui) - blk
            g = np.sum(e * d1(ui), axis=1)
            h = np.sum(d1(ui) ** 2, axis=1) + np.sum(e * d2(ui), axis=1)
            step = np.where(h > 0, g / np.where(h > 0, h, 1.0), 0.0)
            ui = np.clip(ui - step, k[0], k[-1])
        out[start:start + 2000] = np.minimum(np.hypot(*(c(ui) - blk).T),
                                             np.sqrt(dd.min(axis=1)))
    return out


def distance_to(points, items) -> np.ndarray:
    """Distance (mm) of each point, shape (n, 2), to the nearest of the primitives."""
    pts = np.asarray(points, float).reshape(-1, 2)
    best = np.full(len(pts), np.inf)
    for it in items:
        if isinstance(it, Line):
            d = _dist_line(pts, it)
        elif isinstance(it, Arc):
            d = _dist_arc(pts, it)
        else:
            d = _dist_spline(pts, it)
        best = np.minimum(best, d)
    return best


# --------------------------------------------------------------------------- interpolant

def _chord_params(pts: np.ndarray) -> np.ndarray:
    s = np.r_[0.0, np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]
    return s / s[-1]


def _interpolant(pts: np.ndarray, u: np.ndarray):
    k = min(3, len(pts) - 1)
    return make_interp_spline(u, pts, k=k)


def unit_tangents(points) -> np.ndarray:
    """Unit tangents (n, 2) of the chord-length cubic interpolant of ordered points."""
    pts = np.asarray(points, float)
    u = _chord_params(pts)
    return _unit(_interpolant(pts, u).derivative()(u))


def _midpoints(pts: np.ndarray) -> np.ndarray:
    """The interpolant at the middle parameter of each interval, shape (n - 1, 2)."""
    u = _chord_params(pts)
    return _interpolant(pts, u)(0.5 * (u[:-1] + u[1:]))


def _prepare(points, tangents):
    pts = np.asarray(points, float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
        raise ValueError("points must have shape (n, 2) with n >= 2")
    if np.any(np.hypot(*np.diff(pts, axis=0).T) == 0.0):
        raise ValueError("consecutive points coincide")
    if tangents is None:
        if len(pts) > 2:
            tan = unit_tangents(pts)
        else:
            tan = np.repeat(_unit(pts[-1:] - pts[:1]), 2, axis=0)
    else:
        tan = _unit(np.asarray(tangents, float))
        # point them along the sequence
        ref = np.gradient(pts, axis=0)
        tan = tan * np.where(np.sum(tan * ref, axis=1) < 0, -1.0, 1.0)[:, None]
    return pts, tan


# --------------------------------------------------------------------------- biarcs

def _merge(items: list[Arc | Line]) -> list[Arc | Line]:
    """Join neighbours that are pieces of one circle (same centre, radius, direction) or of
    one line."""
    out: list[Arc | Line] = []
    for it in items:
        if out:
            prev = out[-1]
            if (isinstance(prev, Arc) and isinstance(it, Arc)
                    and prev.sweep * it.sweep > 0
                    and math.dist(prev.center, it.center) <= 1e-12 * max(1.0, prev.radius)
                    and abs(prev.radius - it.radius) <= 1e-12 * max(1.0, prev.radius)
                    and abs(prev.sweep + it.sweep) < 2.0 * math.pi):
                out[-1] = Arc(prev.center, prev.radius, prev.theta0, prev.sweep + it.sweep)
                continue
            if isinstance(prev, Line) and isinstance(it, Line):
                d0 = np.subtract(prev.end, prev.start)
                d1 = np.subtract(it.end, it.start)
                if abs(_cross(d0, d1)) <= 1e-15 * np.linalg.norm(d0) * np.linalg.norm(d1) \
                        and d0 @ d1 > 0:
                    out[-1] = Line(prev.start, it.end)
                    continue
        out.append(it)
    return out


def fit_biarcs(points, tangents=None, tolerance_mm: float = 1e-3, *,
               check_between: bool = True, target: float = 0.9,
               line_radius_mm: float = LINE_RADIUS_MM) -> ArcFit:
    """A G1 chain of arcs and lines within ``tolerance_mm`` of ordered ``points`` (n, 2).

    ``tangents`` (n, 2) are the curve's tangents at the points (any length, either sign; they
    are normalised and pointed along the sequence); estimated from a chord-length cubic
    interpolant when not given. The chain starts on the first tangent and ends at the last
    point on the last tangent. Each piece is accepted within ``target * tolerance_mm``
    (a margin for whoever measures the deviation another way).
    """
    if not tolerance_mm > 0:
        raise ValueError(f"tolerance_mm must be > 0, got {tolerance_mm}")
    pts, tan = _prepare(points, tangents)
    limit = target * tolerance_mm
    n = len(pts)
    mids = _midpoints(pts) if (check_between and n > 2) else None

    def candidate(start_pt, tau, i, j):
        """The best one- or two-primitive piece from start_pt (tangent tau) to point j, and
        its worst deviation from the points and midpoints in between."""
        inner = pts[i + 1:j]
        if mids is not None:
            inner = np.vstack([inner, mids[i:j]])
        one = arc_from_tangent(start_pt, tau, pts[j], line_radius_mm)
        options = []
        # the chain must end on the last tangent: a single arc only if it does
        if j < n - 1 or abs(float(_cross(end_tangent(one), tan[j]))) <= 1e-12:
            options.append((one,))
        two = biarc(start_pt, tau, pts[j], tan[j], line_radius_mm)
        if two is not None:
            options.append(two)
        if not options:
            options.append((one,))
        scored = [(items, float(distance_to(inner, items).max()) if len(inner) else 0.0)
                  for items in options]
        good = [c for c in scored if c[1] <= limit]
        if good:            # fewest primitives, then the smaller deviation
            return min(good, key=lambda c: (len(c[0]), c[1]))
        best = min(scored, key=lambda c: c[1])
        return best

    items: list[Arc | Line] = []
    start_pt, tau, i = pts[0], tan[0], 0
    while i < n - 1:
        ok_j, ok = i + 1, candidate(start_pt, tau, i, i + 1)
        step, hi = 1, None
        while True:                                           # exponential search
            j = min(i + 2 * step, n - 1)
            if j <= ok_j:
                break
            c = candidate(start_pt, tau, i, j)
            if c[1] <= limit:
                ok_j, ok = j, c
                if j == n - 1:
                    break
                step *= 2
            else:
                hi = j
                break
        if hi is not None:                                    # bisection in (ok_j, hi)
            lo = ok_j
            while hi - lo > 1:
                mid = (lo + hi) // 2
                c = candidate(start_pt, tau, i, mid)
                if c[1] <= limit:
                    lo, ok_j, ok = mid, mid, c
                else:
                    hi = mid
        piece = ok[0]
        items.extend(piece)
        start_pt = np.asarray(piece[-1].end)
        tau = end_tangent(piece[-1])
        i = ok_j
    items = _merge(items)
    worst = float(distance_to(pts, items).max())
    between = float(distance_to(mids, items).max()) if mids is not None else 0.0
    return ArcFit(tuple(items), worst, between, float(tolerance_mm))


# --------------------------------------------------------------------------- B-spline

def fit_bspline(points, tolerance_mm: float = 1e-3, tangents=None, *,
                check_between: bool = True, target: float = 0.5,
                max_iter: int = 60) -> SplineFit:
    """One clamped cubic B-spline within ``tolerance_mm`` of ordered ``points`` (n >= 4).

    Chord-length parameters of all the points; the spline interpolates a subset of them at
    their own parameters, refined until every point (and, with ``check_between``, every
    interpolant midpoint) is within ``target * tolerance_mm``, or within the tolerance after
    ``max_iter`` rounds. With ``tangents`` the end derivatives follow the first and last
    tangent (so a chain of such splines can join with G1); otherwise not-a-knot ends.
    """
    if not tolerance_mm > 0:
        raise ValueError(f"tolerance_mm must be > 0, got {tolerance_mm}")
    pts = np.asarray(points, float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 4:
        raise ValueError("points must have shape (n, 2) with n >= 4")
    if np.any(np.hypot(*np.diff(pts, axis=0).T) == 0.0):
        raise ValueError("consecutive points coincide")
    seg = np.hypot(*np.diff(pts, axis=0).T)
    length = float(seg.sum())
    u = np.r_[0.0, np.cumsum(seg)] / length
    mids = _midpoints(pts) if check_between else np.zeros((0, 2))
    bc = None
    if tangents is not None:
        tan = _unit(np.asarray(tangents, float))
        ref = np.gradient(pts, axis=0)
        tan = tan * np.where(np.sum(tan * ref, axis=1) < 0, -1.0, 1.0)[:, None]
        bc = ([(1, tan[0] * length)], [(1, tan[-1] * length)])
    n = len(pts)
    idx = np.unique(np.round(np.linspace(0, n - 1, min(n, 6))).astype(int))
    limit = target * tolerance_mm
    for it in range(max_iter):
        if bc is None and len(idx) < 4:
            idx = np.unique(np.round(np.linspace(0, n - 1, 4)).astype(int))
        sp = make_interp_spline(u[idx], pts[idx], k=3, bc_type=bc)
        ctrl = np.array(sp.c, dtype=float)
        ctrl[0], ctrl[-1] = pts[0], pts[-1]                   # exact end points
        prim = BSpline(tuple(map(tuple, ctrl)), tuple(map(float, sp.t)), 3)
        d = _dist_spline(pts, prim)
        dm = _dist_spline(mids, prim) if len(mids) else np.zeros(0)
        worst, between = float(d.max()), float(dm.max()) if len(dm) else 0.0
        if max(worst, between) <= limit or (it == max_iter - 1):
            break
        # worst offending point (data or midpoint) in every interval of the subset
        add = []
        for a, b in zip(idx[:-1], idx[1:]):
            if b - a < 2:
                continue
            e = d[a + 1:b]
            em = dm[a:b] if len(dm) else np.zeros(0)
            if max(e.max(initial=0.0), em.max(initial=0.0)) > limit:
                if e.size and (not em.size or e.max() >= em.max()):
                    add.append(a + 1 + int(np.argmax(e)))
                else:
                    k = a + int(np.argmax(em))              # midpoint between k and k+1
                    add.append(k if k > a else k + 1)
        if not add:
            break
        idx = np.unique(np.r_[idx, add])
    if max(worst, between) > tolerance_mm:
        raise ValueError(f"fit_bspline: worst deviation {max(worst, between):.3g} mm exceeds "
                         f"the tolerance {tolerance_mm:.3g} mm")
    return SplineFit(prim, worst, between, len(idx), float(tolerance_mm))


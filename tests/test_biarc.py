"""Biarc and B-spline fitting against independently computed deviations.

The deviations here do not use hd_cad.sections.biarc's own distance code: every primitive is turned
into a parametric function from its stored data, sampled densely, and the nearest sample is
refined by a bounded scalar minimisation of the distance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.interpolate import BSpline as ScipyBSpline

from hd_cad.sections.biarc import fit_biarcs, fit_bspline
from hd_cad.sections.primitives import Arc, BSpline, Line

TOL = 1e-3


# --------------------------------------------------------------------------- independent tools

def param_fn(p):
    """The primitive as a function of t in [0, 1] (from its stored data only)."""
    if isinstance(p, Line):
        a, b = np.asarray(p.start), np.asarray(p.end)
        return lambda t: a + np.multiply.outer(np.asarray(t, float), b - a)
    if isinstance(p, Arc):
        def f(t):
            th = p.theta0 + p.sweep * np.asarray(t, float)
            return np.stack([p.center[0] + p.radius * np.cos(th),
                             p.center[1] + p.radius * np.sin(th)], axis=-1)
        return f
    k = np.asarray(p.knots)
    c = ScipyBSpline(k, np.asarray(p.control), p.degree)
    return lambda t: c(k[0] + (k[-1] - k[0]) * np.asarray(t, float))


def tangent_fn(p, t, h=1e-7):
    f = param_fn(p)
    lo, hi = max(t - h, 0.0), min(t + h, 1.0)
    d = f(hi) - f(lo)
    return d / np.linalg.norm(d)


def exact_tangent(p, at_end: bool):
    """Unit tangent from the primitive's data (analytic for lines and arcs)."""
    if isinstance(p, Line):
        d = np.subtract(p.end, p.start)
        return d / np.linalg.norm(d)
    if isinstance(p, Arc):
        th = p.theta0 + (p.sweep if at_end else 0.0)
        return math.copysign(1.0, p.sweep) * np.array([-math.sin(th), math.cos(th)])
    ctrl = np.asarray(p.control)
    d = ctrl[-1] - ctrl[-2] if at_end else ctrl[1] - ctrl[0]
    return d / np.linalg.norm(d)


def distances(points, items, n_samples=1000, iters=60):
    """Distance of each point to the chain (primitives, or functions of t in [0, 1]): dense
    sampling, then a golden-section search of the squared distance in the bracket around the
    nearest sample (all points at once)."""
    points = np.asarray(points, float)
    best = np.full(len(points), np.inf)
    g = (math.sqrt(5.0) - 1.0) / 2.0
    t = np.linspace(0.0, 1.0, n_samples)
    for p in items:
        f = p if callable(p) else param_fn(p)
        samp = f(t)
        j = np.empty(len(points), dtype=int)
        for k in range(0, len(points), 500):
            blk = points[k:k + 500]
            j[k:k + 500] = np.argmin(((blk[:, None, :] - samp[None]) ** 2).sum(-1), axis=1)
        d_near = np.hypot(*(samp[j] - points).T)
        lo, hi = t[np.maximum(j - 1, 0)], t[np.minimum(j + 1, n_samples - 1)]
        def dist2(u, f=f):
            return ((f(u) - points) ** 2).sum(-1)
        a, b = hi - g * (hi - lo), lo + g * (hi - lo)
        fa, fb = dist2(a), dist2(b)
        for _ in range(iters):
            left = fa < fb
            hi = np.where(left, b, hi)
            lo = np.where(left, lo, a)
            na = hi - g * (hi - lo)
            nb = lo + g * (hi - lo)
            a, b = na, nb
            fa, fb = dist2(a), dist2(b)
        d = np.sqrt(np.minimum(dist2(0.5 * (lo + hi)), d_near ** 2))
        best = np.minimum(best, d)
    return best


def check_chain(items, first, last):
    """Closed chain from first to last point with G1 joints (unit tangents to 1e-9)."""
    assert math.dist(items[0].start, first) < 1e-12
    assert math.dist(items[-1].end, last) < 1e-12
    for a, b in zip(items, items[1:]):
        assert math.dist(a.end, b.start) < 1e-12
        ta, tb = exact_tangent(a, True), exact_tangent(b, False)
        assert abs(ta[0] * tb[1] - ta[1] * tb[0]) < 1e-9
        assert ta @ tb > 0


# --------------------------------------------------------------------------- curves

def _circle_t(t):
    th = 0.2 + 2.3 * t
    return np.stack([3.0 + 2.0 * np.cos(th), 1.0 + 2.0 * np.sin(th)], -1), \
        np.stack([-np.sin(th), np.cos(th)], -1)


def _sine_t(t):
    x = 2 * math.pi * t
    return np.stack([x, np.sin(x)], -1), np.stack([np.ones_like(x), np.cos(x)], -1)


def _ellipse_t(t):
    th = math.pi * t
    return np.stack([3.0 * np.cos(th), np.sin(th)], -1), \
        np.stack([-3.0 * np.sin(th), np.cos(th)], -1)


#: name -> (exact curve of t in [0, 1] returning (points, tangents), default sample count)
CURVES = {"circle": (_circle_t, 200), "sine": (_sine_t, 400), "ellipse": (_ellipse_t, 300)}


def sample(name, n=None):
    """Points and tangents at n evenly spaced parameters."""
    fn, n0 = CURVES[name]
    return fn(np.linspace(0.0, 1.0, n or n0))


def exact_curve(name):
    """The exact curve as a function of t in [0, 1] (points only)."""
    fn = CURVES[name][0]
    return lambda t: fn(np.asarray(t, float))[0]


# --------------------------------------------------------------------------- biarcs

@pytest.mark.parametrize("given_tangents", [True, False])
def test_circle_is_one_arc(given_tangents):
    pts, tan = sample("circle")
    fit = fit_biarcs(pts, tan if given_tangents else None, TOL)
    assert fit.counts() == {"Line": 0, "Arc": 1}
    arc = fit.items[0]
    tol = 1e-9 if given_tangents else 1e-5
    assert arc.radius == pytest.approx(2.0, abs=tol)
    assert math.dist(arc.center, (3.0, 1.0)) < tol
    assert arc.sweep == pytest.approx(2.3, abs=tol)
    check_chain(fit.items, pts[0], pts[-1])


@pytest.mark.parametrize("curve", ["sine", "ellipse"])
@pytest.mark.parametrize("given_tangents", [True, False])
def test_biarcs_meet_tolerance_with_g1(curve, given_tangents):
    pts, tan = sample(curve)
    fit = fit_biarcs(pts, tan if given_tangents else None, TOL)
    assert fit.counts()["Arc"] >= 4
    check_chain(fit.items, pts[0], pts[-1])
    d = distances(pts, fit.items)
    assert d.max() <= TOL
    assert fit.worst_deviation_mm == pytest.approx(d.max(), abs=1e-9)
    # the true curve between the points too (5x denser than the input)
    dense, _ = sample(curve, 5 * len(pts))
    assert distances(dense, fit.items).max() <= TOL
    # a tighter tolerance takes more arcs
    finer = fit_biarcs(pts, tan if given_tangents else None, TOL / 10)
    assert len(finer.items) > len(fit.items)
    assert distances(pts, finer.items).max() <= TOL / 10


def test_straight_points_give_a_line():
    t = np.linspace(0.0, 1.0, 50)
    pts = np.column_stack([2 * t, 0.5 + t])
    fit = fit_biarcs(pts, None, TOL)
    assert fit.counts() == {"Line": 1, "Arc": 0}
    assert fit.worst_deviation_mm < 1e-12


def test_line_then_arc():
    """A line tangent to a quarter circle: a G1 chain within the tolerance; on the exact
    straight run alone, a line."""
    x = np.linspace(-1.0, 0.0, 40)[:-1]
    th = np.linspace(-math.pi / 2, 0.0, 60)
    pts = np.vstack([np.column_stack([x, np.full_like(x, -1.0)]),
                     np.column_stack([np.cos(th), np.sin(th)])])
    tan = np.vstack([np.tile([1.0, 0.0], (len(x), 1)),
                     np.column_stack([-np.sin(th), np.cos(th)])])
    fit = fit_biarcs(pts, tan, TOL)
    check_chain(fit.items, pts[0], pts[-1])
    assert distances(pts, fit.items).max() <= TOL
    straight = fit_biarcs(pts[:len(x)], tan[:len(x)], TOL)
    assert straight.counts() == {"Line": 1, "Arc": 0}


# --------------------------------------------------------------------------- B-splines

@pytest.mark.parametrize("curve", ["sine", "ellipse", "circle"])
def test_bspline_meets_tolerance(curve):
    pts, _ = sample(curve)
    fit = fit_bspline(pts, TOL)
    sp = fit.spline
    assert isinstance(sp, BSpline) and sp.degree == 3
    k = np.asarray(sp.knots)
    assert len(k) == len(sp.control) + 4
    assert np.all(k[:4] == k[0]) and np.all(k[-4:] == k[-1])          # clamped
    assert np.all(np.diff(k) >= 0)
    assert math.dist(sp.start, pts[0]) == 0.0 and math.dist(sp.end, pts[-1]) == 0.0
    d = distances(pts, (sp,))
    assert d.max() <= TOL
    assert fit.worst_deviation_mm == pytest.approx(d.max(), abs=1e-9)
    # no overshoot: the spline, sampled densely, stays within the tolerance of the true curve
    samples = param_fn(sp)(np.linspace(0.0, 1.0, 3000))
    assert distances(samples, (exact_curve(curve),)).max() <= TOL
    assert fit.n_interpolated < len(pts)


def test_bspline_end_tangents_follow_the_given_ones():
    pts, tan = sample("ellipse")
    fit = fit_bspline(pts, TOL, tangents=tan)
    t0 = exact_tangent(fit.spline, False)
    t1 = exact_tangent(fit.spline, True)
    u0 = tan[0] / np.linalg.norm(tan[0])
    u1 = tan[-1] / np.linalg.norm(tan[-1])
    assert abs(t0[0] * u0[1] - t0[1] * u0[0]) < 1e-12 and t0 @ u0 > 0
    assert abs(t1[0] * u1[1] - t1[1] * u1[0]) < 1e-12 and t1 @ u1 > 0
    assert distances(pts, (fit.spline,)).max() <= TOL


def test_bad_input():
    pts, _ = sample("sine")
    with pytest.raises(ValueError):
        fit_biarcs(pts, None, 0.0)
    with pytest.raises(ValueError):
        fit_bspline(pts[:3], TOL)
    with pytest.raises(ValueError):
        fit_biarcs(np.vstack([pts[:5], pts[4:]]), None, TOL)     # repeated point

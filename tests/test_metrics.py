"""The paper's T and the polynomial-free metrics (docs/model.md section 5) on synthetic branches
whose answers are known in closed form or by an independent computation (shapely for
point-to-polyline distances, numpy.polyfit for a fit that is not exact).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely

from hd_cad.errors import ConjugateError, HdCadError
from hd_cad.model.metrics import common_domain, dual_conjugate_metrics, paper_T, polyline_distance

# Branch grids chosen so that the domain ends are exact binary values: x = k / 50.
X_A = np.arange(0, 101) / 50.0            # [0, 2]
X_B = np.arange(50, 151) / 50.0           # [1, 3]

#: A degree-4 least-squares fit of data that is exactly a polynomial of degree <= 4 is
#: exact up to round-off (~1e-14 mm for values of order 1 here); 1e-9 relative leaves room.
RTOL_FIT = 1e-9


def sum_sq_linear(a: float, b: float, lo: float, hi: float, n: int) -> float:
    """sum_{i<n} (a + b x_i)^2, x_i = lo + i h, h = (hi - lo) / (n - 1), in closed form."""
    h = (hi - lo) / (n - 1)
    c = a + b * lo                        # a + b x_i = c + b h i
    s1 = n * (n - 1) / 2.0                # sum i
    s2 = (n - 1) * n * (2 * n - 1) / 6.0  # sum i^2
    return n * c * c + 2.0 * c * b * h * s1 + b * b * h * h * s2


# ----------------------------------------------------------------------------- paper_T

@pytest.mark.parametrize("c", [1e-3, 0.37, -0.05])
def test_constant_offset_gives_c_sqrt_n(c):
    r = paper_T(X_A, X_A**2, X_B, X_B**2 + c)
    assert (r.x_lo_mm, r.x_hi_mm) == (1.0, 2.0)          # the intersection of [0,2] and [1,3]
    assert r.degree == 4 and r.n_points == 50
    np.testing.assert_allclose(r.T, abs(c) * math.sqrt(50), rtol=RTOL_FIT)
    np.testing.assert_allclose(r.T_ave, abs(c), rtol=RTOL_FIT)
    # k/50 for k = 50..100 of branch 1 and k = 50..100 of branch 2 lie in [1, 2].
    assert (r.n_fit_1, r.n_fit_2) == (51, 51)


def test_common_domain_is_intersection():
    assert common_domain(X_A, X_B) == (1.0, 2.0)
    assert common_domain(X_B, X_A) == (1.0, 2.0)
    assert common_domain(np.array([0.0, 5.0]), np.array([1.0, 2.0])) == (1.0, 2.0)
    lo, hi = common_domain(np.array([0.0, 1.0]), np.array([2.0, 3.0]))
    assert lo > hi


@pytest.mark.parametrize("a, b", [(0.01, 0.0), (0.0, 0.02), (-0.3, 0.25), (0.004, -0.01)])
def test_linear_difference_matches_closed_form_l2_norm(a, b):
    # y1 - y2 = a + b x: the fits are exact, F(x_i) = a + b x_i on [1, 2].
    r = paper_T(X_A, X_A**2 + a + b * X_A, X_B, X_B**2, n_points=37)
    expected = math.sqrt(sum_sq_linear(a, b, 1.0, 2.0, 37))
    np.testing.assert_allclose(r.T, expected, rtol=RTOL_FIT)
    xi = np.linspace(1.0, 2.0, 37)
    np.testing.assert_allclose(r.T_ave, np.mean(np.abs(a + b * xi)), rtol=RTOL_FIT)


def test_quartic_difference_is_exact():
    q = lambda x: 0.02 * (x - 1.2) * (x - 1.5) * (x - 1.9) * (x + 0.3)  # noqa: E731
    r = paper_T(X_A, 3.0 + q(X_A), X_B, np.full_like(X_B, 3.0), degree=4, n_points=64)
    xi = np.linspace(1.0, 2.0, 64)
    np.testing.assert_allclose(r.T, np.linalg.norm(q(xi)), rtol=RTOL_FIT)
    np.testing.assert_allclose(r.T_ave, np.mean(np.abs(q(xi))), rtol=RTOL_FIT)


def test_degree_option_against_numpy_polyfit():
    # x^5 is not representable with degree 2: compare with an independent least-squares fit.
    x1, x2 = np.linspace(0.0, 1.0, 80), np.linspace(0.2, 1.4, 90)
    y1, y2 = x1**5, 0.5 * np.sin(3.0 * x2)
    r = paper_T(x1, y1, x2, y2, degree=2, n_points=25)
    lo, hi = 0.2, 1.0
    m1, m2 = (x1 >= lo) & (x1 <= hi), (x2 >= lo) & (x2 <= hi)
    xi = np.linspace(lo, hi, 25)
    F = np.polyval(np.polyfit(x1[m1], y1[m1], 2), xi) - np.polyval(np.polyfit(x2[m2], y2[m2], 2), xi)
    # Both are well-conditioned least-squares solutions (~1e-15 apart); 1e-9 relative.
    np.testing.assert_allclose(r.T, np.linalg.norm(F), rtol=RTOL_FIT)
    np.testing.assert_allclose(r.T_ave, np.mean(np.abs(F)), rtol=RTOL_FIT)
    assert (r.degree, r.n_fit_1, r.n_fit_2) == (2, int(m1.sum()), int(m2.sum()))


def test_points_outside_the_common_domain_are_ignored():
    c = 0.013
    base = paper_T(X_A, X_A**2, X_B, X_B**2 + c)
    rng = np.random.default_rng(5)
    # Wild points inside each branch's own range but outside the common domain [1, 2]:
    # branch 1 in [0, 1), branch 2 in (2, 3]. They leave the domain unchanged.
    w1 = rng.uniform(0.0, 0.999, 40)
    w2 = rng.uniform(2.001, 3.0, 40)
    x1, y1 = np.r_[X_A, w1], np.r_[X_A**2, rng.uniform(-1e3, 1e3, 40)]
    x2, y2 = np.r_[X_B, w2], np.r_[X_B**2 + c, rng.uniform(-1e3, 1e3, 40)]
    p1, p2 = rng.permutation(x1.size), rng.permutation(x2.size)     # order must not matter
    wild = paper_T(x1[p1], y1[p1], x2[p2], y2[p2])
    assert (wild.x_lo_mm, wild.x_hi_mm) == (1.0, 2.0)
    assert (wild.n_fit_1, wild.n_fit_2) == (base.n_fit_1, base.n_fit_2)
    # Same least-squares problem with the rows permuted: equal to round-off.
    np.testing.assert_allclose(wild.T, base.T, rtol=1e-12)
    np.testing.assert_allclose(wild.T_ave, base.T_ave, rtol=1e-12)
    np.testing.assert_allclose(wild.T, c * math.sqrt(50), rtol=RTOL_FIT)


@pytest.mark.parametrize("n", [2, 10, 200, 1000])
def test_T_grows_like_sqrt_n_for_constant_offset(n):
    ref = paper_T(X_A, X_A**2, X_B, X_B**2 + 0.02, n_points=50)
    r = paper_T(X_A, X_A**2, X_B, X_B**2 + 0.02, n_points=n)
    np.testing.assert_allclose(r.T / ref.T, math.sqrt(n / 50), rtol=RTOL_FIT)
    np.testing.assert_allclose(r.T_ave, ref.T_ave, rtol=RTOL_FIT)   # the mean does not grow
    assert r.n_points == n


def test_disjoint_domains_raise_conjugate_error():
    x1, x2 = np.linspace(0.0, 1.0, 20), np.linspace(1.5, 2.5, 20)
    with pytest.raises(ConjugateError, match="share no x2 domain"):
        paper_T(x1, x1, x2, x2)
    assert issubclass(ConjugateError, HdCadError)


def test_touching_domains_raise_conjugate_error():
    x1, x2 = np.linspace(0.0, 1.0, 20), np.linspace(1.0, 2.0, 20)   # meet at one point only
    with pytest.raises(ConjugateError):
        paper_T(x1, x1, x2, x2)


def test_too_few_points_in_the_domain_raise_conjugate_error():
    # Branch 2 has 4 points in [1, 2] (1.0, 1.25, 1.5, 1.75) and the rest beyond 2.
    x2 = np.r_[1.0, 1.25, 1.5, 1.75, np.linspace(2.1, 3.0, 30)]
    with pytest.raises(ConjugateError, match="fewer than degree \\+ 1 = 5"):
        paper_T(X_A, X_A**2, x2, x2**2, degree=4)
    # degree 3 needs 4 points: fine, and exact for the identical parabolas.
    r = paper_T(X_A, X_A**2, x2, x2**2, degree=3)
    assert r.n_fit_2 == 4 and r.T < 1e-12
    # One more point makes degree 4 possible.
    x2b = np.r_[x2, 1.875]
    assert paper_T(X_A, X_A**2, x2b, x2b**2, degree=4).n_fit_2 == 5


def test_empty_branch_raises_conjugate_error():
    with pytest.raises(ConjugateError):
        paper_T(np.array([]), np.array([]), X_B, X_B**2)


# ----------------------------------------------------------------------- polyline_distance

def _shapely_distance(px, py, cx, cy):
    line = shapely.LineString(np.c_[cx, cy])
    return np.array([line.distance(shapely.Point(a, b)) for a, b in zip(px, py)])


def test_polyline_distance_matches_shapely():
    rng = np.random.default_rng(11)
    cx = np.cumsum(rng.uniform(0.01, 0.2, 25))
    cy = np.cumsum(rng.normal(0.0, 0.1, 25))
    px, py = rng.uniform(cx.min() - 0.5, cx.max() + 0.5, 300), rng.uniform(-1.5, 1.5, 300)
    # Exact geometry on coordinates of order 1: agreement to round-off.
    np.testing.assert_allclose(polyline_distance(px, py, cx, cy),
                               _shapely_distance(px, py, cx, cy), rtol=0, atol=1e-12)


def test_polyline_distance_with_a_repeated_vertex_and_points_on_the_line():
    cx, cy = np.array([0.0, 1.0, 1.0, 2.0]), np.array([0.0, 0.0, 0.0, 1.0])   # zero-length segment
    px, py = np.array([0.5, 1.0, 1.5, 3.0, -1.0, 1.0]), np.array([0.0, 0.0, 0.5, 1.0, 0.0, 2.0])
    d = polyline_distance(px, py, cx, cy)
    np.testing.assert_allclose(d[:3], 0.0, atol=1e-15)         # on the polyline
    np.testing.assert_allclose(d[3:5], 1.0, atol=1e-15)        # beyond each end point
    # (1, 2): 2 from the first segment, sqrt(2) from the vertex (2, 1) of the last one.
    np.testing.assert_allclose(d[5], math.sqrt(2.0), rtol=1e-15)


# ------------------------------------------------------------------ dual_conjugate_metrics

def _branch(x, y, phi, real):
    return dict(x=np.asarray(x, float), y=np.asarray(y, float), phi=np.asarray(phi, float),
                real=np.asarray(real, bool))


C_SLOPE = 0.01          # profile 5 = C (x - X0) crosses profile 2 = 0 at X0
X0 = 1.2
X2 = np.arange(0, 201) / 100.0       # [0, 2]
X5 = np.arange(50, 251) / 100.0      # [0.5, 2.5]; common domain [0.5, 2]


@pytest.fixture(scope="module")
def crossing():
    real2 = (X2 >= 0.3) & (X2 <= 0.79)                       # 50 real points, none on 5
    b2 = _branch(X2, np.zeros_like(X2), 0.1 * X2, real2)
    b5 = _branch(X5, C_SLOPE * (X5 - X0), 0.5 - 0.2 * X5, np.zeros_like(X5, bool))
    return b2, b5, dual_conjugate_metrics(b2, b5, degree=4, n_points=50,
                                          gap_tolerance_mm=1e-3, n_dense=400)


def test_crossing_T_and_direct_deviation(crossing):
    b2, b5, m = crossing
    assert (m.common_domain_lo_mm, m.common_domain_hi_mm) == (0.5, 2.0)
    assert m.common_domain_length_mm == 1.5
    # F = 0 - C (x - X0): the linear closed form; the fits are exact.
    ss = sum_sq_linear(C_SLOPE * X0, -C_SLOPE, 0.5, 2.0, 50)
    np.testing.assert_allclose(m.T, math.sqrt(ss), rtol=RTOL_FIT)
    # Linear interpolation of straight lines is exact: direct == F.
    np.testing.assert_allclose(m.direct_rms_mm, math.sqrt(ss / 50), rtol=1e-12)
    np.testing.assert_allclose(m.direct_max_mm, C_SLOPE * (2.0 - X0), rtol=1e-12)  # at x = 2
    t = paper_T(b2["x"], b2["y"], b5["x"], b5["y"])
    assert (m.T, m.T_ave) == (t.T, t.T_ave)


def test_crossing_normal_gap(crossing):
    _, _, m = crossing
    # Points of profile 5 in [0.5, 2] are |C (x - X0)| above the line y = 0 (vertical foot
    # inside profile 2); the largest is at x = 2. Points of profile 2 are at most
    # 0.8 C / sqrt(1 + C^2) from profile 5, which is smaller.
    np.testing.assert_allclose(m.normal_gap_max_mm, C_SLOPE * (2.0 - X0), rtol=1e-12)


def test_crossing_dual_interval(crossing):
    _, _, m = crossing
    # |C (x - X0)| <= 1e-3  <=>  x in [1.1, 1.3]; the bounds are the dense-grid points
    # (400 over [0.5, 2]) just inside it (none lies within 1e-9 of 1.1 or 1.3).
    h = 1.5 / 399
    xa = 0.5 + math.ceil((1.1 - 0.5) / h) * h
    xb = 0.5 + math.floor((1.3 - 0.5) / h) * h
    assert m.gap_tolerance_mm == 1e-3
    np.testing.assert_allclose([m.dual_interval_x_lo_mm, m.dual_interval_x_hi_mm], [xa, xb],
                               rtol=0, atol=1e-12)
    assert 1.1 <= m.dual_interval_x_lo_mm < 1.1 + h and 1.3 - h < m.dual_interval_x_hi_mm <= 1.3
    # Length along profile 5, a straight line of slope C.
    np.testing.assert_allclose(m.dual_interval_length_mm, (xb - xa) * math.hypot(1.0, C_SLOPE),
                               rtol=1e-12)
    # phi2 = 0.1 x rises, phi5 = 0.5 - 0.2 x falls: both reported as (min, max) in degrees.
    np.testing.assert_allclose(m.dual_phi2_deg, np.degrees([0.1 * xa, 0.1 * xb]), rtol=1e-12)
    np.testing.assert_allclose(m.dual_phi5_deg, np.degrees([0.5 - 0.2 * xb, 0.5 - 0.2 * xa]),
                               rtol=1e-12)
    assert m.real_fraction_2 == 50 / 201 and m.real_fraction_5 == 0.0


def test_dual_interval_from_both_real_contact():
    # Branches 0.05 apart everywhere (never within the gap tolerance), both real on
    # [1.2, 1.6] only: real2 on [1.0, 1.6], real5 on [1.2, 1.9] (0.01 sample spacing, so
    # the interpolated flag crosses 0.5 halfway between samples: (1.195, 1.605)).
    b2 = _branch(X2, np.zeros_like(X2), X2, (X2 >= 1.0 - 1e-9) & (X2 <= 1.6 + 1e-9))
    b5 = _branch(X5, np.full_like(X5, 0.05), X5, (X5 >= 1.2 - 1e-9) & (X5 <= 1.9 + 1e-9))
    m = dual_conjugate_metrics(b2, b5)
    h = 1.5 / 399
    assert 1.195 < m.dual_interval_x_lo_mm <= 1.195 + h
    assert 1.605 - h <= m.dual_interval_x_hi_mm < 1.605
    np.testing.assert_allclose(m.dual_interval_length_mm,
                               m.dual_interval_x_hi_mm - m.dual_interval_x_lo_mm, rtol=1e-12)
    np.testing.assert_allclose(m.T, 0.05 * math.sqrt(50), rtol=RTOL_FIT)
    np.testing.assert_allclose([m.direct_rms_mm, m.direct_max_mm, m.normal_gap_max_mm], 0.05,
                               rtol=1e-12)


def test_no_dual_interval():
    b2 = _branch(X2, np.zeros_like(X2), X2, np.ones_like(X2, bool))      # only 2 is real
    b5 = _branch(X5, np.full_like(X5, 0.05), X5, np.zeros_like(X5, bool))
    m = dual_conjugate_metrics(b2, b5)
    assert m.dual_interval_x_lo_mm is None and m.dual_interval_x_hi_mm is None
    assert m.dual_interval_length_mm == 0.0
    assert m.dual_phi2_deg == (None, None) and m.dual_phi5_deg == (None, None)
    assert m.real_fraction_2 == 1.0


def test_longest_coinciding_stretch_is_chosen():
    # Profile 5 coincides with profile 2 (y = 0) on [0.7, 0.8] and on [1.2, 1.6], and is
    # 0.05 away elsewhere (ramps one 0.001 step wide: within 1e-3 for 2e-5 beyond each end).
    x5 = np.arange(500, 2501) / 1000.0
    on = ((x5 >= 0.7 - 1e-12) & (x5 <= 0.8 + 1e-12)) | ((x5 >= 1.2 - 1e-12) & (x5 <= 1.6 + 1e-12))
    b2 = _branch(X2, np.zeros_like(X2), X2, np.zeros_like(X2, bool))
    b5 = _branch(x5, np.where(on, 0.0, 0.05), x5, np.zeros_like(x5, bool))
    m = dual_conjugate_metrics(b2, b5)
    h = 1.5 / 399
    assert 1.2 - 2e-5 <= m.dual_interval_x_lo_mm < 1.2 + h
    assert 1.6 - h < m.dual_interval_x_hi_mm <= 1.6 + 2e-5
    np.testing.assert_allclose(m.direct_max_mm, 0.05, rtol=1e-12)


def test_branches_need_not_be_sorted(crossing):
    b2, b5, m = crossing
    rng = np.random.default_rng(2)
    p2, p5 = rng.permutation(X2.size), rng.permutation(X5.size)
    s = dual_conjugate_metrics({k: v[p2] for k, v in b2.items()}, {k: v[p5] for k, v in b5.items()})
    for key in ("direct_rms_mm", "direct_max_mm", "normal_gap_max_mm", "dual_interval_x_lo_mm",
                "dual_interval_x_hi_mm", "dual_interval_length_mm"):
        np.testing.assert_allclose(getattr(s, key), getattr(m, key), rtol=1e-12)
    np.testing.assert_allclose(s.T, m.T, rtol=1e-12)


def test_metrics_to_dict_is_json_ready_with_T_first(crossing):
    _, _, m = crossing
    d = m.to_dict()
    assert list(d)[:4] == ["T", "T_ave", "degree", "n_points"]
    back = json.loads(json.dumps(d))
    assert back["T"] == m.T and back["dual_phi2_deg"] == list(m.dual_phi2_deg)

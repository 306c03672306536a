"""The DCA flexspline tooth in frame 1 (docs/model.md sections 1-2), checked against independent
computations: landmarks recomputed from the gear data and the six variables, finite
differences of the sampled flank, chord sums, shapely point-in-polygon and distances.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import shapely
from scipy.integrate import quad

from hd_cad.design import ToothVariables
from hd_cad.errors import NotAToothError
from hd_cad.model.profile import (SEGMENTS, derive, feasible_mask, flank_x_at_y, outline,
                            sample_segment, tooth_depth_mm, tooth_geometry, violations)

from helpers import ALL_TEETH, PAPER_GEAR, PAPER_TOOTH, flank_at_s, segment_bounds, tooth_id

GEAR = PAPER_GEAR
M, HA, HF, T = GEAR.module_mm, GEAR.addendum_mm, GEAR.dedendum_mm, GEAR.wall_thickness_mm
Y_PITCH = T / 2 + HF          # recomputed from the gear data, not taken from ToothGeometry
Y_TIP = T / 2 + HF + HA
Y_ROOT = T / 2
Y_BORE = -T / 2

# Positions are O(1) mm and built from a handful of float operations: rounding is ~1e-15 mm.
# 1e-12 mm leaves three orders of margin for rounding yet catches any modelling error.
EXACT_MM = 1e-12

teeth = pytest.mark.parametrize("tooth", ALL_TEETH, ids=tooth_id)


def expected_x_p(tooth: ToothVariables) -> float:
    """Half tooth thickness on the pitch line from the definition of K (docs/model.md section 2)."""
    if tooth.K_definition == "slot/tooth":      # K = slot / tooth, slot + tooth = pi m
        return math.pi * M / (1.0 + tooth.K) / 2.0
    return math.pi * M * tooth.K / (1.0 + tooth.K) / 2.0


def ends(g, seg):
    """Samples at the start (u=0) and end (u=1) of a segment."""
    f = sample_segment(g, seg, np.array([0.0, 1.0]))
    return f


# --------------------------------------------------------------------------- G1 and landmarks

@teeth
def test_g1_continuity_at_B_and_C(tooth):
    g = tooth_geometry(GEAR, tooth)
    ab, bc, cd = (ends(g, s) for s in SEGMENTS)
    for first, second in ((ab, bc), (bc, cd)):
        # Position continuity.
        assert first.x[1] == pytest.approx(second.x[0], abs=EXACT_MM)
        assert first.y[1] == pytest.approx(second.y[0], abs=EXACT_MM)
        # Unit tangents, and they are unit vectors.
        assert first.tx[1] == pytest.approx(second.tx[0], abs=EXACT_MM)
        assert first.ty[1] == pytest.approx(second.ty[0], abs=EXACT_MM)
        assert first.s[1] == pytest.approx(second.s[0], abs=EXACT_MM)
    for f in (ab, bc, cd):
        assert np.allclose(f.tx**2 + f.ty**2, 1.0, atol=1e-14, rtol=0)


@teeth
def test_landmarks_A_B_C_D(tooth):
    g = tooth_geometry(GEAR, tooth)
    ab, bc, cd = (ends(g, s) for s in SEGMENTS)
    # A on the addendum line, D on the root line (y values from the gear data).
    assert ab.y[0] == pytest.approx(Y_TIP, abs=EXACT_MM)
    assert cd.y[1] == pytest.approx(Y_ROOT, abs=EXACT_MM)
    # B h_l1 above the pitch line, C h_l2 below it.
    assert bc.y[0] == pytest.approx(Y_PITCH + tooth.h_l1_mm, abs=EXACT_MM)
    assert bc.y[1] == pytest.approx(Y_PITCH - tooth.h_l2_mm, abs=EXACT_MM)
    # The flank starts at s = 0 and the top land half-width is the sampled x of A.
    assert ab.s[0] == 0.0
    assert float(g.x_A) == pytest.approx(ab.x[0], abs=EXACT_MM)
    assert float(g.x_D) == pytest.approx(cd.x[1], abs=EXACT_MM)


@teeth
def test_tangent_line_crosses_pitch_line_at_x_p_with_inclination_gamma(tooth):
    g = tooth_geometry(GEAR, tooth)
    bc = ends(g, "BC")
    (xb, xc), (yb, yc) = bc.x, bc.y
    # Line through the sampled B and C, intersected with y = t/2 + h_f.
    x_cross = xb + (xc - xb) * (yb - Y_PITCH) / (yb - yc)
    assert x_cross == pytest.approx(expected_x_p(tooth), abs=EXACT_MM)
    # Inclination to the tooth centre line (the Y1 axis).
    assert math.atan2(xc - xb, yb - yc) == pytest.approx(math.radians(tooth.gamma_deg),
                                                           abs=1e-12)
    # Its length is h_l / cos(gamma) (independent of l1, l2).
    assert math.hypot(xc - xb, yc - yb) == pytest.approx(
        (tooth.h_l1_mm + tooth.h_l2_mm) / math.cos(math.radians(tooth.gamma_deg)), abs=EXACT_MM)


@teeth
def test_arcs_have_the_design_radii(tooth):
    """Three points of each arc span a circle of radius rho_a / rho_f (circumradius)."""
    g = tooth_geometry(GEAR, tooth)
    for seg, rho in (("AB", tooth.rho_a_mm), ("CD", tooth.rho_f_mm)):
        f = sample_segment(g, seg, np.array([0.0, 0.5, 1.0]))
        p = np.column_stack([f.x, f.y])
        a, b, c = (np.linalg.norm(p[i] - p[j]) for i, j in ((0, 1), (1, 2), (0, 2)))
        cross = (p[1] - p[0])[0] * (p[2] - p[0])[1] - (p[1] - p[0])[1] * (p[2] - p[0])[0]
        circumradius = a * b * c / (2.0 * abs(cross))
        # Conditioning: the chords are ~0.3 mm, the circumradius formula loses ~1e-13.
        assert circumradius == pytest.approx(rho, abs=1e-10)
    # Convex tip arc: centre inside the tooth (left of the right flank) -> the flank turns
    # clockwise (cross < 0) going down; concave root arc turns counter-clockwise.
    f_ab = sample_segment(g, "AB", np.array([0.0, 0.5, 1.0]))
    f_cd = sample_segment(g, "CD", np.array([0.0, 0.5, 1.0]))

    def turn(f):
        d1 = np.array([f.x[1] - f.x[0], f.y[1] - f.y[0]])
        d2 = np.array([f.x[2] - f.x[1], f.y[2] - f.y[1]])
        return d1[0] * d2[1] - d1[1] * d2[0]

    assert turn(f_ab) < 0 < turn(f_cd)


# --------------------------------------------------------------------------- K option

@pytest.mark.parametrize("K", [1.1, 1.18, 1.3, 0.8])
def test_K_definitions_give_stated_x_p(K):
    for kdef in ("slot/tooth", "tooth/slot"):
        tooth = replace(PAPER_TOOTH, K=K, K_definition=kdef)
        g = tooth_geometry(GEAR, tooth)
        bc = ends(g, "BC")
        x_cross = bc.x[0] + (bc.x[1] - bc.x[0]) * (bc.y[0] - Y_PITCH) / (bc.y[0] - bc.y[1])
        tooth_thickness = 2.0 * x_cross
        slot_width = math.pi * M - tooth_thickness     # the rest of one pitch on the pitch line
        ratio = slot_width / tooth_thickness if kdef == "slot/tooth" else \
            tooth_thickness / slot_width
        assert ratio == pytest.approx(K, rel=1e-12)
        assert float(g.x_p) == pytest.approx(expected_x_p(tooth), abs=EXACT_MM)


def test_K_readings_are_reciprocal_and_only_shift_the_flank():
    u = np.linspace(0.0, 1.0, 11)
    g1 = tooth_geometry(GEAR, replace(PAPER_TOOTH, K=1.2, K_definition="slot/tooth"))
    g2 = tooth_geometry(GEAR, replace(PAPER_TOOTH, K=1 / 1.2, K_definition="tooth/slot"))
    g3 = tooth_geometry(GEAR, replace(PAPER_TOOTH, K=1.1, K_definition="slot/tooth"))
    for seg in SEGMENTS:
        a, b, c = (sample_segment(g, seg, u) for g in (g1, g2, g3))
        np.testing.assert_allclose(a.x, b.x, atol=EXACT_MM, rtol=0)
        np.testing.assert_allclose(a.y, b.y, atol=EXACT_MM, rtol=0)
        # Changing K moves every flank point by the same dx = delta x_p, dy = 0.
        dx = expected_x_p(replace(PAPER_TOOTH, K=1.1)) - expected_x_p(replace(PAPER_TOOTH, K=1.2))
        np.testing.assert_allclose(c.x - a.x, dx, atol=EXACT_MM, rtol=0)
        np.testing.assert_allclose(c.y, a.y, atol=EXACT_MM, rtol=0)
        np.testing.assert_allclose(c.tx, a.tx, atol=EXACT_MM, rtol=0)


def test_bad_K_definition_is_rejected():
    with pytest.raises(ValueError):
        tooth_geometry(GEAR, replace(PAPER_TOOTH, K_definition="ratio"))


# --------------------------------------------------------------------------- derivatives

@teeth
@pytest.mark.parametrize("seg", SEGMENTS)
def test_tangent_and_turning_rate_match_finite_differences(tooth, seg):
    g = tooth_geometry(GEAR, tooth)
    s0, s1 = segment_bounds(g)[seg]
    s = np.linspace(s0, s1, 41)[1:-1]            # interior points: FD stays in the segment
    f = flank_at_s(g, seg, s)

    # First derivative, h = 1e-6 mm: truncation h^2/(6 rho^2) ~ 1e-13, rounding
    # eps |x| / h ~ 1e-10; 1e-8 is safely above both and far below any real error.
    h1 = 1e-6
    fp, fm = flank_at_s(g, seg, s + h1), flank_at_s(g, seg, s - h1)
    dx, dy = (fp.x - fm.x) / (2 * h1), (fp.y - fm.y) / (2 * h1)
    np.testing.assert_allclose(f.tx, dx, atol=1e-8, rtol=0)
    np.testing.assert_allclose(f.ty, dy, atol=1e-8, rtol=0)

    # Turning rate from positions only: theta' = p' x p'' with p'' the second difference.
    # h = 1e-4 mm: rounding eps |x| / h^2 ~ 1e-8, truncation h^2 |p''''| / 12 ~ 1e-9 / rho^3;
    # 1e-6 /mm against rates of ~1.4 /mm.
    h2 = 1e-4
    fp, fm = flank_at_s(g, seg, s + h2), flank_at_s(g, seg, s - h2)
    d1x, d1y = (fp.x - fm.x) / (2 * h2), (fp.y - fm.y) / (2 * h2)
    d2x, d2y = (fp.x - 2 * f.x + fm.x) / h2**2, (fp.y - 2 * f.y + fm.y) / h2**2
    rate_fd = d1x * d2y - d1y * d2x
    np.testing.assert_allclose(f.dtheta_ds, rate_fd, atol=1e-6, rtol=0)
    # ...and the rates are the designed curvatures (convex -1/rho_a, line 0, concave 1/rho_f).
    expected = {"AB": -1.0 / tooth.rho_a_mm, "BC": 0.0, "CD": 1.0 / tooth.rho_f_mm}[seg]
    np.testing.assert_allclose(rate_fd, expected, atol=1e-6, rtol=0)
    # s itself is what flank_at_s was asked for (arc length from A).
    np.testing.assert_allclose(f.s, s, atol=EXACT_MM, rtol=0)


@teeth
def test_arc_length_chord_sum_equals_l1_l2_l3(tooth):
    g = tooth_geometry(GEAR, tooth)
    n = 20001
    u = np.linspace(0.0, 1.0, n)
    total = 0.0
    cumulative = {}
    for seg in SEGMENTS:
        f = sample_segment(g, seg, u)
        total += float(np.sum(np.hypot(np.diff(f.x), np.diff(f.y))))
        cumulative[seg] = total
    # Chords undershoot an arc by L ds^2 kappa^2 / 24 ~ 0.6 * (3e-5)^2 * 4 / 24 ~ 1e-10 mm
    # (ds = L / 20000); 1e-9 mm bounds that plus summation rounding.
    assert cumulative["AB"] == pytest.approx(float(g.l1), abs=1e-9)
    assert cumulative["BC"] == pytest.approx(float(g.l2), abs=1e-9)
    assert cumulative["CD"] == pytest.approx(float(g.l3), abs=1e-9)


# --------------------------------------------------------------------------- not-a-tooth

P = PAPER_TOOTH
NOT_A_TOOTH_CASES = [
    # (id, variables, condition key that must be named)
    ("gamma-large", replace(P, gamma_deg=30.0, rho_f_mm=1.4),
     "convex arcsine argument (h_a + X_a)/rho_a in [-1, 1]"),
    ("convex-arcsine-below", replace(P, h_l1_mm=2.0),
     "convex arcsine argument (h_a + X_a)/rho_a in [-1, 1]"),
    ("rho_f-small", replace(P, rho_f_mm=0.4),
     "concave arcsine argument (h_f + X_f)/rho_f in [-1, 1]"),
    ("concave-arcsine-below", replace(P, h_l2_mm=2.0),
     "concave arcsine argument (h_f + X_f)/rho_f in [-1, 1]"),
    ("h_l1-above-addendum", replace(P, h_l1_mm=0.45), "convex arc length l1 > 0"),
    ("no-tangent", replace(P, h_l1_mm=0.0, h_l2_mm=0.0), "tangent length h_l / cos(gamma) > 0"),
    ("negative-tangent", replace(P, h_l1_mm=0.0, h_l2_mm=-0.01),
     "tangent length h_l / cos(gamma) > 0"),
    ("h_l2-below-dedendum", replace(P, h_l2_mm=0.6), "concave arc length l3 - l2 > 0"),
    ("no-top-land", replace(P, K=3.0), "top land half-width x_A > 0"),
    ("no-top-land-tooth/slot", replace(P, K=1 / 3.0, K_definition="tooth/slot"),
     "top land half-width x_A > 0"),
    ("D-past-slot-centre", replace(P, K=0.5), "root point D before the slot centre pi m / 2"),
    ("D-past-slot-centre-tooth/slot", replace(P, K=2.0, K_definition="tooth/slot"),
     "root point D before the slot centre pi m / 2"),
]


@pytest.mark.parametrize("tooth,condition", [c[1:] for c in NOT_A_TOOTH_CASES],
                         ids=[c[0] for c in NOT_A_TOOTH_CASES])
def test_each_violation_is_triggered_and_named(tooth, condition):
    g = derive(GEAR, tooth.rho_a_mm, tooth.rho_f_mm, tooth.gamma_rad, tooth.h_l1_mm,
               tooth.h_l2_mm, tooth.K, tooth.K_definition)
    margins = violations(g)
    assert condition in margins
    assert float(margins[condition]) <= 0.0
    failing = [k for k, v in margins.items() if not (np.isfinite(v) and v > 0)]
    # The error names the first failing condition; each case is built so that it is ours.
    assert failing[0] == condition
    with pytest.raises(NotAToothError) as info:
        tooth_geometry(GEAR, tooth)
    msg = str(info.value)
    assert condition in msg
    for name in ("rho_a_mm", "rho_f_mm", "gamma_deg", "h_l1_mm", "h_l2_mm", "K"):
        assert f"{name}={getattr(tooth, name)}" in msg
    assert "nan" not in msg.lower()
    assert not bool(feasible_mask(g))


NEGATIVE_RADIUS_TEETH = {"rho_a_mm": replace(P, rho_a_mm=-P.rho_a_mm),
                         "rho_f_mm": replace(P, rho_f_mm=-P.rho_f_mm)}


def test_every_violation_key_is_triggered_by_some_case():
    """Each condition violations() reports fails for at least one constructed design
    (the cases above, or the negative-radius designs should a radius condition be added)."""
    bad = [c[1] for c in NOT_A_TOOTH_CASES] + list(NEGATIVE_RADIUS_TEETH.values())
    margins = [violations(derive(GEAR, t.rho_a_mm, t.rho_f_mm, t.gamma_rad, t.h_l1_mm,
                                 t.h_l2_mm, t.K, t.K_definition)) for t in bad]
    for key in violations(tooth_geometry(GEAR, PAPER_TOOTH)):
        assert any(not (np.isfinite(m[key]) and m[key] > 0) for m in margins), key
    # And the documented conditions (docs/model.md section 2) are all there.
    assert {c[2] for c in NOT_A_TOOTH_CASES} <= set(margins[0])


def test_zero_radius_raises_not_nan():
    # rho_a = 0 divides by zero in the arcsine argument: the margin is not finite. The
    # named condition must be one about rho_a.
    with np.errstate(divide="ignore", invalid="ignore"):
        with pytest.raises(NotAToothError, match=r"condition '[^']*rho_a[^']*' fails"):
            tooth_geometry(GEAR, replace(P, rho_a_mm=0.0))


@pytest.mark.parametrize("field", ["rho_a_mm", "rho_f_mm"])
def test_negative_radius_is_not_a_tooth(field):
    """A negative radius flips the arc (rho_a < 0 gives an undercut tip whose x first
    decreases from A). None of the listed conditions catches it: l1 = rho_a (alpha_a - gamma)
    stays positive because both factors change sign. Expected: NotAToothError."""
    tooth = NEGATIVE_RADIUS_TEETH[field]
    with pytest.raises(NotAToothError):
        tooth_geometry(GEAR, tooth)


def test_fuzz_never_returns_nan_and_agrees_with_population_mask():
    rng = np.random.default_rng(7)
    n = 3000
    x = np.column_stack([rng.uniform(0.2, 1.5, n), rng.uniform(0.2, 1.5, n),
                         rng.uniform(0.0, 40.0, n), rng.uniform(-0.05, 0.6, n),
                         rng.uniform(-0.05, 0.7, n), rng.uniform(0.3, 3.5, n)])
    pop = derive(GEAR, x[:, :1], x[:, 1:2], np.radians(x[:, 2:3]), x[:, 3:4], x[:, 4:5],
                 x[:, 5:6])
    mask = np.ravel(feasible_mask(pop))
    assert 0 < mask.sum() < n          # the box holds both teeth and non-teeth
    for i in range(n):
        tooth = PAPER_TOOTH.with_vector(x[i])
        try:
            g = tooth_geometry(GEAR, tooth)
        except NotAToothError:
            assert not mask[i]
            continue
        assert mask[i]
        for name, value in g.as_dict().items():
            assert math.isfinite(value), name


# --------------------------------------------------------------------------- flank_x_at_y

@teeth
def test_flank_x_at_y_inverts_the_sampled_flank(tooth):
    g = tooth_geometry(GEAR, tooth)
    u = np.linspace(0.0, 1.0, 401)
    for seg in SEGMENTS:
        f = sample_segment(g, seg, u)
        # Exact formulas per segment; sqrt of O(rho^2) loses ~1e-15 mm; the branch switch at
        # B and C is exact because the curves meet with G1 there.
        np.testing.assert_allclose(flank_x_at_y(g, f.y), f.x, atol=1e-11, rtol=0)


@teeth
def test_outline_is_a_simple_ccw_polygon_with_the_integrated_area(tooth):
    g = tooth_geometry(GEAR, tooth)
    n = 2000
    poly = shapely.Polygon(outline(g, n))
    assert poly.is_valid and poly.exterior.is_ccw
    hp = math.pi * M / 2
    tooth_area = 2.0 * quad(lambda y: float(flank_x_at_y(g, y)), Y_ROOT, Y_TIP,
                            points=[Y_PITCH - tooth.h_l2_mm, Y_PITCH + tooth.h_l1_mm],
                            epsabs=1e-14, limit=200)[0]
    # Each chord of an arc differs from it by the segment area ds^3 / (12 rho): in sum
    # L ds^2 / (12 rho) per flank arc, the polygon smaller at the convex arc and larger at
    # the concave one (both flanks). With that correction only O(ds^5) terms and the
    # quadrature (1e-14) remain: 1e-11 mm^2.
    l_ab, l_cd = float(g.l1), float(g.l3 - g.l2)
    chord_effect = 2.0 * (l_cd * (l_cd / (n - 1))**2 / (12 * tooth.rho_f_mm)
                          - l_ab * (l_ab / (n - 1))**2 / (12 * tooth.rho_a_mm))
    assert poly.area == pytest.approx(2 * hp * T + tooth_area + chord_effect, abs=1e-11)


# --------------------------------------------------------------------------- tooth_depth_mm

N_OUTLINE = 1000


def _outline_polygon(g):
    return shapely.Polygon(outline(g, N_OUTLINE))


def _chord_error_mm(g) -> float:
    """Largest distance between the outline polygon's chords and the exact arcs:
    (L / (n - 1))^2 / (8 rho) for each arc."""
    return max((float(g.l1) / (N_OUTLINE - 1))**2 / (8 * float(g.rho_a)),
               (float(g.l3 - g.l2) / (N_OUTLINE - 1))**2 / (8 * float(g.rho_f)))


REGIONS = {
    # The pitch box around the tooth and rim, above the bore line.
    "above-bore": (-1.2, 1.2, Y_BORE, Y_TIP + 0.4),
    # Below the bore (inside the wave generator): outside the tooth region everywhere.
    "below-bore": (-1.2, 1.2, Y_BORE - 0.4, Y_BORE),
}


@teeth
@pytest.mark.parametrize("region", list(REGIONS))
def test_tooth_depth_sign_matches_shapely_contains(tooth, region):
    g = tooth_geometry(GEAR, tooth)
    poly = _outline_polygon(g)
    # Exclude a 1e-5 mm band around the boundary (> 40x the polygon's chord error, which is
    # < 2.5e-7 mm here) where a point's side would be decided by the polygonisation.
    assert _chord_error_mm(g) < 2.5e-7
    band = shapely.buffer(poly.exterior, 1e-5)
    shapely.prepare(poly)
    shapely.prepare(band)
    x0, x1, y0, y1 = REGIONS[region]
    rng = np.random.default_rng(11)
    x = rng.uniform(x0, x1, 40000)
    y = rng.uniform(y0, y1, 40000)
    pts = shapely.points(x, y)
    inside = shapely.contains(poly, pts)
    clear = ~shapely.intersects(band, pts)
    if region == "above-bore":                  # the sample hits both sides of the boundary
        assert inside[clear].any() and not inside[clear].all()
    depth = tooth_depth_mm(g, x, y)
    assert np.all(np.isfinite(depth))
    wrong = clear & ((depth > 0) != inside)
    assert not wrong.any(), (
        f"{wrong.sum()} of {clear.sum()} points have the wrong sign, e.g. (x, y, depth, "
        f"inside) = {[(float(a), float(b), float(c), bool(d)) for a, b, c, d in zip(x[wrong][:3], y[wrong][:3], depth[wrong][:3], inside[wrong][:3])]}")


@teeth
def test_tooth_depth_approximates_distance_near_the_flanks(tooth):
    g = tooth_geometry(GEAR, tooth)
    poly = _outline_polygon(g)
    rng = np.random.default_rng(5)
    n = 4000
    s = rng.uniform(0.0, float(g.l3), n)
    x = np.empty(n)
    y = np.empty(n)
    nx = np.empty(n)
    ny = np.empty(n)
    for seg, (s0, s1) in segment_bounds(g).items():
        sel = (s >= s0) & (s < s1)
        f = flank_at_s(g, seg, s[sel])
        x[sel], y[sel] = f.x, f.y
        nx[sel], ny[sel] = -f.ty, f.tx                      # outward normal of the right flank
    off = rng.uniform(-0.01, 0.01, n)                       # within 10 microns of the flank
    X, Y = x + off * nx, y + off * ny
    X = np.where(rng.random(n) < 0.5, X, -X)                # both flanks
    # Keep 50 microns away from the tip and root lands so that the flank is the nearest
    # boundary (the lands are > 0.05 mm away, the flank < 0.01 mm).
    keep = (Y > Y_ROOT + 0.05) & (Y < Y_TIP - 0.05)
    X, Y = X[keep], Y[keep]
    pts = shapely.points(X, Y)
    signed = np.where(shapely.contains(poly, pts), 1.0, -1.0) * shapely.distance(poly.exterior,
                                                                                 pts)
    # The polygon distance is the offset we built the points with (up to its chord error).
    np.testing.assert_allclose(signed, -off[keep], atol=_chord_error_mm(g) + 1e-12, rtol=0)
    depth = tooth_depth_mm(g, X, Y)
    # tooth_depth is the horizontal gap g times cos(theta). For a circle of radius rho,
    # the true distance is d = g cos(theta) + g^2 sin^2(theta) / (2 rho) + O(g^3), i.e.
    # |depth - d| ~ d^2 tan^2(theta) / (2 rho) (exact for the straight segment). Bound with
    # the steepest arc angle of each arc and a 10 % allowance for the O(d^3/rho^2) terms
    # (d / rho < 2 %), plus the polygon's chord error.
    c = max(math.tan(float(g.alpha_a))**2 / (2 * float(g.rho_a)),
            math.tan(float(g.alpha_f))**2 / (2 * float(g.rho_f)))
    bound = 1.1 * c * signed**2 + _chord_error_mm(g)
    err = np.abs(depth - signed)
    assert np.all(err <= bound), float(np.max(err - bound))
    # And the approximation is first-order exact: relative error below 2 % everywhere.
    big = np.abs(signed) > 1e-4
    assert np.all(err[big] / np.abs(signed[big]) < 0.02)


def test_root_point_past_the_slot_centre_on_the_ring_is_not_a_tooth():
    """D inside pi m / 2 in the flat tooth frame but past pi / z1 on the ring (found by the
    random build sweep: the ring outline then intersects itself)."""
    from hd_cad.design import Design, ToothVariables
    from hd_cad.errors import NotAToothError
    from hd_cad.model.profile import tooth_geometry

    d = Design()
    tooth = ToothVariables(0.7924962633433779, 0.7193932258498521, 11.458039115511252,
                           0.029771545343746392, 0.03361546079365071, 1.1989659355834112)
    with pytest.raises(NotAToothError, match="on the ring"):
        tooth_geometry(d.gear, tooth)
    # the flat-frame condition alone would have let it through
    from hd_cad.model.profile import derive
    flat = derive(d.gear, tooth.rho_a_mm, tooth.rho_f_mm, tooth.gamma_rad, tooth.h_l1_mm,
                  tooth.h_l2_mm, tooth.K)
    assert flat.x_D < flat.half_pitch

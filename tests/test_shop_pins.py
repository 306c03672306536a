"""Pin dimensions, dM/ds and tooth thickness (hd_cad.shop.pins) against independent
computations: a brute-force pin placed by minimisation against the densely sampled outline,
central finite differences with turned flanks, and shapely intersections with the circle."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from scipy.optimize import minimize_scalar
from scipy.spatial import cKDTree
from shapely.geometry import LineString, Polygon

from helpers import shop_case
from hd_cad.api import default_design
from hd_cad.errors import DesignError
from hd_cad.sections.primitives import Loop
from hd_cad.shop.gears import shop_gears
from hd_cad.shop.pins import (default_pin_diameter_mm, pin_dimension, pin_key,
                              pitch_pin_diameter_mm, reference_radius_mm)

ROOT = Path(__file__).resolve().parents[1]


def build_gears() -> dict:
    """{label: ShopGear} for the paper design, the GA optimum (seed 1) and the pancake
    example's dynamic spline."""
    fs, rg = shop_case("paper")
    fs_ga, rg_ga = shop_case("ga")
    dyn = shop_case("pancake")[2]
    assert dyn.name == "dynamic_spline"
    return {"paper flexspline": fs, "paper circular spline": rg, "GA flexspline": fs_ga,
            "GA circular spline": rg_ga, "pancake dynamic spline": dyn}


@pytest.fixture(scope="module")
def gears():
    return build_gears()


GEARS = ("paper flexspline", "paper circular spline", "GA flexspline",
         "GA circular spline", "pancake dynamic spline")


# --------------------------------------------------------------------------- brute force

def _toothed_loop(gear) -> Loop:
    if not gear.internal:
        return gear.section.outer
    return next(h for h in gear.section.holes if isinstance(h, Loop))


def _outline_samples(gear, spacing_mm: float) -> np.ndarray:
    """Points of the toothed outline within one pitch of the space centre line, at most
    ``spacing_mm`` apart (primitives sampled by their own ``sample``)."""
    ax = gear.space_axis_rad
    out = []
    for p in _toothed_loop(gear).items:
        coarse = p.sample(9)
        ang = np.arctan2(coarse[:, 1], coarse[:, 0]) - ax
        ang = (ang + np.pi) % (2 * np.pi) - np.pi
        if np.abs(ang).min() > 1.2 * gear.pitch_rad:
            continue
        length = float(np.hypot(*np.diff(coarse, axis=0).T).sum())
        out.append(p.sample(int(math.ceil(2.0 * length / spacing_mm)) + 2))
    return np.vstack(out)


def brute_pin_radius(gear, d_mm: float, spacing_mm: float, touching: bool = False):
    """(R, polar-angle offset from the space axis) of a pin of diameter ``d_mm`` pushed
    into the space against the sampled outline: for each polar angle the radius where the
    pin's circle first touches a sample (scan from the tip side, then bisection with a
    KD-tree), then the deepest such position over the angle (bounded scalar minimiser).
    With ``touching`` also the samples (k, 2) within 1e-9 mm of the pin's circle there."""
    pts = _outline_samples(gear, spacing_mm)
    tree = cKDTree(pts)
    rp = 0.5 * d_mm
    ax = gear.space_axis_rad
    inward = -1.0 if gear.internal else 1.0    # +1: the pin moves towards the axis
    r_out = gear.tip_radius_mm + inward * (rp + 0.01)

    def clear(R, a):            # no sample strictly inside the pin's circle
        return tree.query([R * math.cos(a), R * math.sin(a)],
                          distance_upper_bound=rp)[0] >= rp

    def rest(delta):
        a = ax + delta
        # scan from outside the tip circle into the space until the pin hits a sample
        e = np.array([math.cos(a), math.sin(a)])
        radii = r_out - inward * 0.02 * np.arange(1, 201)
        free = tree.query(radii[:, None] * e, distance_upper_bound=rp)[0] >= rp
        j = int(np.argmin(free))                # the first blocked radius
        assert not free[j]
        lo, hi = (radii[j - 1] if j else r_out), radii[j]     # clear, blocked
        while abs(hi - lo) > 1e-12:
            mid = 0.5 * (lo + hi)
            if clear(mid, a):
                lo = mid
            else:
                hi = mid
        return lo

    # the pin settles where it gets deepest: smallest R (external), largest (internal)
    w = 0.15 * gear.pitch_rad
    res = minimize_scalar(lambda dl: inward * rest(dl), bounds=(-w, w), method="bounded",
                          options={"xatol": 1e-13, "maxiter": 500})
    R, delta = inward * float(res.fun), float(res.x)
    if not touching:
        return R, delta
    a = ax + delta
    near = tree.query_ball_point([R * math.cos(a), R * math.sin(a)], rp + 1e-9)
    return R, delta, pts[near]


def _brute_M(gear, d, spacing):
    R, delta = brute_pin_radius(gear, d, spacing)
    return 2.0 * R + (-d if gear.internal else d), delta


@pytest.mark.parametrize("label", [pytest.param(g, marks=pytest.mark.slow)
                                   if g.startswith("GA") else g for g in GEARS])
def test_pin_dimension_matches_brute_force(gears, label):
    """M of the default pin and of a second pin 6 % larger agree with the brute force to
    0.1 um (the target; in fact to 1 nm); the brute force moves by less than 1 nm when the
    sample spacing is halved from 0.2 um to 0.1 um."""
    g = gears[label]
    assert g.teeth % 2 == 0
    for d in (default_pin_diameter_mm(g), round(1.06 * default_pin_diameter_mm(g), 3)):
        pd = pin_dimension(g, d)
        m_coarse, _ = _brute_M(g, d, 2e-4)
        m_fine, delta = _brute_M(g, d, 1e-4)
        assert abs(m_fine - m_coarse) < 1e-6, (label, d, m_fine - m_coarse)
        assert abs(delta) < 1e-9                    # it settles on the space centre line
        assert abs(pd.dimension_mm - m_fine) < 1e-4, (label, d, pd.dimension_mm - m_fine)
        assert abs(pd.dimension_mm - m_fine) < 1e-6, (label, d, pd.dimension_mm - m_fine)
        assert abs(pd.pin_centre_radius_mm
                   - (m_fine + (d if g.internal else -d)) / 2.0) < 1e-6


def test_odd_tooth_count_pins_in_nearly_opposite_spaces():
    """Odd z: M = distance between the pin centres in space 0 and space (z - 1) / 2, plus
    (external) or minus (internal) d_p; pin centres from the brute force."""
    d = default_design()
    odd = dataclasses.replace(d, gear=dataclasses.replace(d.gear, z_flexspline=199,
                                                          z_rigid=201))
    for g in shop_gears(odd):
        assert g.teeth % 2 == 1
        dp = default_pin_diameter_mm(g)
        R, delta = brute_pin_radius(g, dp, 1e-4)
        a0 = g.space_axis_rad + delta
        a1 = a0 + (g.teeth - 1) // 2 * g.pitch_rad
        p0 = R * np.array([math.cos(a0), math.sin(a0)])
        p1 = R * np.array([math.cos(a1), math.sin(a1)])
        m = math.dist(p0, p1) + (-dp if g.internal else dp)
        assert abs(pin_dimension(g, dp).dimension_mm - m) < 1e-4, g.name


# --------------------------------------------------------------------------- dM/ds

def _thickened(gear, ds_mm: float, radius_mm: float):
    """The gear with every tooth thickened by ds on the circle of ``radius_mm``: the right
    flank turned about the axis by -/+ ds / (2 r) (external / internal)."""
    th = (ds_mm if gear.internal else -ds_mm) / (2.0 * radius_mm)
    return dataclasses.replace(gear, right_flank=tuple(p.transformed(th)
                                                      for p in gear.right_flank))


@pytest.mark.parametrize("label", GEARS)
def test_dM_ds_against_finite_differences(gears, label):
    g = gears[label]
    d = default_pin_diameter_mm(g)
    pd = pin_dimension(g, d)
    r = pd.reference_radius_mm
    h = 1e-4

    def fd(d_mm, step):
        return (pin_dimension(_thickened(g, step, r), d_mm).dimension_mm
                - pin_dimension(_thickened(g, -step, r), d_mm).dimension_mm) / (2 * step)

    # Richardson's extrapolation of central differences at h and 2 h (error O(h^4))
    for dp in (d, round(0.95 * d, 3)):
        f1, f2 = fd(dp, h), fd(dp, 2 * h)
        ext = (4.0 * f1 - f2) / 3.0
        an = pin_dimension(g, dp).dM_ds
        assert abs(an - ext) < 1e-7 * abs(ext), (label, dp, an, ext, f1)
        # the plain differences close in on the analytic value as h^2
        assert abs(f2 - an) > 3.0 * abs(f1 - an) or abs(f1 - an) < 1e-8
    assert (pd.dM_ds < 0) == g.internal           # thicker teeth: pins out / pins in
    # the turn thickens the tooth by ds on the reference circle
    mp, mm = (pin_dimension(_thickened(g, s, r), d) for s in (h, -h))
    assert abs((mp.tooth_thickness_mm - mm.tooth_thickness_mm) - 2 * h) < 1e-10


# --------------------------------------------------------------------------- thickness

def _shapely_thickness(gear, r: float, n: int) -> dict[str, float]:
    """Tooth thickness etc. on the circle of radius r from shapely: the region of tooth 0
    (flexspline) or space 0 (internal) as a polygon of the flanks sampled with ``n`` points
    per primitive, intersected with a densely sampled arc of that circle."""
    right = np.vstack([p.sample(n) for p in gear.right_flank])      # radius rising
    left = right * np.array([-1.0, 1.0])
    if gear.internal:     # space 0: right flank, root circle arc, left flank, closing deep
        r_close = gear.tip_radius_mm - 1.0
    else:                 # tooth 0: right flank, tip land, left flank, closing deep
        r_close = gear.root_radius_mm - 1.0
    lo_r, lo_l = right[0], left[0]
    ring = np.vstack([right, left[::-1], lo_l * r_close / np.hypot(*lo_l),
                      lo_r * r_close / np.hypot(*lo_r)])
    poly = Polygon(ring)
    assert poly.is_valid
    ang = np.linspace(math.pi / 2 - gear.pitch_rad, math.pi / 2 + gear.pitch_rad, 400001)
    arc = LineString(np.column_stack([r * np.cos(ang), r * np.sin(ang)]))
    piece = shapely.intersection(poly, arc)
    assert piece.geom_type == "LineString"
    (x0, y0), (x1, y1) = piece.coords[0], piece.coords[-1]
    a0, a1 = sorted([math.atan2(y0, x0), math.atan2(y1, x1)])
    inside = r * (a1 - a0)                 # the arc inside the region
    pitch_arc = r * gear.pitch_rad
    if gear.internal:
        space, tooth = inside, pitch_arc - inside
        # the tooth between space 0 (its left end) and space 1 (its right end)
        pa = np.array([r * math.cos(a1), r * math.sin(a1)])
        b = a0 + gear.pitch_rad
        pb = np.array([r * math.cos(b), r * math.sin(b)])
        chord = math.dist(pa, pb)
        height = math.hypot(*(0.5 * (pa + pb))) - gear.tip_radius_mm
    else:
        tooth, space = inside, pitch_arc - inside
        chord = math.dist((x0, y0), (x1, y1))
        height = gear.tip_radius_mm - math.hypot(0.5 * (x0 + x1), 0.5 * (y0 + y1))
    return {"tooth": tooth, "space": space, "chord": chord, "height": height}


@pytest.mark.parametrize("label", GEARS)
def test_tooth_thickness_against_shapely(gears, label):
    g = gears[label]
    pd = pin_dimension(g)
    r = pd.reference_radius_mm
    coarse = _shapely_thickness(g, r, 16001)
    fine = _shapely_thickness(g, r, 64001)
    for k in fine:
        assert abs(fine[k] - coarse[k]) < 2e-9, (label, k)       # converged
    assert abs(pd.tooth_thickness_mm - fine["tooth"]) < 1e-8
    assert abs(pd.space_width_mm - fine["space"]) < 1e-8
    assert abs(pd.chordal_thickness_mm - fine["chord"]) < 1e-8
    assert abs(pd.chordal_height_mm - fine["height"]) < 1e-8
    assert abs(pd.tooth_thickness_mm + pd.space_width_mm - r * g.pitch_rad) < 1e-12


# --------------------------------------------------------------------------- defaults

@pytest.mark.parametrize("label", GEARS)
def test_default_pin_touches_at_the_reference_circle(gears, label):
    g = gears[label]
    r = reference_radius_mm(g)
    exact = pitch_pin_diameter_mm(g)
    # the unrounded pin rests with its contact on the reference circle
    assert abs(pin_dimension(g, exact).contact_radius_mm - r) < 1e-9
    d = default_pin_diameter_mm(g)
    assert abs(d - exact) <= 0.0005 + 1e-12
    assert abs(d * 1000 - round(d * 1000)) < 1e-9
    pd = pin_dimension(g)
    assert pd.default_pin and pd.pin_diameter_mm == d
    assert abs(pd.contact_radius_mm - r) < 0.01
    lo, hi = g.working_radii_mm
    assert lo < pd.contact_radius_mm < hi


def test_reference_radius(gears):
    """The pitch circle where the flank crosses it; the dynamic spline's teeth lie outside
    its pitch circle m z / 2, so its reference is the middle of the working band."""
    for label in GEARS[:4]:
        g = gears[label]
        assert reference_radius_mm(g) == g.pitch_radius_mm
    dyn = gears["pancake dynamic spline"]
    assert dyn.tip_radius_mm > dyn.pitch_radius_mm
    assert abs(reference_radius_mm(dyn) - 0.5 * sum(dyn.working_radii_mm)) <= 0.005


# --------------------------------------------------------------------------- bad pins

@pytest.mark.parametrize("label", ["paper flexspline", "paper circular spline",
                                   "pancake dynamic spline"])
def test_bad_pin_diameters(gears, label):
    g = gears[label]
    key = pin_key(g)
    for bad, word in ((-0.5, "positive"), (0.0, "positive"), (float("nan"), "positive"),
                      (float("inf"), "positive"), ("thick", "positive"), (0.1, "too small"),
                      (2.5, "too large")):
        with pytest.raises(DesignError) as e:
            pin_dimension(g, bad)
        msg = str(e.value)
        assert msg.startswith(f"{key} = {bad}"), msg
        assert word in msg and "\n" not in msg, msg
    with pytest.raises(DesignError, match=r"^shop\.flexspline_pin_diameter_mm = 2\.5: the pin "
                                          r"rests on the tooth tips"):
        pin_dimension(gears["paper flexspline"], 2.5)
    with pytest.raises(DesignError, match=r"^my\.key = 0\.1:"):
        pin_dimension(g, 0.1, key="my.key")


def _threshold(g, lo, hi, ok_at_lo: bool):
    """The pin diameter between lo and hi where pin_dimension switches between accepting
    and refusing (bisection to 1e-7 mm)."""
    def ok(d):
        try:
            pin_dimension(g, d)
            return True
        except DesignError:
            return False
    assert ok(lo) == ok_at_lo and ok(hi) != ok_at_lo
    while hi - lo > 1e-7:
        mid = 0.5 * (lo + hi)
        if ok(mid) == ok_at_lo:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _corners(g) -> np.ndarray:
    """The tip corner and the joints where the flank's direction jumps (from the
    primitives' own samples: the direction of the last and the first sample step), with
    their mirror images, shape (k, 2)."""
    flank = [p for p, k in zip(g.right_flank, g.flank_kinds) if k != "root wall"]
    out = [flank[0].start if g.internal else flank[-1].end]
    for a, b in zip(flank[:-1], flank[1:]):
        pa, pb = a.sample(100001), b.sample(100001)
        ta, tb = pa[-1] - pa[-2], pb[1] - pb[0]
        turn = abs(math.atan2(ta[0] * tb[1] - ta[1] * tb[0], ta @ tb))
        if turn > 1e-4:
            out.append(a.end)
    out = np.asarray(out, float)
    return np.vstack([out, out * np.array([-1.0, 1.0])])


@pytest.mark.slow
@pytest.mark.parametrize("label", ["paper flexspline", "paper circular spline",
                                   "GA circular spline", "pancake dynamic spline"])
def test_accepted_pin_range_against_brute_force(gears, label):
    """Where pin_dimension stops accepting larger pins, the brute-force pin starts resting
    on a corner (the tip corner or a corner between flank pieces); where it stops accepting
    smaller pins, on the root land / root wall; just inside, on the flank alone."""
    g = gears[label]
    d0 = default_pin_diameter_mm(g)
    d_big = _threshold(g, d0, 4.0 * d0, True)
    d_small = _threshold(g, 0.05 * d0, d0, False)
    flank = [p for p, k in zip(g.right_flank, g.flank_kinds) if k != "root wall"]
    r_root_end = math.hypot(*(flank[-1].end if g.internal else flank[0].start))
    corners = _corners(g)
    if label == "paper circular spline":
        assert len(corners) == 4                 # the tip path meets the conjugate flank
    if g.name == "rigid_gear":
        # the corner is no place for a pin: at d_big the pin rests on it
        assert any(abs(math.hypot(*c) - g.tip_radius_mm) > 1e-3 for c in corners)

    def touches(d):
        _, _, pts = brute_pin_radius(g, d, 1e-4, touching=True)
        r = np.hypot(*pts.T)
        at_corner = bool(np.min(np.hypot(*(pts[:, None] - corners[None]).T)) < 1e-7)
        at_root = bool(np.any(r >= r_root_end - 1e-7) if g.internal
                       else np.any(r <= r_root_end + 1e-7))
        return at_corner, at_root

    # 1 um either side: the contact is then several samples (0.1 um apart) off the corner
    assert touches(d_big + 1e-3) == (True, False)
    assert touches(d_big - 1e-3) == (False, False)
    assert touches(d_small + 1e-3) == (False, False)
    assert touches(d_small - 1e-3) == (False, True)



def test_pin_on_a_corner_of_the_flank(gears):
    """The paper circular spline's flank turns at the joint of its tip-path and conjugate
    pieces; a pin of 1.55 mm rests on that corner (the brute force touches it) and is
    refused, pins of 1.45 and 1.65 mm rest on the flank on either side of it and agree with
    the brute force."""
    g = gears["paper circular spline"]
    corners = _corners(g)
    kink = corners[1]
    with pytest.raises(DesignError, match=r"^shop\.rigid_gear_pin_diameter_mm = 1\.55: the "
                                          r"pin rests on the corner between the tip path"):
        pin_dimension(g, 1.55)
    _, _, pts = brute_pin_radius(g, 1.55, 1e-4, touching=True)
    assert np.min(np.hypot(*(pts - kink).T)) < 1e-7
    for d in (1.45, 1.65):
        R, _, pts = brute_pin_radius(g, d, 1e-4, touching=True)
        assert np.min(np.hypot(*(pts[:, None] - corners[None]).T)) > 1e-4
        assert abs(pin_dimension(g, d).pin_centre_radius_mm - R) < 1e-6


def figures() -> None:
    """Print the figures of every gear: default pin, M, dM/ds, thickness, and the brute
    force at three sampling densities (``python3 tests/test_shop_pins.py``)."""
    gs = build_gears()
    for label, g in gs.items():
        pd = pin_dimension(g)
        print(f"{label}: r_ref = {pd.reference_radius_mm:g} mm, d_p = {pd.pin_diameter_mm:.3f}"
              f" mm (exact {pitch_pin_diameter_mm(g):.6f}), R = {pd.pin_centre_radius_mm:.9f},"
              f" M ({pd.kind}) = {pd.dimension_mm:.9f} mm, contact r = "
              f"{pd.contact_radius_mm:.6f}, dM/ds = {pd.dM_ds:.6f}, s = "
              f"{pd.tooth_thickness_mm:.9f}, e = {pd.space_width_mm:.9f}, chord = "
              f"{pd.chordal_thickness_mm:.9f}, h_c = {pd.chordal_height_mm:.9f}")
        for sp in (2e-4, 1e-4, 5e-5):
            m, delta = _brute_M(g, pd.pin_diameter_mm, sp)
            print(f"    brute force, spacing {sp:g} mm: M = {m:.9f}, M - M_brute = "
                  f"{(pd.dimension_mm - m) * 1e3:+.2e} um, offset {delta:+.1e} rad")


if __name__ == "__main__":
    figures()

"""The rigid gear's section against independent computations.

Independent means: the real conjugate points come straight from hd_cad.model.conjugate.solve (not
from the section builder), the flexspline tooth's swept region is a brute-force shapely
union of hd_cad.model.profile.outline placed with to_frame2 at 4001 angles, the tip path is the
tooth corner placed with to_frame2, and the primitives are sampled from their stored data
(distances by dense sampling and golden-section refinement, as in test_biarc).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon
from shapely.ops import unary_union

from hd_cad.model.conjugate import solve
from hd_cad.design import Design
from hd_cad.errors import HdCadError
from hd_cad.sections.primitives import Arc, Line
from hd_cad.model.kinematics import poses, to_frame2
from hd_cad.model.profile import outline, tooth_geometry
from hd_cad.sections.rigid import RigidGearSpec, flank_tangent_defects, rigid_gear_section
from hd_cad.sections.rigid_flank import CONJUGATE, TIP_PATH
from hd_cad.sections.rigid_sectors import sector_sections
from hd_cad.model.wave import make_wave_generator

from test_biarc import distances, param_fn

TOL = 1e-3
GA_TOOTH = (0.819546, 0.778463, 8.53485, 7.58319e-08, 0.0160044, 1.29678)
#: A tooth whose concave-arc contacts near the root come back below the tip corner's path:
#: its flank is conjugate, tip path, conjugate (from the rigid tip up).
ALT_TOOTH = (0.6764, 0.6528, 7.3556, 0.0432, 0.0257, 1.166)
DESIGNS = {"paper": Design(), "ga": Design().with_tooth(Design().tooth.with_vector(GA_TOOTH)),
           "alt": Design().with_tooth(Design().tooth.with_vector(ALT_TOOTH))}
VALID = DESIGNS


KINDS = ("bspline", "biarc")
N_PHI = 4001


@pytest.fixture(scope="module")
def sols():
    return {name: solve(d) for name, d in VALID.items()}


@pytest.fixture(scope="module")
def sections(sols):
    out = {}
    for name, d in VALID.items():
        for kind in KINDS:
            out[name, kind] = rigid_gear_section(d, RigidGearSpec(flank=kind),
                                                 points=sols[name])
        out[name, "zero"] = rigid_gear_section(d, RigidGearSpec(backlash_mm=0.0),
                                               points=sols[name])
    return out


def _placed(d: Design, phi, n_outline=300, rows=None):
    """The tooth outline (or the outline points ``rows``) placed in frame 2 at ``phi``."""
    g = tooth_geometry(d.gear, d.tooth)
    wave = make_wave_generator(d.gear, d.wave_generator)
    ol = outline(g, n_outline)
    if rows is not None:
        ol = ol[rows(g, ol)]
    p = poses(d.gear, wave, np.asarray(phi)[:, None])
    return np.stack(to_frame2(p, ol[None, :, 0], ol[None, :, 1]), axis=-1), g


@pytest.fixture(scope="module")
def swept():
    """The region the flexspline tooth (with its rim) sweeps over [-pi/2, pi/2]."""
    out = {}
    for name, d in VALID.items():
        placed, _ = _placed(d, np.linspace(-math.pi / 2, math.pi / 2, N_PHI))
        out[name] = unary_union(shapely.polygons(placed))
    return out


def _rot(pts, angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.asarray(pts) @ np.array([[c, s], [-s, c]])


def _backlash_angle(d: Design, backlash_mm: float) -> float:
    return backlash_mm / (d.gear.module_mm * d.gear.z_rigid)


def _sample(items, n=200):
    return np.vstack([param_fn(p)(np.linspace(0.0, 1.0, n)) for p in items])


def _material_near_space0(rs, n=200):
    """Rigid material (outer circle minus the toothed loop) near space 0, as a polygon."""
    loop = _sample(rs.toothed_loop.items, n)
    outer = _sample(rs.section.outer.items, 20000)
    ring = Polygon(outer, [loop])
    return ring.intersection(shapely.box(-2.4, 49.0, 2.4, 52.0))


# --------------------------------------------------------------------------- the loop

@pytest.mark.parametrize("name", DESIGNS)
@pytest.mark.parametrize("kind", KINDS)
def test_closed_loop_with_202_spaces(sections, name, kind):
    rs = sections[name, kind]
    loop = rs.toothed_loop
    assert loop.max_gap() < 1e-9
    assert rs.section.outer.max_gap() < 1e-9
    assert loop.signed_area() > 0                                  # counter-clockwise
    c = loop.counts()
    per = rs.items_per_space
    assert c == {k: 202 * v for k, v in per.items()}
    if kind == "bspline":
        n = len(rs.boundary.pieces)
        assert per == {"Line": 2, "Arc": 2, "BSpline": 2 * n}
    else:
        assert per["BSpline"] == 0 and per["Line"] == 2 and per["Arc"] >= 6
    # 202 root arcs and 202 tip arcs about the axis
    about_axis = [p for p in loop.items
                  if isinstance(p, Arc) and math.hypot(*p.center) < 1e-12]
    root = [p for p in about_axis if abs(p.radius - rs.root_radius_mm) < 1e-12]
    tip = [p for p in about_axis if abs(p.radius - rs.tip_radius_mm) < 1e-12]
    assert len(root) == 202 and len(tip) == 202 and len(about_axis) == 404
    # the root arcs are centred on the spaces' centre lines, 2 pi / 202 apart
    mids = np.sort(np.mod([p.theta0 + p.sweep / 2 - math.pi / 2 for p in root], 2 * math.pi))
    np.testing.assert_allclose(mids, 2 * math.pi * np.arange(202) / 202, atol=1e-12)
    # flanks within the tip and root circles
    pts = _sample(rs.right_flank)
    r = np.hypot(*pts.T)
    assert r.min() >= rs.tip_radius_mm - 1e-9 and r.max() <= rs.root_radius_mm + 1e-9


@pytest.mark.parametrize("name", DESIGNS)
def test_left_flank_mirrors_the_right(sections, name):
    rs = sections[name, "bspline"]
    n = len(rs.right_flank)
    left = rs.space_items[n + 1:2 * n + 1]
    a = _sample(rs.right_flank, 101)
    b = _sample(left, 101)[::-1] * np.array([-1.0, 1.0])
    np.testing.assert_allclose(a, b, atol=1e-12)


# --------------------------------------------------------------------------- deviations

@pytest.mark.parametrize("name", DESIGNS)
@pytest.mark.parametrize("kind", KINDS)
def test_flanks_within_a_micron_of_the_real_conjugate_points(sections, sols, name, kind):
    d, rs, sol = DESIGNS[name], sections[name, kind], sols[name]
    delta = _backlash_angle(d, rs.spec.backlash_mm)
    real = np.column_stack([sol.x2_mm, sol.y2_mm])[sol.real]
    pts = _rot(real, -delta)                       # the right flank opens clockwise
    r = np.hypot(*pts.T)
    if rs.boundary.kinds[0] == TIP_PATH:
        assert np.all(r >= rs.tip_radius_mm)
    pts = pts[r >= rs.tip_radius_mm]               # contacts below the tip circle are cut off
    assert len(pts) > 300
    dev = distances(pts, rs.right_flank)
    assert dev.max() <= TOL
    assert rs.worst_conjugate_deviation_mm <= TOL
    # every point the builder fitted (inserted and tip-path points too)
    mine = distances(rs.flank_points, rs.right_flank)
    assert mine.max() <= TOL
    assert rs.worst_deviation_mm == pytest.approx(mine.max(), abs=1e-7)
    assert rs.worst_conjugate_deviation_mm >= dev.max() - 1e-7


@pytest.mark.parametrize("name", DESIGNS)
@pytest.mark.parametrize("kind", KINDS)
def test_tip_path_within_a_micron(sections, name, kind):
    """Where the flank is not a contact it is the path of the tooth's tip corner A."""
    d, rs = DESIGNS[name], sections[name, kind]
    g = tooth_geometry(d.gear, d.tooth)
    wave = make_wave_generator(d.gear, d.wave_generator)
    phi = np.linspace(0.3, math.pi / 2, 20001)                 # the exit side
    p = poses(d.gear, wave, phi)
    A = _rot(np.column_stack(to_frame2(p, float(g.x_A), float(g.y_tip))),
             -_backlash_angle(d, rs.spec.backlash_mm))
    r = np.hypot(*A.T)
    b = rs.boundary
    assert b.kinds[-1] == CONJUGATE
    for piece, kind_ in zip(b.pieces, b.kinds):
        if kind_ != TIP_PATH:
            continue
        rp = np.hypot(*piece.T)
        band = (r >= rp.min()) & (r <= rp.max())
        assert band.sum() > 20
        assert distances(A[band], rs.right_flank).max() <= TOL


def test_pieces_folds_and_junctions(sections):
    """At the GA tooth the AB roots fold (branches 1 and 2 meet between two samples): the
    builder fills the gap; its lowest contact is A itself, so the tip path joins with G1.
    At the paper's tooth the tip path meets the concave arc's contacts at a corner. The
    third tooth's flank alternates: contacts near the root D, tip path, contacts."""
    paper, ga = (sections[n, "bspline"].boundary for n in ("paper", "ga"))
    alt = sections["alt", "bspline"].boundary
    assert paper.kinds == ga.kinds == (TIP_PATH, CONJUGATE)
    assert alt.kinds == (CONJUGATE, TIP_PATH, CONJUGATE)
    assert ga.n_inserted > 0 and paper.n_inserted == 0
    for b in (ga, paper, alt):
        steps = np.hypot(*np.diff(b.points, axis=0).T)
        assert steps.max() <= 1.5 * np.median(steps)
        assert b.tip_path_cut_mm <= 1e-5 and b.root_wall_margin_rad >= 0
        for lo, hi in zip(b.pieces, b.pieces[1:]):
            assert np.array_equal(lo[-1], hi[0])
    assert ga.junction_angles_deg == (0.0,) and paper.junction_angles_deg[0] > 1.0
    d_ga = flank_tangent_defects(sections["ga", "bspline"])
    assert d_ga[0] < 1e-9                                  # tip path -> conjugate flank
    d_paper = flank_tangent_defects(sections["paper", "bspline"])
    assert d_paper[0] == pytest.approx(math.sin(math.radians(paper.junction_angles_deg[0])),
                                       abs=1e-6)
    assert sections["alt", "bspline"].items_per_space["BSpline"] == 6


# --------------------------------------------------------------------------- area

@pytest.mark.parametrize("kind", KINDS)
def test_area_matches_sampled_polygon(sections, kind):
    """Section.area() against shapely polygons of the sampled loops (and the mounting
    holes' circles) at n and 2n points per primitive; the chord error falls as 1/n^2, so the
    Richardson value A_2n + (A_2n - A_n)/3 must be much closer to the exact area than A_n
    is."""
    rs = sections["paper", kind]
    exact = rs.section.area()
    assert len(rs.section.holes) == 1 + rs.spec.mounting_holes

    def poly_area(n):
        circles = []
        for c in rs.section.holes[1:]:
            th = np.linspace(0.0, 2 * math.pi, 4 * n, endpoint=False)
            circles.append(np.column_stack([c.center[0] + c.radius * np.cos(th),
                                            c.center[1] + c.radius * np.sin(th)]))
        return Polygon(_sample(rs.section.outer.items, 100 * n),
                       [_sample(rs.toothed_loop.items, n)] + circles).area

    a1, a2 = poly_area(64), poly_area(128)
    rich = a2 + (a2 - a1) / 3.0
    assert abs(exact - a1) < 1e-3 * exact
    assert abs(exact - rich) < 1e-6 + 0.02 * abs(exact - a1)
    r_out = rs.outer_radius_mm
    holes = rs.spec.mounting_holes * math.pi * (rs.spec.mounting_hole_diameter_mm / 2) ** 2
    assert exact < math.pi * (r_out**2 - rs.tip_radius_mm**2) - holes
    assert exact > math.pi * (r_out**2 - rs.root_radius_mm**2) - holes


# --------------------------------------------------------------------------- interference

@pytest.mark.parametrize("name", DESIGNS)
def test_no_interference_with_backlash(sections, swept, name):
    rs = sections[name, "bspline"]
    mat = _material_near_space0(rs)
    union = swept[name]
    assert union.intersection(mat).area == 0.0
    gap = union.distance(mat)
    # the normal clearance is about backlash r / (2 R2) times the sine of the flank's angle
    # to the radius: a few microns, never more than backlash / 2
    assert 1e-3 < gap <= rs.spec.backlash_mm / 2.0
    rs2 = sections[name, "biarc"]
    mat2 = _material_near_space0(rs2)
    assert union.intersection(mat2).area == 0.0 and union.distance(mat2) > 1e-3


@pytest.mark.parametrize("name", DESIGNS)
def test_zero_backlash_flank_is_the_swept_boundary(sections, swept, name):
    """Without backlash the flank lies on the boundary of the swept region: not inside it by
    more than the fit tolerance, nor outside by more than the tolerance plus the sampling's
    chord error; from the tip circle up to the root wall."""
    rs = sections[name, "zero"]
    union = swept[name]
    flank = [p for p in rs.right_flank if not isinstance(p, Line)]
    pts = _sample(flank, 400)
    dist = shapely.distance(union.boundary, shapely.points(pts))
    assert dist.max() <= TOL + 2e-4
    mat = _material_near_space0(rs, 400)
    inter = union.intersection(mat).area
    length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
    # the window holds the flanks of three spaces, each covered at most TOL deep
    assert inter <= TOL * 2 * length * 3


def test_tip_circle_clears_the_flexspline_root(sections):
    """At phi = 0 the flexspline is pushed furthest out: its root land (of the tooth in the
    space and of its neighbours) stays the tip clearance below the rigid tip circle; over
    the whole cycle its outermost radius is exactly the clearance below."""
    for name, d in VALID.items():
        rs = sections[name, "bspline"]
        z1 = d.gear.z_flexspline
        def land(g, ol):                                 # root land points
            return np.isclose(ol[:, 1], float(g.y_root))

        def top(g, ol):                                  # tip land points
            return np.isclose(ol[:, 1], float(g.y_tip))

        at0, _ = _placed(d, np.array([-2 * math.pi / z1, 0.0, 2 * math.pi / z1]), rows=land)
        r0 = np.hypot(*at0.reshape(-1, 2).T).max()
        assert rs.tip_radius_mm - r0 >= rs.spec.tip_clearance_mm - 1e-12
        cycle = np.linspace(-math.pi / 2, math.pi / 2, 20001)
        r_all = np.hypot(*_placed(d, cycle, rows=land)[0].reshape(-1, 2).T).max()
        assert rs.tip_radius_mm - r_all == pytest.approx(rs.spec.tip_clearance_mm, abs=1e-7)
        r_tip = np.hypot(*_placed(d, cycle, rows=top)[0].reshape(-1, 2).T).max()
        assert rs.root_radius_mm - r_tip == pytest.approx(rs.spec.root_clearance_mm, abs=1e-7)


def test_backlash_opens_the_space_on_the_pitch_circle(sections):
    """The space width on the pitch circle m z2 / 2 grows by the backlash, and the backlash
    flank points are the zero-backlash ones rotated by backlash / (2 R2)."""
    d = DESIGNS["paper"]
    R2 = d.gear.rigid_pitch_radius_mm
    widths = []
    for key in ("zero", "bspline"):
        rs = sections["paper", key]
        pts = _sample(rs.right_flank[:-1], 4000)
        r = np.hypot(*pts.T)
        ang = np.arctan2(pts[:, 0], pts[:, 1])
        o = np.argsort(r)
        widths.append(2 * R2 * float(np.interp(R2, r[o], ang[o])))
    assert widths[1] - widths[0] == pytest.approx(0.02, abs=1e-6)
    a, b = sections["paper", "zero"], sections["paper", "bspline"]
    np.testing.assert_allclose(_rot(a.flank_points, -b.backlash_rad), b.flank_points,
                               atol=1e-12)


# --------------------------------------------------------------------------- spec, sectors

def test_spec_errors(sols):
    d = DESIGNS["paper"]
    for bad in (RigidGearSpec(flank="nurbs"), RigidGearSpec(backlash_mm=-0.01),
                RigidGearSpec(tolerance_mm=0.0), RigidGearSpec(outer_diameter_mm=100.0),
                RigidGearSpec(tip_clearance_mm=2.0)):
        with pytest.raises(HdCadError):
            rigid_gear_section(d, bad, points=sols["paper"])


def test_outer_diameter(sections, sols):
    """Without mounting holes the outer diameter is m (z2 + 10); m (z2 + 10) = 106 mm cannot
    hold the default 3.4 mm holes midway between the root circle and the outside with
    0.5 mm walls and the 0.3 mm chamfer, so the default is the smallest whole number of mm
    that can: root diameter + 2 (3.4 + 2 x 0.5 + 2 x 0.3) = 111.9 -> 112 mm."""
    plain = rigid_gear_section(DESIGNS["paper"], RigidGearSpec(mounting_holes=0),
                               points=sols["paper"])
    assert plain.outer_radius_mm == pytest.approx(0.5 * (202 + 10) / 2)
    rs = sections["paper", "bspline"]
    need = 2 * (rs.root_radius_mm + 3.4 + 2 * 0.5 + 2 * 0.3)
    assert 111.0 < need < 112.0
    assert rs.outer_radius_mm == 56.0
    big = rigid_gear_section(DESIGNS["paper"], RigidGearSpec(outer_diameter_mm=130.0),
                             points=sols["paper"])
    assert big.section.area() - rs.section.area() == pytest.approx(
        math.pi * (65.0**2 - rs.outer_radius_mm**2), rel=1e-12)


def test_sectors_add_up(sections):
    rs = sections["paper", "biarc"]
    secs = sector_sections(rs, 20)
    assert len(secs) == 20
    assert sum(s.area() for s in secs) == pytest.approx(rs.section.area(), abs=1e-9)
    for s in secs:
        assert s.outer.max_gap() < 1e-9 and s.outer.signed_area() > 0
    spaces = [sum(isinstance(p, Arc) and math.hypot(*p.center) < 1e-12
                  and abs(p.radius - rs.root_radius_mm) < 1e-12 for p in s.outer.items)
              for s in secs]
    assert sum(spaces) == 202 and set(spaces) == {10, 11}
    with pytest.raises(HdCadError):
        sector_sections(rs, 0)

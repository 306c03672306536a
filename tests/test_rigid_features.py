"""The rigid gear's mounting holes and outer chamfers (the ``[rigid_gear]`` table).

Checked against computations that do not share the builder's code: shapely polygons of the
sampled loops and circles, the holes' placement rule written out here, the kernel's faces
(cylinders of the hole radius at the hole centres, 45-degree cones at the outer edges) and
the chamfer's volume by Pappus, 2 (c^2 / 2) 2 pi (R - c / 3).
"""

from __future__ import annotations

import json
import math
from collections import Counter
from dataclasses import replace

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, Polygon

from hd_cad.io.design_file import default_design_path, load_default_design
from hd_cad.model.conjugate import solve
from hd_cad.errors import HdCadError
from hd_cad.sections.primitives import Circle, Loop
from hd_cad.sections.rigid import RigidGearSpec, rigid_gear_section
from hd_cad.sections.rigid_blank import (
    MIN_WALL_MM,
    chamfer_volume_mm3,
    outer_radius_mm,
    root_radius_mm,
)
from hd_cad.sections.rigid_sectors import sector_sections

from test_biarc import param_fn

DESIGN = load_default_design()
WIDTH = DESIGN.gear.face_width_mm
SPEC = DESIGN.rigid_gear                   # the defaults: 12 holes of 3.4 mm, 0.3 mm chamfer
PLAIN = RigidGearSpec(mounting_holes=0, chamfer_mm=0.0)


def pappus(c: float, r: float) -> float:
    return 2.0 * (c * c / 2.0) * 2.0 * math.pi * (r - c / 3.0)


def rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


@pytest.fixture(scope="module")
def sol():
    return solve(DESIGN)


@pytest.fixture(scope="module")
def rs(sol):
    return rigid_gear_section(DESIGN, SPEC, points=sol)


@pytest.fixture(scope="module")
def plain(sol):
    return rigid_gear_section(DESIGN, PLAIN, points=sol)


def _sample(items, n):
    return np.vstack([param_fn(p)(np.linspace(0.0, 1.0, n)) for p in items])


def _circle_pts(c: Circle, n: int) -> np.ndarray:
    th = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return np.column_stack([c.center[0] + c.radius * np.cos(th),
                            c.center[1] + c.radius * np.sin(th)])


# --------------------------------------------------------------------------- the section

def test_holes_are_circles_on_the_mounting_circle(rs):
    holes = rs.section.holes[1:]
    assert isinstance(rs.section.holes[0], Loop) and rs.section.holes[0] is rs.toothed_loop
    assert len(holes) == SPEC.mounting_holes == 12 and holes == rs.mounting_holes
    assert all(isinstance(h, Circle) for h in holes)
    r_m = 0.5 * (rs.root_radius_mm + rs.outer_radius_mm)      # 0: midway
    assert rs.mounting_radius_mm == pytest.approx(r_m, abs=1e-12)
    for j, h in enumerate(holes):
        assert h.radius == SPEC.mounting_hole_diameter_mm / 2
        a = math.pi / 2 + 2 * math.pi * j / 12                  # hole 0 on +Y
        assert h.center == pytest.approx((r_m * math.cos(a), r_m * math.sin(a)), abs=1e-12)
    # the walls: to the root circle, to the chamfer's inner edge, between neighbours
    r_h = holes[0].radius
    assert r_m - r_h - rs.root_radius_mm >= MIN_WALL_MM
    assert rs.outer_radius_mm - SPEC.chamfer_mm - (r_m + r_h) >= MIN_WALL_MM
    assert math.dist(holes[0].center, holes[1].center) - 2 * r_h >= MIN_WALL_MM
    # and the holes lie in the material: clear of the flexspline-side loop by the wall
    loop = shapely.LinearRing(_sample(rs.toothed_loop.items, 16))
    outside = shapely.LinearRing(_sample(rs.section.outer.items, 4000))
    for h in holes:
        assert loop.distance(Point(h.center)) >= r_h + MIN_WALL_MM - 1e-6
        assert outside.distance(Point(h.center)) >= r_h + MIN_WALL_MM - 1e-6


def test_section_area_is_the_polygon_less_the_circles(sol, rs, plain):
    """Shapely polygons of the sampled outer loop, toothed loop and hole circles at n and 2n
    points; the chord error falls as 1/n^2 (Richardson), and without the holes (same
    outer diameter) the area grows by exactly 12 pi r^2."""
    exact = rs.section.area()

    def poly_area(n):
        rings = [_sample(rs.toothed_loop.items, n)]
        rings += [_circle_pts(h, 8 * n) for h in rs.mounting_holes]
        return Polygon(_sample(rs.section.outer.items, 100 * n), rings).area

    a1, a2 = poly_area(32), poly_area(64)
    rich = a2 + (a2 - a1) / 3.0
    assert abs(exact - a1) < 1e-3 * exact
    assert abs(exact - rich) < 1e-6 + 0.02 * abs(exact - a1)
    same_outside = rigid_gear_section(DESIGN, replace(PLAIN, outer_diameter_mm=112.0),
                                      points=sol)
    r_h = SPEC.mounting_hole_diameter_mm / 2
    assert same_outside.section.area() - exact == pytest.approx(12 * math.pi * r_h**2,
                                                                rel=1e-12)
    assert plain.section.holes == (plain.toothed_loop,) and plain.outer_radius_mm == 53.0


@pytest.mark.parametrize("n_sectors", [1, 2, 7, 20, 40])
def test_each_hole_lies_wholly_inside_one_sector(rs, n_sectors):
    secs = sector_sections(rs, n_sectors)
    assert sum(s.area() for s in secs) == pytest.approx(rs.section.area(), abs=1e-8)
    owner = Counter()
    def dense(items):      # the outer arcs densely (their chords would cut the holes)
        return np.vstack([param_fn(p)(np.linspace(0.0, 1.0, 4000 if getattr(
            p, "radius", 0.0) == rs.outer_radius_mm else 8)) for p in items])

    polys = [Polygon(dense(s.outer.items)) for s in secs]
    for k, (s, poly) in enumerate(zip(secs, polys)):
        assert all(isinstance(h, Circle) for h in s.holes)
        for h in s.holes:
            j = rs.mounting_holes.index(h)
            owner[j] += 1
            disc = Point(h.center).buffer(h.radius + MIN_WALL_MM - 1e-3, 256)
            assert poly.contains(disc), (k, j)
            for other in polys[:k] + polys[k + 1:]:
                assert not other.intersects(Point(h.center).buffer(h.radius, 64))
    assert owner == Counter(range(12))
    if n_sectors == 20:      # the cuts moved by a tooth, the sectors still 10 or 11 teeth
        sizes = [sum(type(p).__name__ == "Arc" and p.radius == rs.root_radius_mm
                     for p in s.outer.items) for s in secs]
        assert sum(sizes) == 202 and set(sizes) == {10, 11}


def test_too_many_sectors_for_the_holes(rs, plain):
    with pytest.raises(HdCadError, match=r"n_sectors = 202: .*mounting holes"):
        sector_sections(rs, 202)
    assert len(sector_sections(plain, 202)) == 202          # without holes: any count


# --------------------------------------------------------------------------- bad values

BAD = [
    (dict(outer_diameter_mm=106.0), r"rigid_gear\.mounting_hole_diameter_mm = 3\.4: "),
    (dict(outer_diameter_mm=112.0, mounting_hole_diameter_mm=4.5),
     r"rigid_gear\.mounting_hole_diameter_mm = 4\.5: "),
    (dict(outer_diameter_mm=112.0, mounting_circle_diameter_mm=103.0),
     r"rigid_gear\.mounting_hole_diameter_mm = 3\.4: .*103\.0000 mm"),
    (dict(mounting_circle_diameter_mm=101.0), r"rigid_gear\.mounting_circle_diameter_mm = 101"),
    (dict(mounting_holes=100), r"rigid_gear\.mounting_holes = 100: .*at most \d+ fit"),
    (dict(mounting_holes=0, chamfer_mm=2.0),
     r"rigid_gear\.chamfer_mm = 2\.0: larger than the ring"),
    (dict(outer_diameter_mm=112.0, chamfer_mm=1.0), r"rigid_gear\.chamfer_mm = 1\.0: .*holes"),
    (dict(outer_diameter_mm=140.0, chamfer_mm=8.0),
     r"rigid_gear\.chamfer_mm = 8\.0: .*face width"),
    (dict(chamfer_mm=-0.1), r"rigid_gear\.chamfer_mm = -0\.1"),
    (dict(mounting_holes=-1), r"rigid_gear\.mounting_holes = -1"),
    (dict(mounting_holes=2.5), r"rigid_gear\.mounting_holes = 2\.5"),
    (dict(mounting_hole_diameter_mm=0.0), r"rigid_gear\.mounting_hole_diameter_mm = 0\.0"),
    (dict(mounting_circle_diameter_mm=math.nan), r"rigid_gear\.mounting_circle_diameter_mm"),
]


@pytest.mark.parametrize("changes, message", BAD, ids=[str(c) for c, _ in BAD])
def test_bad_values_name_the_key(sol, changes, message):
    with pytest.raises(HdCadError, match=message):
        rigid_gear_section(DESIGN, replace(SPEC, **changes), points=sol)


def test_without_an_outer_diameter_the_ring_grows_to_hold_the_holes(sol, rs):
    """m (z2 + 10) = 106 mm cannot hold the default holes: the smallest whole mm that can."""
    assert rs.outer_radius_mm == 56.0
    big = rigid_gear_section(DESIGN, replace(SPEC, mounting_hole_diameter_mm=4.5), points=sol)
    need = big.root_radius_mm + 4.5 + 2 * MIN_WALL_MM + 2 * SPEC.chamfer_mm
    assert big.outer_radius_mm == math.ceil(2 * need) / 2
    r_m, r_h = big.mounting_radius_mm, 4.5 / 2
    assert big.outer_radius_mm - SPEC.chamfer_mm - r_m - r_h >= MIN_WALL_MM
    assert r_m - r_h - big.root_radius_mm >= MIN_WALL_MM


def test_chamfer_volume_without_the_kernel(rs, plain):
    assert rs.chamfer_volume_mm3 == pytest.approx(pappus(0.3, 56.0), rel=1e-15)
    assert chamfer_volume_mm3(DESIGN) == rs.chamfer_volume_mm3
    assert plain.chamfer_volume_mm3 == 0.0
    assert root_radius_mm(DESIGN) == rs.root_radius_mm      # no solve, the same circle
    assert outer_radius_mm(DESIGN) == rs.outer_radius_mm == 56.0
    from hd_cad.sections.volumes import expected_volume_mm3
    area = rs.section.area()
    assert expected_volume_mm3(DESIGN, "rigid_gear", area) == pytest.approx(
        area * WIDTH - pappus(0.3, 56.0), rel=1e-14)
    odd = replace(DESIGN, rigid_gear=replace(SPEC, chamfer_mm=0.5, outer_diameter_mm=120.0))
    assert expected_volume_mm3(odd, "rigid_gear", area) == pytest.approx(
        area * WIDTH - pappus(0.5, 60.0), rel=1e-14)


# --------------------------------------------------------------------------- the solid

@pytest.fixture(scope="module")
def solids(rs, plain):
    pytest.importorskip("build123d")
    from hd_cad.cad.parts import rigid_gear_solid
    return {"default": rigid_gear_solid(DESIGN, section=rs),
            "plain": rigid_gear_solid(DESIGN, section=plain)}


def _surfaces(shape):
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():
        yield BRepAdaptor_Surface(TopoDS.Face_s(exp.Current()))
        exp.Next()


def test_default_solid_is_one_valid_solid_of_the_exact_volume(rs, solids):
    from hd_cad.cad import inspect, kernel
    solid = solids["default"]
    inspect.check_valid(solid.wrapped, "rigid gear")
    assert len(kernel.solids(solid.wrapped)) == 1 and solid.label == "rigid_gear"
    expected = rs.section.area() * WIDTH - pappus(0.3, rs.outer_radius_mm)
    assert rel(inspect.volume(solid.wrapped), expected) < 1e-6
    bb = solid.bounding_box()
    assert bb.max.X == pytest.approx(56.0, abs=1e-6) and bb.max.Z == pytest.approx(WIDTH)


def test_the_holes_are_cylinders_through_the_solid(rs, solids):
    from OCP.GeomAbs import GeomAbs_SurfaceType
    r_h = SPEC.mounting_hole_diameter_mm / 2
    centres = []
    for s in _surfaces(solids["default"].wrapped):
        if s.GetType() == GeomAbs_SurfaceType.GeomAbs_Cylinder:
            cyl = s.Cylinder()
            if abs(cyl.Radius() - r_h) < 1e-9:
                assert abs(abs(cyl.Axis().Direction().Z()) - 1.0) < 1e-12
                centres.append((cyl.Location().X(), cyl.Location().Y()))
    assert len(centres) == 12
    for h in rs.mounting_holes:
        assert min(math.dist(h.center, c) for c in centres) < 1e-9


def test_the_chamfer_adds_one_cone_per_sector_and_end_and_keeps_the_end_faces(sol, solids):
    from OCP.GeomAbs import GeomAbs_SurfaceType

    from hd_cad.cad import inspect
    from hd_cad.cad.parts import ring_solid
    with_c = solids["default"].wrapped
    cones = [s.Cone() for s in _surfaces(with_c)
             if s.GetType() == GeomAbs_SurfaceType.GeomAbs_Cone]
    assert len(cones) == 2 * 20
    assert all(abs(abs(c.SemiAngle()) - math.pi / 4) < 1e-12 for c in cones)
    # the same sectors without the chamfer: every face kept, the end faces not merged
    rs = rigid_gear_section(DESIGN, replace(SPEC, chamfer_mm=0.0, outer_diameter_mm=112.0),
                            points=sol)
    bare = ring_solid(sector_sections(rs, 20), WIDTH, name="bare").wrapped
    ends = [Counter(round(abs(nz), 9) for k, _, nz in inspect.face_kinds(s) if k == "plane")[1.0]
            for s in (bare, with_c)]
    assert ends == [2 * 20, 2 * 20]
    assert len(inspect.face_kinds(with_c)) == len(inspect.face_kinds(bare)) + 40
    v_bare, v_c = inspect.volume(bare), inspect.volume(with_c)
    assert rel(v_bare, rs.section.area() * WIDTH) < 1e-9
    assert rel(v_bare - v_c, pappus(0.3, 56.0)) < 1e-6


@pytest.mark.slow
def test_one_sector_solid_with_holes_and_chamfer(rs):
    pytest.importorskip("build123d")
    from hd_cad.cad import inspect
    from hd_cad.cad.parts import rigid_gear_solid
    one = rigid_gear_solid(DESIGN, section=rs, n_sectors=1)
    inspect.check_valid(one.wrapped, "rigid gear, one sector")
    expected = rs.section.area() * WIDTH - rs.chamfer_volume_mm3
    assert rel(inspect.volume(one.wrapped), expected) < 1e-6


def test_no_holes_no_chamfer_is_the_previous_solid(plain, solids):
    """Chamfer 0 and 0 holes: the ring of the outer diameter m (z2 + 10) with the toothed
    loop as its only hole, as before the features (1696 faces: 20 sectors)."""
    from hd_cad.cad import inspect
    solid = solids["plain"].wrapped
    inspect.check_valid(solid, "plain rigid gear")
    assert rel(inspect.volume(solid), plain.section.area() * WIDTH) < 1e-9
    assert len(inspect.face_kinds(solid)) == 1696
    # the holes and the larger outside change the volume by exactly their areas
    default = solids["default"].wrapped
    r_h = SPEC.mounting_hole_diameter_mm / 2
    delta = (math.pi * (56.0**2 - 53.0**2) - 12 * math.pi * r_h**2) * WIDTH - pappus(0.3, 56.0)
    assert rel(inspect.volume(default) - inspect.volume(solid), delta) < 1e-6


# --------------------------------------------------------------------------- hd-cad build

@pytest.mark.slow
def test_build_keeps_the_rigid_gear_volume_exact(tmp_path):
    pytest.importorskip("build123d")
    from hd_cad.cad import inspect, kernel
    from hd_cad.cad.export import import_step
    from hd_cad.cli.main import main
    out = tmp_path / "parts"
    assert main(["build", str(default_design_path()), "--out", str(out), "--parts",
                 "rigid_gear", "--formats", "step"]) == 0
    info = json.loads((out / "build.json").read_text())["parts"]["rigid_gear"]
    assert abs(info["volume_rel_error"]) < 1e-6
    assert info["outer_radius_mm"] == 56.0
    back = kernel.solids(import_step(out / "rigid_gear.step").wrapped)
    assert len(back) == 1
    assert rel(inspect.volume(back[0]), info["volume_mm3"]) < 1e-6
    assert len(inspect.face_kinds(back[0])) == 1696 + 12 + 40      # + holes and cones

"""Coning compensation of cup and hat flexsplines (hd_cad.sections.coning,
hd_cad.check.compensation, hd_cad.sections.rigid_envelope, hd_cad.cad.loft,
hd_cad.check.coning).

The independent checks: the envelope against the sections' flanks interpolated on a dense
grid of radii; the compensated parts against the full 2D check at more sections than the
compensation was designed at; the lofted ring's volume against Simpson on exact section
areas and its slices against the exact sections between the stations; the 3D engine
against the 2D one at every section.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from hd_cad.check.deformation import section_coefficient
from hd_cad.design import Design, FlexsplineSpec
from hd_cad.model.profile import half_thickness_mm, tooth_geometry
from hd_cad.check import compensation
from hd_cad.sections import coning
from hd_cad.sections.rigid_flank import _polar, flank_boundary

PAPER = Design()


def cup(method: str, **flex) -> Design:
    return replace(PAPER, flexspline=FlexsplineSpec(kind="cup", coning_compensation=method,
                                                    **flex))


# ---------------------------------------------------------------- pure numbers


@pytest.mark.parametrize("kdef", ["slot/tooth", "tooth/slot"])
def test_K_from_half_thickness_inverts_the_profile(kdef):
    for K in (1.1, 1.18, 1.3):
        x = half_thickness_mm(0.5, K, kdef)
        assert coning.K_from_half_thickness(0.5, x, kdef) == pytest.approx(K, rel=1e-13)


def test_stations_hold_both_faces_and_the_reference():
    assert list(coning.stations_mm(cup("axial"))) == [0.0, 7.5, 15.0]
    assert len(coning.stations_mm(cup("rigid"))) == 9
    d = replace(cup("rigid", compensation_stations=4),
                check=replace(PAPER.check, reference_z_mm=6.0))
    assert list(coning.stations_mm(d)) == pytest.approx([0.0, 5.0, 6.0, 10.0, 15.0])


def test_only_coning_flexsplines_are_compensated():
    assert coning.compensates(PAPER) == "none"                       # a ring
    assert coning.compensates(cup("rigid")) == "rigid"
    flat = replace(cup("axial"), check=replace(PAPER.check, coning="none"))
    assert coning.compensates(flat) == "none"
    assert compensation.tooth_at(cup("rigid"), 0.0) == PAPER.tooth


def test_radial_shift_lowers_the_tooth_towards_both_ends():
    d = cup("axial")
    m = d.gear.module_mm
    for z in (0.0, 3.0, 7.5, 12.0, 15.0):
        dk = section_coefficient(d, z) - d.wave_generator.deformation_coefficient
        assert coning.radial_shift_mm(d, z) == pytest.approx(-abs(dk) * m, abs=1e-15)
    assert coning.radial_shift_mm(d, 7.5) == 0.0


def test_a_shifted_tooth_moves_every_point_but_the_bore():
    g0 = tooth_geometry(PAPER.gear, PAPER.tooth)
    g1 = tooth_geometry(PAPER.gear, replace(PAPER.tooth, radial_shift_mm=-0.03))
    for name in ("y_Oa", "y_Of", "y_tip", "y_pitch", "y_root"):
        assert float(getattr(g1, name)) == pytest.approx(float(getattr(g0, name)) - 0.03,
                                                         abs=1e-15)
    for name in ("x_Oa", "x_Of", "x_A", "x_D", "alpha_a", "alpha_f", "l3"):
        assert float(getattr(g1, name)) == float(getattr(g0, name))
    assert g1.y_bore == g0.y_bore


# ---------------------------------------------------------------- the envelope


def _station(k: float, tooth=None):
    d = replace(PAPER, wave_generator=replace(PAPER.wave_generator, deformation_coefficient=k))
    return flank_boundary(d if tooth is None else d.with_tooth(tooth))


def test_envelope_is_the_outermost_of_the_sections_flanks():
    from hd_cad.sections.rigid_envelope import envelope_boundary
    fbs = [_station(0.9), _station(1.0), _station(1.1)]
    env = envelope_boundary(fbs)
    r_e, a_e = _polar(env.points)
    assert env.tip_radius_mm == max(f.tip_radius_mm for f in fbs)
    assert env.root_radius_mm == max(f.root_radius_mm for f in fbs)
    assert r_e[0] == pytest.approx(env.tip_radius_mm, abs=1e-12)
    # brute force: every section's flank (its root wall held flat above it) at dense radii
    grid = np.linspace(r_e[0], r_e[-1], 20001)
    each = np.array([np.interp(grid, *_polar(f.points)) for f in fbs])
    outer = each.max(axis=0)
    got = np.interp(grid, r_e, a_e)
    assert np.max(np.abs(got - outer) * grid) < 1e-9       # mm along the circle
    # above the envelope's end the flank is a root wall: no section reaches past it
    assert np.all(np.array([_polar(f.points)[1][-1] for f in fbs]) <= a_e[-1] + 1e-12)
    # the sections at both ends share the flank: the envelope has a corner between them
    assert len(env.junction_angles_deg) >= 1 and len(env.pieces) >= 2
    for p in env.pieces:
        assert len(p) >= 2


def test_envelope_of_one_section_is_that_section():
    from hd_cad.sections.rigid_envelope import envelope_boundary
    fb = _station(1.0)
    assert envelope_boundary([fb]) is fb
    env = envelope_boundary([fb, fb])
    assert np.allclose(env.points, fb.points, atol=1e-12, rtol=0)


# ---------------------------------------------------------------- the check


def _least_by_section(d: Design, n_sections: int):
    from hd_cad.sections.rigid import rigid_gear_section
    r = compensation.check_sections(d, rigid_gear_section(d), n_sections=n_sections,
                                    areas=False)
    return r.z_mm, r.min_clearance_mm.min(axis=0)


@pytest.mark.slow
def test_the_uncompensated_cup_fails_at_both_ends():
    z, least = _least_by_section(cup("none"), 9)
    assert least[0] < -0.03 and least[-1] < -0.025          # 34.5 and 29.4 um deep
    assert least[4] == pytest.approx(5.75e-3, abs=1e-5)     # the reference section passes


@pytest.mark.slow
@pytest.mark.parametrize("method", ["rigid", "axial"])
def test_the_compensated_cup_passes_at_every_section(method):
    """Designed at 9 (rigid) or 3 (axial) stations, checked at 9 and between them at 17;
    every section keeps at least the reference section's clearance less 0.1 um."""
    d = cup(method)
    for n in (9, 17):
        z, least = _least_by_section(d, n)
        assert np.all(least > 5.65e-3), (method, n, least)


@pytest.mark.slow
def test_the_axial_compensation_sizes_every_station_to_the_reference():
    comp = compensation.compensation(cup("axial"))
    assert comp.target_clearance_mm == pytest.approx(5.75e-3, abs=1e-5)
    assert all(c >= comp.target_clearance_mm - compensation.CLEARANCE_TOLERANCE_MM
               for c in comp.station_clearance_mm)
    assert comp.x_p_mm[1] == half_thickness_mm(0.5, PAPER.tooth.K)   # the reference


@pytest.mark.slow
def test_the_hat_drive_passes_the_check():
    """The hat (k = 0.824 .. 1.176 along the face) with the default compensation: the
    whole check (2D at 9 sections, 3D at 4 angles on the lofted solid) passes."""
    from hd_cad.check.run import check
    d = replace(PAPER, flexspline=FlexsplineSpec(kind="hat"),
                check=replace(PAPER.check, angles_3d=4, sections=9))
    assert d.flexspline.coning_compensation == "axial"
    r = check(d)
    assert r.passed, r.worst
    assert np.all(r.check_2d.min_clearance_mm.min(axis=0) > 5.65e-3)
    assert np.all(r.check_3d.overlap_volume_mm3 == 0.0)
    z, least = _least_by_section(replace(d, flexspline=replace(d.flexspline,
                                                               coning_compensation="none")), 3)
    assert least[0] < 0.0 and least[-1] < 0.0


@pytest.mark.slow
def test_2d_and_3d_agree_at_every_section():
    """9 sections, 4 angles: the 3D engine's depth in each section's plane equals the 2D
    penetration within the mesh tolerance, for the failing and the compensated cups."""
    from hd_cad.check.run import check
    for method in ("none", "rigid", "axial"):
        d = replace(cup(method), check=replace(PAPER.check, angles=360, angles_3d=4,
                                               sections=9))
        r = check(d)
        idx = np.round(r.check_3d.theta_deg / (180.0 / 360)).astype(int)
        pen2 = r.check_2d.penetration_mm[idx]
        assert np.all(np.abs(r.check_3d.section_depth_rigid_mm - pen2)
                      < d.check.mesh_tolerance_mm)
        if method != "none":
            assert r.passed and np.all(r.check_3d.overlap_volume_mm3 == 0.0)
        else:
            assert np.all(r.check_3d.section_depth_rigid_mm[:, [0, -1]].max(axis=0) > 0.01)


# ---------------------------------------------------------------- the solid



@pytest.mark.slow
def test_the_lofted_cup_has_the_exact_volume_and_sections():
    """Kernel volume against Simpson on the exact sections; thin slabs of the solid
    between the stations (kernel booleans; a slab centred on z holds A(z) h + O(h^3))
    against the exact section there: x_p and the shift are linear in z, so each section
    between the stations is again an exact DCA tooth."""
    pytest.importorskip("build123d")
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Common
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    from OCP.gp import gp_Pnt
    from hd_cad.cad import inspect
    from hd_cad.cad.parts import flexspline_solid
    from hd_cad.sections.cup import cup_volume_mm3
    from hd_cad.sections.flexspline import ring_section

    d = cup("axial")
    solid = flexspline_solid(d)
    inspect.check_valid(solid.wrapped, "axial cup")
    expected = compensation.ring_volume_mm3(d) + cup_volume_mm3(d)
    assert abs(inspect.volume(solid.wrapped) / expected - 1.0) < 1e-9
    h = 0.02
    for z in (1.3, 9.9, 14.2):
        tooth = compensation.tooth_at(d, z)
        exact = ring_section(d.gear, tooth_geometry(d.gear, tooth)).area()
        box = BRepPrimAPI_MakeBox(gp_Pnt(-60.0, -60.0, z - h / 2), 120.0, 120.0, h).Shape()
        common = BRepAlgoAPI_Common(solid.wrapped, box)
        assert common.IsDone()
        assert inspect.volume(common.Shape()) / h == pytest.approx(exact, rel=1e-7), z
    # the tooth at the open end stands lower by |dk| m: the tip circle is smaller there
    ends = (tooth_geometry(d.gear, compensation.tooth_at(d, z)) for z in (7.5, 15.0))
    r_tip = [math.hypot(float(g.x_A), d.gear.neutral_radius_mm + float(g.y_tip)) for g in ends]
    assert r_tip[1] - r_tip[0] == pytest.approx(coning.radial_shift_mm(d, 15.0), abs=1e-5)


# ---------------------------------------------------------------- the report


@pytest.mark.slow
def test_only_the_reference_gear_keeps_the_reference_dual_conjugate_interval():
    """At the GA optimum (seed 1): with the reference section's own rigid gear (axial)
    the reference section keeps its whole dual-conjugate interval; the envelope gear
    (rigid) stands off it by more than the gap tolerance."""
    import json
    from pathlib import Path
    from hd_cad.check.coning import section_table
    g = json.loads((Path(__file__).parent / "golden" / "paper.json").read_text())
    x = g["ga_optima"][0]["x"]
    best = PAPER.with_tooth(replace(PAPER.tooth, **x))
    rows = {}
    for method in ("axial", "rigid"):
        d = replace(best, flexspline=FlexsplineSpec(kind="cup", coning_compensation=method))
        rows[method] = {r.z_mm: r for r in section_table(d, n_sections=3)}
    ref_axial, ref_rigid = rows["axial"][7.5], rows["rigid"][7.5]
    assert ref_axial.own_dual_interval_length_mm > 0.05
    assert ref_axial.dual_interval_length_mm == pytest.approx(
        ref_axial.own_dual_interval_length_mm, rel=0.02)
    assert ref_rigid.dual_interval_length_mm < 0.5 * ref_rigid.own_dual_interval_length_mm
    assert all(r.passed for m in rows.values() for r in m.values())


def test_a_profile_shifted_tooth_has_the_same_T_from_both_solvers():
    """The optimisers' T (FastObjective) sees the shift as the accurate solver does."""
    from hd_cad.model.convergence import discrete_T
    from hd_cad.model.metrics import design_metrics
    d = PAPER.with_tooth(replace(PAPER.tooth, radial_shift_mm=-0.02))
    t = design_metrics(d).T
    assert t == pytest.approx(discrete_T(d), abs=5.5e-5)
    assert abs(t - design_metrics(PAPER).T) > 1e-3          # and the shift matters


@pytest.mark.parametrize("kind, key", [("cup", "cup_wall_thickness_mm"),
                                       ("hat", "hat_wall_thickness_mm")])
def test_the_wall_stays_under_the_lowered_root(kind, key):
    """A wall that fits under the reference section's root but not under the root the
    axial compensation lowers at the faces is refused, naming the key (at load: no solve)."""
    from hd_cad.errors import DesignError
    from hd_cad.sections.cup import cup_dimensions
    from hd_cad.sections.hat import hat_dimensions
    dims = cup_dimensions if kind == "cup" else hat_dimensions
    flat = replace(PAPER, flexspline=FlexsplineSpec(kind=kind, coning_compensation="none"))
    room = dims(flat).r_root - dims(flat).r_bore                    # 0.85 mm
    wall = room - 0.03                                              # fits the reference root
    flat = replace(flat, flexspline=replace(flat.flexspline, **{key: wall}))
    dims(flat)
    axial = replace(flat, flexspline=replace(flat.flexspline, coning_compensation="axial"))
    with pytest.raises(DesignError, match=f"flexspline.{key} = .*lowered by 0.0"):
        dims(axial)
    assert coning.max_lowering_mm(axial) > 0.03
    assert coning.max_lowering_mm(flat) == 0.0

"""The 3D mesh engine: tessellation, the deformed mesh's volume, the paper design's
clearance and the agreement with the 2D engine (hd_cad.check.engine3d, .mesh, .deform3d,
hd_cad.cad.mesh).

Meshes at the design's mesh tolerance (0.01 mm). The measured figures quoted in the
comments are from this machine and this code; the bounds are stated with their reasons.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import trimesh

from hd_cad.cad import inspect
from hd_cad.cad.export import export_step
from hd_cad.cad.mesh import (
    chord_volume_bound_mm3,
    closed_manifold_problem,
    mesh_from_step,
    part_meshes,
    signed_volume_mm3,
    tessellate,
)
from hd_cad.cad.parts import flexspline_solid, rigid_gear_solid
from hd_cad.io.design_file import load_default_design
from hd_cad.check.deformation import deform_xyz
from hd_cad.check.engine2d import check_2d, wave_angles_rad
from hd_cad.check.deform3d import deform_vertices, deformed_mesh
from hd_cad.check.engine3d import check_3d, prepare_flexspline, slab_widths_mm
from hd_cad.check.mesh import Mesh, MeshInputError, split_at_z_levels, split_by_plane
from hd_cad.sections.rigid import rigid_gear_section

TOL = 0.01          # mm, the design's mesh tolerance


def _with(design, **kw):
    """A copy of the design with fields of its sub-tables replaced: key 'table__field'."""
    out = design
    for key, value in kw.items():
        table, name = key.split("__")
        out = replace(out, **{table: replace(getattr(out, table), **{name: value})})
    return out


# --------------------------------------------------------------------------- fixtures

@pytest.fixture(scope="module")
def paper():
    """The paper design, its own rigid gear (backlash 0.02 mm), solids and meshes."""
    d = load_default_design()
    assert d.check.mesh_tolerance_mm == TOL
    rs = rigid_gear_section(d)
    flex = flexspline_solid(d)
    rigid = rigid_gear_solid(d, section=rs)
    return {"design": d, "rs": rs, "flex_solid": flex, "rigid_solid": rigid,
            "flex": Mesh(*tessellate(flex, TOL, what="flexspline")),
            "rigid": Mesh(*tessellate(rigid, TOL, what="rigid_gear"))}


# --------------------------------------------------------------------------- tessellation

@pytest.mark.parametrize("part", ["flex", "rigid"])
def test_tessellation_is_watertight_and_holds_the_volume(paper, part):
    mesh = paper[part]
    solid = paper[f"{part}_solid"].wrapped
    assert closed_manifold_problem(mesh.faces) is None
    tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    assert tm.is_watertight and tm.is_winding_consistent and tm.volume > 0.0
    # Every point of the surface lies within the chord tolerance of the mesh and back
    # (BRepMesh's absolute deflection), so the two solids differ by at most the surface
    # area times the tolerance. Measured at 0.01 mm: flexspline +15.2 mm^3 (bound 136),
    # rigid gear -10.1 mm^3 (bound 190): the chords cut convex faces and fill concave
    # ones, which mostly cancel.
    exact = inspect.volume(solid)
    bound = chord_volume_bound_mm3(inspect.area(solid), TOL)
    assert abs(signed_volume_mm3(mesh.vertices, mesh.faces) - exact) <= bound
    assert abs(signed_volume_mm3(mesh.vertices, mesh.faces) - exact) <= 0.25 * bound


def test_flexspline_edges_span_less_than_a_pitch(paper):
    # 1.64 deg (the bore's chords) against a pitch of 1.8 deg: the teeth lie inside
    # their cells, which move rigidly, so the mesh needs no refinement for the mapping
    assert paper["flex"].max_edge_angle_deg() == pytest.approx(1.636, abs=0.01)
    refined = prepare_flexspline(paper["design"], paper["flex"], refine_angle_deg=0.5)
    assert refined.max_edge_angle_deg <= 0.5 + 1e-9
    assert refined.source_max_edge_angle_deg == pytest.approx(1.636, abs=0.01)
    assert closed_manifold_problem(refined.mesh.faces) is None


def test_mesh_from_step_reads_the_part_back(paper, tmp_path):
    path = export_step(paper["flex_solid"], tmp_path / "flexspline.step", "flexspline")
    v, f = mesh_from_step(path, TOL)
    assert closed_manifold_problem(f) is None
    assert signed_volume_mm3(v, f) == pytest.approx(paper["flex"].volume_mm3(), rel=1e-6)


def test_splitting_keeps_a_closed_mesh_and_its_volume(paper):
    mesh = paper["flex"]
    v0 = mesh.volume_mm3()
    cut = split_at_z_levels(mesh, np.linspace(0.0, 15.0, 7))
    assert closed_manifold_problem(cut.faces) is None
    assert cut.volume_mm3() == pytest.approx(v0, rel=1e-12)
    z = cut.vertices[:, 2]
    e = np.concatenate([cut.faces[:, [0, 1]], cut.faces[:, [1, 2]]])
    lo, hi = np.minimum(z[e[:, 0]], z[e[:, 1]]), np.maximum(z[e[:, 0]], z[e[:, 1]])
    assert not any(np.any((lo < c - 1e-6) & (hi > c + 1e-6)) for c in np.linspace(0, 15, 7))
    # all planes at once: each crossing triangle becomes ~2 n + 1, not 2^n
    assert cut.n_triangles <= 14 * mesh.n_triangles
    half = split_by_plane(mesh, (1.0, 0.0, 0.0), 0.0)
    assert closed_manifold_problem(half.faces) is None
    assert half.volume_mm3() == pytest.approx(v0, rel=1e-12)


def test_bad_meshes_are_refused(paper):
    with pytest.raises(MeshInputError, match="vertices"):
        Mesh(np.zeros((4, 2)), np.zeros((1, 3)))
    with pytest.raises(MeshInputError, match="faces"):
        Mesh(np.zeros((4, 3)), np.array([[0, 1, 7]]))
    open_mesh = Mesh(paper["flex"].vertices, paper["flex"].faces[:-1])
    with pytest.raises(MeshInputError, match="flexspline mesh"):
        check_3d(paper["design"], open_mesh, paper["rigid"], [0.0])
    with pytest.raises(MeshInputError, match="z_sections_mm"):
        check_3d(paper["design"], paper["flex"], paper["rigid"], [0.0], [5.0, 1.0])


# manifold3d 3.x hands back a Manifold with an error status, 4.x raises ManifoldError: the
# check says the same in both (CI runs this file on the lowest and the newest allowed)

def test_a_non_manifold_mesh_is_named_with_its_fault(paper):
    fault = "not a closed oriented 2-manifold mesh (NotManifold)"
    open_rigid = Mesh(paper["rigid"].vertices, paper["rigid"].faces[1:])
    with pytest.raises(MeshInputError) as err:
        check_3d(paper["design"], paper["flex"], open_rigid, [0.0])
    assert str(err.value) == f"rigid gear mesh: {fault}"
    faces = paper["flex"].faces.copy()
    faces[0] = faces[0, ::-1]                       # one triangle facing inwards
    flipped = Mesh(paper["flex"].vertices, faces)
    with pytest.raises(MeshInputError) as err:
        check_3d(paper["design"], flipped, paper["rigid"], [0.0])
    assert str(err.value) == f"flexspline mesh: {fault}"
    # the crop of a mesh reaching past the slab builds the manifold too
    lifted = Mesh(paper["flex"].vertices + [0.0, 0.0, 1.0], faces)
    with pytest.raises(MeshInputError) as err:
        prepare_flexspline(paper["design"], lifted)
    assert str(err.value) == f"flexspline mesh: {fault}"
    empty = Mesh(np.zeros((0, 3)), np.zeros((0, 3)))
    with pytest.raises(MeshInputError, match=r"^flexspline mesh: not a closed oriented"):
        check_3d(paper["design"], empty, paper["rigid"], [0.0])


def test_a_deformation_to_non_finite_vertices_is_refused_not_read_as_no_overlap(
        paper, monkeypatch):
    import hd_cad.check.engine3d as i3

    def broken(design, theta, xyz):
        out = deform_vertices(design, theta, xyz)
        out[0] = np.nan
        return out

    monkeypatch.setattr(i3, "deform_vertices", broken)
    with pytest.raises(MeshInputError) as err:
        check_3d(paper["design"], paper["flex"], paper["rigid"], [math.radians(30.0)])
    assert str(err.value) == "flexspline mesh deformed at 30 deg (NonFiniteVertex)"


# --------------------------------------------------------------------------- volume

def test_deformed_mesh_keeps_its_volume(paper):
    """Every pitch cell moves rigidly, so the deformed mesh's volume changes only where the
    rim's cells part: by the neutral line's lengthening times the wall t and the face
    width b. The cosine wave lengthens it by pi w0^2 / r_m to second order (its arc
    length integrand is r_m + (2 sin^2 2phi - cos^2 2phi) w0^2 / r_m); the elliptical
    wave is inextensible."""
    d, mesh = paper["design"], paper["flex"]
    g = d.gear
    w0 = d.wave_generator.deformation_coefficient * g.module_mm
    expected = g.wall_thickness_mm * g.face_width_mm * math.pi * w0**2 / g.neutral_radius_mm
    v0 = mesh.volume_mm3()
    for theta in (0.0, 0.3, 1.0):
        dv_cos = deformed_mesh(d, mesh, theta).volume_mm3() - v0
        ell = _with(d, wave_generator__type="elliptical")
        dv_ell = deformed_mesh(ell, mesh, theta).volume_mm3() - v0
        # measured: cosine +0.2121 mm^3 against 0.2043 expected (+3.8 %; the cells'
        # discrete jumps on the neutral line add up to 0.0163 mm, not 0.0160), a
        # relative change of 3.4e-5; elliptical below 2e-4 mm^3 (1e-3 of the cosine's)
        assert dv_cos == pytest.approx(expected, rel=0.10)
        assert abs(dv_ell) < 0.01 * expected
        assert abs(dv_cos) / v0 < 1e-4


def test_interpolated_coning_deformation_matches_the_exact_one():
    d = _with(load_default_design(), flexspline__kind="cup")
    rng = np.random.default_rng(1)
    r = rng.uniform(48.6, 50.4, 300)
    a = rng.uniform(0.0, 2.0 * math.pi, 300)
    xyz = np.column_stack([r * np.sin(a), r * np.cos(a), rng.uniform(-0.5, 15.0, 300)])
    exact = deform_xyz(d, 0.4, xyz)
    fast = deform_vertices(d, 0.4, xyz)               # 300 distinct z: interpolated
    assert np.abs(fast - exact).max() < 1e-5


# --------------------------------------------------------------------------- the check

def test_paper_design_has_no_overlap(paper):
    d = paper["design"]
    prepared = prepare_flexspline(d, paper["flex"])
    res = check_3d(d, prepared, paper["rigid"], wave_angles_rad(d.check.angles_3d))
    assert res.overlap_volume_mm3.shape == (d.check.angles_3d,)
    assert res.section_volume_mm3.shape == (d.check.angles_3d, d.check.sections)
    assert np.all(res.overlap_volume_mm3 < d.check.overlap_volume_threshold_mm3)
    assert np.all(res.depth_mm == 0.0)
    assert res.flex_triangles == 18720 and res.rigid_triangles == 63580
    assert res.seconds_per_angle < 1.0


def _agreement(design_3d, flex_mesh, rigid_mesh, rs, n_angles):
    """2D (exact sections; areas from polygons at 1e-5 mm, the reference) against 3D."""
    c2 = check_2d(_with(design_3d, check__mesh_tolerance_mm=1e-5), rs, n_angles=n_angles)
    c3 = check_3d(design_3d, prepare_flexspline(design_3d, flex_mesh), rigid_mesh,
                  wave_angles_rad(n_angles), c2.z_mm)
    return c2, c3


def test_2d_and_3d_agree_for_a_rigid_gear_made_for_k_1_meshed_at_k_1_05(paper):
    d = paper["design"]
    d105 = _with(d, wave_generator__deformation_coefficient=1.05)
    c2, c3 = _agreement(d105, paper["flex"], paper["rigid"], paper["rs"], 6)
    pen = c2.penetration_mm
    assert np.all(pen > TOL)          # 0.0107 mm at 16 to 18 teeth, every angle
    # where 2D penetrates beyond the mesh tolerance, 3D finds volume in that slab
    assert np.all(c3.section_volume_mm3[pen > TOL] > d.check.overlap_volume_threshold_mm3)
    # a ring: the slab volume is the section's overlap area times the slab width;
    # measured 3D / 2D = 0.943..0.972 at 0.01 mm (0.987..0.994 at 0.005, 0.97 at 0.002:
    # the lens is only 1.1 mesh tolerances deep, so chord luck shows)
    ratio = c3.section_volume_mm3 / (c2.overlap_area_mm2 * slab_widths_mm(d105, c2.z_mm))
    assert np.all((ratio > 0.90) & (ratio < 1.02))
    # depths in the sections' planes: within the chord error of the 2D penetration
    # (measured 0.0100 to 0.0101 against 0.0107 to 0.0108 mm)
    assert np.all(np.abs(c3.section_depth_rigid_mm - pen) < TOL)
    assert np.all(c3.section_depth_rigid_mm <= pen + 1e-4)


@pytest.mark.slow
def test_2d_and_3d_agree_for_a_zero_backlash_rigid_gear_and_a_thicker_tooth():
    base = _with(load_default_design(), gear__face_width_mm=3.0, rigid_gear__backlash_mm=0.0)
    rs0 = rigid_gear_section(base)
    thick = replace(base, tooth=replace(base.tooth, K=1.08))     # K: slot / tooth
    flex = Mesh(*tessellate(flexspline_solid(thick), TOL))
    _, rigid = part_meshes(base, rs0)                 # the design's tolerance: 0.01 mm
    c2, c3 = _agreement(thick, flex, rigid, rs0, 3)
    pen = c2.penetration_mm
    assert np.all(pen > TOL)          # 0.0172 mm, on both flanks of ~158 teeth
    assert np.all(c3.section_volume_mm3[pen > TOL] > 0.0)
    # thin layers along whole flanks (mean thickness ~0.003 mm, a third of the mesh
    # tolerance): the chords cost 15 % of the volume at 0.01 mm (10 % at 0.005, 3 % at
    # 0.002 mm)
    ratio = c3.section_volume_mm3 / (c2.overlap_area_mm2 * slab_widths_mm(thick, c2.z_mm))
    assert np.all((ratio > 0.78) & (ratio < 1.02))
    assert np.all(np.abs(c3.section_depth_rigid_mm - pen) < TOL)


@pytest.mark.slow
def test_coning_cup_overlaps_where_the_2d_sections_say(paper):
    d = paper["design"]
    cup = _with(d, flexspline__kind="cup", flexspline__coning_compensation="none")
    prepared = prepare_flexspline(cup, Mesh(*tessellate(flexspline_solid(cup), TOL)))
    assert 7.5 in prepared.z_levels_mm                 # the middle section
    assert prepared.mesh.vertices[:, 2].min() == pytest.approx(-0.5)   # cropped
    c2 = check_2d(cup, paper["rs"], n_angles=3)
    c3 = check_3d(cup, prepared, paper["rigid"], wave_angles_rad(3), c2.z_mm)
    pen = c2.penetration_mm
    # k = 0.897, 1, 1.103 at the front, middle and back: the outer sections collide
    assert np.all(pen[:, [0, 2]] > TOL) and np.all(pen[:, 1] == 0.0)
    assert np.all(c3.section_volume_mm3[:, [0, 2]] > d.check.overlap_volume_threshold_mm3)
    # the middle slab (z = 3.75..11.25) reaches coefficients away from 1 near its ends
    assert np.all(c3.section_depth_rigid_mm[:, 1] == 0.0)
    assert np.all(np.abs(c3.section_depth_rigid_mm - pen) < TOL)

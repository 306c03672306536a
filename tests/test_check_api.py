"""The interference check as a library call (hd_cad.check.run.check): it writes nothing, its
report carries the verdict, the worst pose and the meshes as trimesh.Trimesh; the writer
(hd_cad.check.write) writes the files hd-cad check writes."""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import FrozenInstanceError, replace

import numpy as np
import pytest
import trimesh

from hd_cad.check.run import CheckMeshes, check
from hd_cad.check.write import CHECK_FILES, OVERLAP_FILES, write_check
from hd_cad.design import Design
from hd_cad.sections.rigid import rigid_gear_section

TOL = 0.01          # mm, the design's mesh tolerance


def _files_under(root) -> list[str]:
    return sorted(os.path.relpath(os.path.join(d, f), root)
                  for d, _, fs in os.walk(root) for f in fs)


@pytest.fixture(scope="module")
def rs_k1():
    """The paper design's own rigid section (made for k = 1)."""
    return rigid_gear_section(Design())


@pytest.fixture(scope="module")
def built_to_fail(tmp_path_factory, rs_k1):
    """The ring at k = 1.05 against the rigid gear made for k = 1 (2D and 3D both see it),
    checked by the library with the working folder and the temporary folder both pointed
    at empty folders: the files found there afterwards."""
    d = Design()
    d105 = replace(d, wave_generator=replace(d.wave_generator, deformation_coefficient=1.05),
                   check=replace(d.check, angles=4, angles_3d=4, sections=3))
    cwd, tmp = tmp_path_factory.mktemp("cwd"), tmp_path_factory.mktemp("tmp")
    old_cwd, old_tmp = os.getcwd(), tempfile.tempdir
    os.chdir(cwd)
    tempfile.tempdir = str(tmp)
    try:
        report = check(d105, rigid_section=rs_k1)
    finally:
        os.chdir(old_cwd)
        tempfile.tempdir = old_tmp
    return {"design": d105, "report": report, "written": _files_under(cwd) + _files_under(tmp)}


def test_the_library_check_writes_nothing(built_to_fail):
    assert built_to_fail["written"] == []


def test_the_report_is_frozen_and_holds_the_verdict(built_to_fail):
    r, d = built_to_fail["report"], built_to_fail["design"]
    assert not r.passed and len(r.failed) == len(r.cases) == 4 * 3   # 10.8 um everywhere
    assert r.parts_source == "built from the design" and r.parts_provenance is None
    assert r.seconds_2d > 0 and r.seconds_3d > 0 and r.mesh_info["mesh_tolerance_mm"] == TOL
    w = r.worst
    assert w.min_clearance_mm == min(c.min_clearance_mm for c in r.cases) < -TOL
    assert w.penetration_mm == pytest.approx(-w.min_clearance_mm)
    assert 0 <= w.tooth < d.gear.z_flexspline and w.case.worst_tooth == w.tooth
    assert w.overlap_volume_mm3 == pytest.approx(
        sum(c.overlap_volume_mm3 for c in r.cases if c.angle_deg == w.angle_deg))
    with pytest.raises(FrozenInstanceError):
        r.parts_source = "x"
    # check.json's data as hd-cad check writes it
    data = r.to_dict()
    assert data["passed"] is False and data["n_failed"] == 12 and "parts_provenance" not in data
    assert data["worst"]["least_clearance"]["min_clearance_mm"] == w.min_clearance_mm


def test_the_meshes_are_watertight_trimeshes(built_to_fail):
    r = built_to_fail["report"]
    assert isinstance(r.meshes, CheckMeshes)
    for tm in (r.meshes.flexspline, r.meshes.rigid_gear):
        assert isinstance(tm, trimesh.Trimesh)
        assert tm.is_watertight and tm.is_winding_consistent and tm.volume > 0
    assert len(r.meshes.flexspline.faces) == r.mesh_info["flexspline_triangles"] == 18720
    assert len(r.meshes.rigid_gear.faces) == r.mesh_info["rigid_gear_triangles"]
    pose = r.worst_pose_meshes()
    assert pose is r.worst_pose_meshes()                  # computed once
    for tm in (pose.deformed_flexspline, pose.rigid_gear, pose.overlap):
        assert isinstance(tm, trimesh.Trimesh) and tm.is_watertight and tm.volume > 0
    # the deformed ring keeps its volume to 1e-4 (test_interference3d)
    assert pose.deformed_flexspline.volume == pytest.approx(r.meshes.flexspline.volume,
                                                            rel=1e-4)


def test_the_overlap_at_the_worst_pose_has_the_reports_volume(built_to_fail):
    r = built_to_fail["report"]
    pose = r.worst_pose_meshes()
    assert pose.angle_deg == r.mesh_pose_deg
    i = int(np.argmin(np.abs(r.check_3d.theta_deg - pose.angle_deg)))
    assert r.check_3d.overlap_volume_mm3[i] == max(r.check_3d.overlap_volume_mm3)
    reported = r.overlap_volume_at(pose.angle_deg)
    assert reported == pytest.approx(r.check_3d.overlap_volume_mm3[i], rel=1e-9)
    # the same boolean: equal far within the mesh tolerance's bound (overlap surface x
    # tolerance); measured to ~1e-15 relative
    bound = pose.overlap.area * TOL
    assert abs(pose.overlap.volume - reported) < 1e-3 * bound
    assert pose.overlap.volume == pytest.approx(pose.overlap_volume_mm3, rel=1e-9)
    # and it lies where both parts are: inside the rigid gear's and the deformed
    # flexspline's bounds
    lo, hi = pose.overlap.bounds
    for part in (pose.rigid_gear, pose.deformed_flexspline):
        plo, phi = part.bounds
        assert np.all(lo >= plo - 1e-6) and np.all(hi <= phi + 1e-6)


@pytest.mark.slow
def test_the_paper_design_has_an_empty_overlap(rs_k1):
    d = Design()
    d = replace(d, check=replace(d.check, angles=2, angles_3d=1, sections=1))
    r = check(d, rigid_section=rs_k1)
    assert r.passed and r.mesh_pose_deg == r.worst.angle_deg
    pose = r.worst_pose_meshes()
    assert isinstance(pose.overlap, trimesh.Trimesh) and len(pose.overlap.faces) == 0
    assert pose.overlap_volume_mm3 == 0.0
    # meshes given to the library instead of built: the same figures
    again = check(d, rigid_section=rs_k1,
                  meshes={"flexspline": r.meshes.flexspline, "rigid_gear": r.meshes.rigid_gear})
    assert again.parts_source.startswith("meshes given")
    assert [c.overlap_volume_mm3 for c in again.cases] == [c.overlap_volume_mm3 for c in r.cases]
    assert [c.min_clearance_mm for c in again.cases] == [c.min_clearance_mm for c in r.cases]


def test_2d_only_has_no_meshes(rs_k1):
    d = Design()
    r = check(replace(d, check=replace(d.check, angles=2, angles_3d=0, sections=1)),
              rigid_section=rs_k1)
    assert r.meshes is None and r.worst_pose_meshes() is None and r.seconds_3d is None


def test_the_writer_writes_the_check_files_and_the_overlaps(built_to_fail, tmp_path):
    from hd_cad.io.staging import staged_output

    r, d = built_to_fail["report"], built_to_fail["design"]
    out = tmp_path / "out"
    with staged_output(out) as stage:
        names = write_check(stage, d, r, save_overlaps=True)
    assert names == list(CHECK_FILES + OVERLAP_FILES)
    assert sorted(p.name for p in out.iterdir()) == sorted(names)
    assert json.loads((out / "check.json").read_text())["n_failed"] == 12
    # read back by trimesh (another reader than the writer's): the overlap's volume in
    # float32 STL, the cropped parts closed
    pose = r.worst_pose_meshes()
    back = {n: trimesh.load(out / n, force="mesh") for n in OVERLAP_FILES}
    for n, tm in back.items():
        assert tm.is_watertight, n
    assert back["overlap_worst.stl"].volume == pytest.approx(pose.overlap.volume, rel=1e-3)
    assert len(back["rigid_gear_worst.stl"].faces) < len(pose.rigid_gear.faces) / 10
    # the overlap has a piece at each lobe; the cropped parts hold the largest one
    pieces = back["overlap_worst.stl"].split(only_watertight=False)
    assert len(pieces) >= 2
    lo, hi = max(pieces, key=lambda p: p.volume).bounds
    for n in ("flexspline_worst.stl", "rigid_gear_worst.stl"):
        plo, phi = back[n].bounds
        assert np.all(lo[:2] > plo[:2]) and np.all(hi[:2] < phi[:2]), n
    # cropped across the teeth only: the whole face width stays
    for n in ("flexspline_worst.stl", "rigid_gear_worst.stl"):
        z = back[n].bounds[:, 2]
        assert z == pytest.approx([0.0, d.gear.face_width_mm], abs=1e-5), n

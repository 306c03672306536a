"""Writing a :class:`~hd_cad.check.report.CheckReport` into a staging folder: check.json,
junit.xml, check_angles.png, check_worst_pose.png and, on request, the meshes at the worst
pose as STL (:func:`write_check`). ``stage``: anything with ``write_json``, ``write_text``,
``save_figure`` and ``path`` (:class:`hd_cad.io.staging.Staging`)."""

from __future__ import annotations

import math

import numpy as np

from hd_cad.io.staging import json_safe

#: check.json, junit.xml and the plots, in the order written.
CHECK_FILES = ("check.json", "junit.xml", "check_angles.png", "check_worst_pose.png")
#: ``save_overlaps``: the meshes at the worst pose.
OVERLAP_FILES = ("overlap_worst.stl", "flexspline_worst.stl", "rigid_gear_worst.stl")
#: A part mesh with more triangles than this is cropped, for the files, to the teeth
#: within ``CROP_PITCHES`` pitches of the worst pose.
CROP_TRIANGLES = 5000
CROP_PITCHES = 2.5


def summary_line(report) -> str:
    """The one line ``hd-cad check`` prints: verdict, least clearance and where, teeth in
    contact."""
    w = report.worst
    verdict = "PASS" if report.passed else f"FAIL ({len(report.failed)} of " \
                                          f"{len(report.cases)} cases)"
    if report.multi_mesh:      # a pancake drive: each mesh's least clearance and contacts
        parts = []
        for mesh in report.mesh_names:
            cs = report.mesh_cases(mesh)
            m = report.worst_of(cs)
            parts.append(f"{mesh} {1e3 * m.min_clearance_mm:.3f} um (tooth {m.tooth} at "
                         f"{m.angle_deg:.2f} deg, z = {m.z_mm:.2f} mm; teeth in contact "
                         f"{min(c.teeth_in_contact for c in cs)}.."
                         f"{max(c.teeth_in_contact for c in cs)})")
        return f"interference check {verdict}: least clearance " + ", ".join(parts)
    return (f"interference check {verdict}: least clearance {1e3 * w.min_clearance_mm:.3f} um "
            f"(tooth {w.tooth} at {w.angle_deg:.2f} deg, z = {w.z_mm:.2f} mm), teeth in "
            f"contact {min(c.teeth_in_contact for c in report.cases)}.."
            f"{max(c.teeth_in_contact for c in report.cases)}")


def write_check(stage, design, report, *, save_overlaps: bool = False) -> list[str]:
    """Write check.json (:meth:`CheckReport.to_dict`, NaN as null), junit.xml and the two
    plots into ``stage``; with ``save_overlaps`` also :data:`OVERLAP_FILES`
    (:func:`write_overlaps`). ``design``: the design checked. Returns the names written."""
    from hd_cad.check.engine2d import tooth_cell
    from hd_cad.check.plots import plot_check_angles, plot_worst_pose
    from hd_cad.sections.rigid import rigid_gear_section

    if report.check_2d is None:
        raise ValueError("write_check: the report carries no 2D arrays (not from check())")
    s = report.settings
    stage.write_json("check.json", json_safe(report.to_dict()))
    stage.write_text("junit.xml", report.junit_xml())
    w = report.worst
    if report.multi_mesh:      # a pancake drive: both meshes in one figure, named
        held = [(m.name, m.check_2d, m.check_3d) for m in report.mesh_checks]
        stage.save_figure("check_angles.png", plot_check_angles(
            held[0][1], s, held[0][2], meshes=held))
        worst = report.mesh_check(w.mesh)
        pose_design, rs = worst.design, worst.rigid_section
    else:
        pose_design = design
        stage.save_figure("check_angles.png", plot_check_angles(report.check_2d, s,
                                                                report.check_3d))
        rs = report.rigid_section if report.rigid_section is not None \
            else rigid_gear_section(design)
    stage.save_figure("check_worst_pose.png", plot_worst_pose(
        pose_design, rs, tooth_cell(pose_design), math.radians(w.angle_deg), w.z_mm, w.tooth,
        w.min_clearance_mm, mesh=w.mesh if report.multi_mesh else None))
    names = list(CHECK_FILES)
    if save_overlaps:
        names += write_overlaps(stage, design, report)
    return names


def crop_box(design, report, pose) -> tuple[np.ndarray, np.ndarray]:
    """The axis-aligned box (lo (3,), hi (3,), mm, rigid gear's frame) the files keep of a
    large part: ``CROP_PITCHES`` circular pitches either way of the centre of the overlap's
    largest piece, or, without overlap, of the worst tooth at the pose; all of z."""
    from hd_cad.check.deformation import deform_xyz

    if len(pose.overlap.faces):
        from hd_cad.check.mesh import to_manifold
        from hd_cad.check.run import from_trimesh

        # the overlap has a piece at each lobe: centre on the largest
        pieces = to_manifold(from_trimesh(pose.overlap), "overlap").decompose()
        x0, y0, z0, x1, y1, z1 = max(pieces, key=lambda m: m.volume()).bounding_box()
        centre = np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (z0 + z1)])
    else:
        g = design.gear
        a = 2.0 * math.pi * report.worst.tooth / g.z_flexspline      # clockwise from +Y
        r = g.neutral_radius_mm
        centre = deform_xyz(design, math.radians(pose.angle_deg),
                            np.array([[r * math.sin(a), r * math.cos(a), 0.0]]))[0]
    h = CROP_PITCHES * math.pi * float(design.gear.module_mm)
    big = 1.0e4
    return (np.array([centre[0] - h, centre[1] - h, -big]),
            np.array([centre[0] + h, centre[1] + h, big]))


def _crop(tm, lo, hi):
    """The part of a closed Trimesh inside the box (a closed Trimesh), when it is large."""
    if len(tm.faces) <= CROP_TRIANGLES:
        return tm
    import manifold3d

    from hd_cad.check.mesh import from_manifold, to_manifold
    from hd_cad.check.run import from_trimesh, to_trimesh

    box = manifold3d.Manifold.cube(tuple(float(x) for x in hi - lo)).translate(
        tuple(float(x) for x in lo))
    return to_trimesh(from_manifold(to_manifold(from_trimesh(tm), "mesh") ^ box))


def write_overlaps(stage, design, report) -> list[str]:
    """The meshes at the report's worst pose (:attr:`CheckReport.mesh_pose_deg`) as binary
    STL in the rigid gear's frame (mm): ``overlap_worst.stl`` (the overlap solid; no
    triangles when there is none), ``flexspline_worst.stl`` (the deformed flexspline) and
    ``rigid_gear_worst.stl``, the last two cropped to the teeth near the pose when large
    (:data:`CROP_TRIANGLES`). Needs a report with meshes (3D angles > 0)."""
    pose = report.worst_pose_meshes()
    if pose is None:
        raise ValueError("write_overlaps: the check ran no 3D angles, there are no meshes")
    held = report.mesh_check(report.mesh_pose_mesh) if report.multi_mesh else None
    if held is not None:       # a pancake drive: the pose is of that mesh's gear
        design = held.design
    lo, hi = crop_box(design, report, pose)
    for name, tm in zip(OVERLAP_FILES, (pose.overlap, _crop(pose.deformed_flexspline, lo, hi),
                                        _crop(pose.rigid_gear, lo, hi))):
        tm.export(str(stage.path(name)), file_type="stl")
    return list(OVERLAP_FILES)


__all__ = ["CHECK_FILES", "OVERLAP_FILES", "summary_line", "write_check", "write_overlaps"]

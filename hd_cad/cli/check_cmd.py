"""``hd-cad check``: the interference check as a CI gate (check.json, junit.xml, plots).

Exit codes (through :func:`hd_cad.cli.main.main`): 0 no case exceeds a threshold, 1 one
does (the files are still written), 2 bad input.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import replace

from hd_cad.errors import EXIT_INTERFERENCE, OptionError
from hd_cad.design import MAX_CHECK_ANGLES, MAX_CHECK_ANGLES_3D, MAX_CHECK_SECTIONS
from hd_cad.cli.argtypes import int_at_least

#: The STEP files ``--parts DIR`` reads (``hd-cad build`` writes them).
PART_FILES = {"flexspline": "flexspline.step", "rigid_gear": "rigid_gear.step"}


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--parts", metavar="DIR", dest="parts_dir",
                   help="check the STEP files hd-cad build wrote in DIR (flexspline.step, "
                        "rigid_gear.step) instead of building the parts from the design; "
                        "refused unless DIR's parts.json says they were built from this "
                        "design and are unchanged")
    p.add_argument("--foreign-parts", action="store_true",
                   help="with --parts: check the STEP files even if they were built from "
                        "another design, changed since, or have no parts.json (a warning, "
                        "and check.json says 'foreign parts')")
    p.add_argument("--angles", type=int_at_least(1, MAX_CHECK_ANGLES), metavar="N",
                   help="wave-generator angles over half a turn (default: the design's, 360)")
    p.add_argument("--angles-3d", type=int_at_least(0, MAX_CHECK_ANGLES_3D), metavar="N",
                   help="of those, how many the 3D mesh engine checks (0: none; default: the "
                        "design's, 36)")
    p.add_argument("--sections", type=int_at_least(1, MAX_CHECK_SECTIONS), metavar="M",
                   help="axial sections from z = 0 to the face width (default: the design's, 3)")


def settings_from_args(design, args):
    """The design with ``--angles``, ``--angles-3d`` and ``--sections`` applied."""
    changes = {k: v for k, v in dict(angles=getattr(args, "angles", None),
                                     angles_3d=getattr(args, "angles_3d", None),
                                     sections=getattr(args, "sections", None)).items()
               if v is not None}
    if "angles" in changes and "angles_3d" not in changes:
        changes["angles_3d"] = min(design.check.angles_3d, changes["angles"])
    check = replace(design.check, **changes)
    check.check(design.gear)
    return replace(design, check=check)


def verify_parts(design, parts_dir, *, foreign_parts: bool = False, log=print):
    """The ``--parts`` folder checked before any work (:func:`hd_cad.io.provenance.verify_parts`):
    a :class:`~hd_cad.io.provenance.PartsCheck`, or HdCadError naming what is wrong. With
    ``foreign_parts`` a mismatch is only a warning (through ``log``)."""
    from hd_cad.io.provenance import verify_parts as verify
    found = verify(parts_dir, design, PART_FILES, allow_foreign=foreign_parts,
                   label=f"--parts {parts_dir}")
    if found.foreign:
        log(f"hd-cad check: warning: --foreign-parts: checking foreign parts in {parts_dir}: "
            + "; ".join(found.problems))
    return found


def _parts_source(found, label: str | None) -> str:
    """check.json's ``parts``: the folder (or ``label``), led by "foreign parts: " and
    the reasons when they are not this design's (the details: ``parts_provenance``)."""
    label = label or f"STEP files in {found.folder}"
    if found.foreign:
        return f"foreign parts: {label} ({'; '.join(found.problems)})"
    return label


def _meshes(design, found, rs, log):
    """Flexspline and rigid-gear meshes at the check's mesh tolerance (of the verified
    STEP files ``found``, else built from the design)."""
    from hd_cad.cad.mesh import mesh_from_step, part_meshes
    from hd_cad.check.engine3d import Mesh

    tol = design.check.mesh_tolerance_mm
    if found is None:
        log("hd-cad check: building and meshing the parts of the design")
        flex, rigid = part_meshes(design, section=rs, tolerance_mm=tol)
        return {"flexspline": flex, "rigid_gear": rigid}
    log(f"hd-cad check: meshing the STEP files in {found.folder}")
    return {n: Mesh(*mesh_from_step(p, tol)) for n, p in found.paths.items()}


def _mesh_info(d3, tol_mm: float) -> dict:
    return {"mesh_tolerance_mm": tol_mm, "flexspline_triangles": int(d3.flex_triangles),
            "rigid_gear_triangles": int(d3.rigid_triangles),
            "max_edge_angle_deg": float(d3.max_edge_angle_deg),
            "seconds_per_angle": float(d3.seconds_per_angle),
            "setup_seconds": float(d3.setup_seconds)}


def run_check(design, stage, *, parts_dir=None, parts_label: str | None = None,
              foreign_parts: bool = False, rs=None, log=print, progress: bool = False):
    """Check ``design`` and write check.json, junit.xml and the plots into ``stage``.

    ``parts_dir``: a folder with the STEP files to check in 3D (else the parts are built),
    verified first of all (:func:`verify_parts`: the files there, unchanged, built from
    ``design``; ``foreign_parts`` allows others with a warning);
    ``parts_label``: how the report names them (default: the folder);
    ``rs``: the design's rigid section, if computed. Returns the report.
    """
    # --parts first of all: a wrong folder is refused before any 2D work (or import)
    found = None if parts_dir is None else verify_parts(
        design, parts_dir, foreign_parts=foreign_parts, log=log)
    from hd_cad.check.plots import plot_check_angles, plot_worst_pose
    from hd_cad.check.report import angles_3d_index, build_report
    from hd_cad.check.engine2d import check_2d, tooth_cell, wave_angles_rad
    from hd_cad.sections.rigid import rigid_gear_section
    from hd_cad.cli.writers import _clean

    s = design.check
    s.check(design.gear)
    rs = rs or rigid_gear_section(design)
    cell = tooth_cell(design)
    log(f"hd-cad check: 2D, {design.gear.z_flexspline} teeth at {s.angles} angles x "
        f"{s.sections} sections")
    idx = angles_3d_index(s.angles, s.angles_3d)
    t0 = time.perf_counter()
    d2 = check_2d(design, rs, cell=cell, area_angles=idx)    # areas where 3D compares
    t2 = time.perf_counter() - t0
    d3, t3, mesh_info = None, None, {}
    if s.angles_3d > 0:
        from hd_cad.check.engine3d import check_3d, prepare_flexspline
        t0 = time.perf_counter()
        meshes = _meshes(design, found, rs, log)
        source = "built from the design" if found is None else _parts_source(found,
                                                                             parts_label)
        log(f"hd-cad check: 3D, meshes at {len(idx)} angles")
        flex = prepare_flexspline(design, meshes["flexspline"], z_sections_mm=d2.z_mm)
        d3 = check_3d(design, flex, meshes["rigid_gear"], wave_angles_rad(s.angles)[idx],
                      d2.z_mm, progress=_bar(progress, len(idx)))
        t3 = time.perf_counter() - t0
        mesh_info = _mesh_info(d3, s.mesh_tolerance_mm)
    else:
        source = "2D only (no 3D angles)"
    report = build_report(s, d2, d3, parts_source=source, seconds_2d=t2, seconds_3d=t3,
                          mesh_info=mesh_info)
    data = report.to_dict()
    if found is not None:
        data["parts_provenance"] = found.to_dict()
    stage.write_json("check.json", _clean(data))
    stage.write_text("junit.xml", report.junit_xml())
    stage.save_figure("check_angles.png", plot_check_angles(d2, s, d3))
    worst = min(report.cases, key=lambda c: c.min_clearance_mm)
    stage.save_figure("check_worst_pose.png", plot_worst_pose(
        design, rs, cell, math.radians(worst.angle_deg), worst.z_mm, worst.worst_tooth,
        worst.min_clearance_mm))
    return report


def _bar(show: bool, total: int):
    """A tqdm progress callback (done, total) when ``show``, else None."""
    if not show:
        return None
    from tqdm import tqdm
    bar = tqdm(total=total, desc="hd-cad check 3D", unit="angle", file=sys.stderr)

    def update(done: int, _total: int) -> None:
        bar.update(done - bar.n)
        if done >= total:
            bar.close()
    return update


def summary_line(report) -> str:
    w = min(report.cases, key=lambda c: c.min_clearance_mm)
    verdict = "PASS" if report.passed else f"FAIL ({len(report.failed)} of " \
                                          f"{len(report.cases)} cases)"
    return (f"interference check {verdict}: least clearance {1e3 * w.min_clearance_mm:.3f} um "
            f"(tooth {w.worst_tooth} at {w.angle_deg:.2f} deg, z = {w.z_mm:.2f} mm), teeth in "
            f"contact {min(c.teeth_in_contact for c in report.cases)}.."
            f"{max(c.teeth_in_contact for c in report.cases)}")


def cmd_check(args) -> int:
    from hd_cad import api
    from hd_cad.io.design_file import load_design
    from hd_cad.cli.output import staged_output

    design = settings_from_args(load_design(args.design), args)
    foreign = getattr(args, "foreign_parts", False)
    if foreign and args.parts_dir is None:
        raise OptionError("--foreign-parts needs --parts DIR")
    api.profile(design)
    with staged_output(args.out) as stage:    # run_check verifies --parts first of all
        report = run_check(design, stage, parts_dir=args.parts_dir, foreign_parts=foreign,
                           log=lambda t: print(t, file=sys.stderr, flush=True),
                           progress=sys.stderr.isatty())
    print(summary_line(report) + f"; wrote {args.out}/check.json, junit.xml, "
          "check_angles.png, check_worst_pose.png")
    return 0 if report.passed else EXIT_INTERFERENCE

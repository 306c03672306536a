"""``hd-cad build``: the drive's parts as STEP, STL and DXF files, from a design."""

from __future__ import annotations

import argparse
import os
import time

from hd_cad.cli.argtypes import number_above

PARTS: tuple[str, ...] = ("flexspline", "rigid_gear", "wave_generator")
FORMATS: tuple[str, ...] = ("step", "stl", "dxf")
#: STL chord tolerance (mm, absolute) unless --stl-tolerance says otherwise.
STL_TOLERANCE_MM = 0.01


def _choices(allowed: tuple[str, ...], option: str):
    def parse(text: str) -> tuple[str, ...]:
        items = tuple(t.strip() for t in text.split(",") if t.strip())
        bad = [t for t in items if t not in allowed]
        if bad or not items:
            raise argparse.ArgumentTypeError(
                f"{option} takes a comma-separated list of {', '.join(allowed)}; got {text!r}")
        return items
    return parse


_positive_mm = number_above(0.0, inclusive=False)


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--parts", type=_choices(PARTS, "--parts"), default=PARTS,
                   help="comma-separated parts (default: all three)")
    p.add_argument("--formats", type=_choices(FORMATS, "--formats"), default=FORMATS,
                   help="comma-separated formats (default: step,stl,dxf)")
    p.add_argument("--stl-tolerance", type=_positive_mm, default=STL_TOLERANCE_MM, metavar="MM",
                   help=f"absolute STL chord tolerance in mm (default {STL_TOLERANCE_MM})")


def default_args() -> argparse.Namespace:
    """The options of a plain ``hd-cad build``: every part, every format (``run`` builds
    with these)."""
    return argparse.Namespace(parts=PARTS, formats=FORMATS, stl_tolerance=STL_TOLERANCE_MM)


def build_parts(design, parts: tuple[str, ...], log=print, points=None) -> dict:
    """The requested parts: {name: (transverse section, solid, info)}; ``points``: the
    design's conjugate points if already solved (the rigid gear needs them)."""
    from hd_cad.cad.parts import flexspline_solid, rigid_gear_solid, wave_generator_cam_solid
    from hd_cad.sections.cam import cam_outline
    from hd_cad.sections.flexspline import ring_section
    from hd_cad.model.profile import tooth_geometry
    from hd_cad.sections.rigid import rigid_gear_section

    out = {}
    for name in parts:
        t0 = time.perf_counter()
        if name == "flexspline":
            whole = ring_section(design.gear, tooth_geometry(design.gear, design.tooth))
            solid = flexspline_solid(design)
            info = {"kind": design.flexspline.kind}
        elif name == "rigid_gear":
            rs = rigid_gear_section(design, points=points)
            whole = rs.section
            solid = rigid_gear_solid(design, section=rs)
            info = dict(worst_flank_deviation_mm=rs.worst_deviation_mm,
                        worst_conjugate_deviation_mm=rs.worst_conjugate_deviation_mm,
                        flank=rs.spec.flank, backlash_mm=rs.spec.backlash_mm,
                        tip_radius_mm=rs.tip_radius_mm, root_radius_mm=rs.root_radius_mm,
                        outer_radius_mm=rs.outer_radius_mm)
        else:
            cam = cam_outline(design, design.wave_generator.bearing_radial_thickness_mm)
            whole = cam.section
            solid = wave_generator_cam_solid(design, outline=cam)
            info = dict(worst_outline_deviation_mm=cam.worst_deviation_mm,
                        major_radius_mm=cam.major_radius_mm, minor_radius_mm=cam.minor_radius_mm,
                        offset_from_neutral_line_mm=cam.offset_mm)
        area = whole.area()
        info.update(section_area_mm2=area, expected_volume_mm3=expected_volume_mm3(
            design, name, solid_section_area=area), build_s=time.perf_counter() - t0)
        log(f"hd-cad build: {name} built ({info['build_s']:.2f} s)")
        out[name] = (whole, solid, info)
    return out


def expected_volume_mm3(design, name: str, solid_section_area: float) -> float:
    """The volume a part must have, computed without the kernel: the transverse section's
    exact area times the face width (a cup or chamfers add their own analytic terms).

    The cup flexspline adds its body (tube, diaphragm and hub, less the hub bore and the
    bolt holes): :func:`hd_cad.sections.cup.cup_volume_mm3`. The rigid gear loses its
    outer chamfers: :func:`hd_cad.sections.rigid.chamfer_volume_mm3`."""
    volume = solid_section_area * design.gear.face_width_mm
    if name == "flexspline" and design.flexspline.kind == "cup":
        from hd_cad.sections.cup import cup_volume_mm3
        volume += cup_volume_mm3(design)
    if name == "rigid_gear":    # the two 45-degree outer chamfers, exact by Pappus
        from hd_cad.sections.rigid import chamfer_volume_mm3
        volume -= chamfer_volume_mm3(design)
    return volume


def run(args, stage, design, log=print) -> dict:
    """Build and write everything into the staging folder; returns the build summary."""
    from hd_cad import __version__
    from hd_cad.cad import kernel
    from hd_cad.cad.export import export_assembly_step, export_step, export_stl
    from hd_cad.io.dxf import section_to_dxf
    from hd_cad.io.provenance import SIDECAR, design_fingerprint, parts_record

    macro = "step" in args.formats and set(args.parts) == set(PARTS)
    points = _conjugate_points(design) if macro else None
    built = build_parts(design, tuple(args.parts), log, points=points)
    design_sha = design_fingerprint(design)["sha256"]
    summary = {"stl_tolerance_mm": args.stl_tolerance, "formats": list(args.formats),
               "design_sha256": design_sha, "parts": {}}
    written: dict[str, object] = {}     # file name -> path, for parts.json

    def out(name: str):
        written[name] = stage.path(name)
        return written[name]

    def header(what: str) -> list[str]:     # the STEP FILE_DESCRIPTION, for people
        return [f"hd_cad {__version__}: {what}", "built from the design with sha256",
                design_sha, f"(see {SIDECAR} beside this file)"]

    for name, (_, solid, info) in built.items():
        info["volume_mm3"] = kernel.volume(solid.wrapped)
        info["volume_rel_error"] = info["volume_mm3"] / info["expected_volume_mm3"] - 1.0
        t0 = time.perf_counter()
        if "step" in args.formats:
            export_step(solid, out(f"{name}.step"), name, description=header(name))
        if "stl" in args.formats:
            export_stl(solid, out(f"{name}.stl"), args.stl_tolerance)
        info["write_s"] = time.perf_counter() - t0
        summary["parts"][name] = info
    if "step" in args.formats and len(built) > 1:
        export_assembly_step({n: b[1] for n, b in built.items()}, out("assembly.step"),
                             description=header("assembly"))
    if "dxf" in args.formats:   # the whole outlines, without the sector cuts
        layers = {n: b[0] for n, b in built.items()}
        summary["dxf_entities"] = section_to_dxf(layers, out("profiles.dxf"))
    # what the files were built from, read by hd-cad check --parts (hd_cad.io.provenance)
    stage.write_json(SIDECAR, parts_record(design, written))
    if macro:                   # the FreeCAD macro needs all three STEP files beside it
        summary["freecad_macro"] = _write_freecad_macro(args, stage, design, points, log)
    return summary


def _conjugate_points(design):
    from hd_cad.model.conjugate import solve
    return solve(design)


def _write_freecad_macro(args, stage, design, points, log) -> str | None:
    """Write the FreeCAD macro beside the STEP files; None (and a log line) if the design's
    metrics cannot be computed."""
    from hd_cad import api
    from hd_cad.errors import HdCadError
    from hd_cad.cli.freecad_cmd import write_macro
    try:
        metrics = api.metrics(design, points)
    except HdCadError as err:
        log(f"hd-cad build: FreeCAD macro not written: {err}")
        return None
    out = getattr(args, "out", None)
    name = write_macro(stage, design, metrics, source=getattr(args, "design", None),
                       folder=None if out is None else os.path.abspath(out))
    log(f"hd-cad build: FreeCAD macro {name} written beside the STEP files")
    return name

"""Speed of the interference checks: the 2D engine on exact sections and the 3D mesh engine.

    python benchmarks/bench_check.py [--angles N] [--angles-3d N] [--sections M]
                                     [--refine] [--convergence] [--no-cup]

For the paper's ring design and for the same design as a coning cup: the 2D check of all
teeth (``check_2d``, 360 angles x 3 sections by default, overlap areas on), then the 3D
check at 36 angles with the meshes built once (building the solids, meshing them and
preparing the flexspline mesh timed apart), the time per angle, the triangle counts and
the process's peak memory. Targets on this machine: 2D <= 5 s, 3D <= 60 s. The cup with
each ``coning_compensation`` ("none", "rigid", "axial") at ``--cup-sections`` (9):
2D <= 10 s, 3D <= 30 s.

``--refine``: on the ring at k = 1.05 (rigid gear made for k = 1, so that it overlaps),
the overlap volume, triangles and time per angle without refinement, with the cells split
and with edges refined to 0.5 and 0.2 degrees; and ``warp_batch`` against rebuilding the
manifold from new vertices. ``--convergence``: the same case's 3D/2D volume ratio at mesh
tolerances 0.01, 0.005 and 0.002 mm (2D areas from polygons at 1e-5 mm).
"""

from __future__ import annotations

import argparse
import resource
import time
from dataclasses import replace

import numpy as np

from hd_cad.cad.mesh import tessellate
from hd_cad.cad.parts import flexspline_solid, rigid_gear_solid
from hd_cad.io.design_file import load_default_design
from hd_cad.check.deformation import deform_xyz
from hd_cad.check.compensation import section_teeth
from hd_cad.check.engine2d import check_2d, wave_angles_rad
from hd_cad.check.engine3d import check_3d, prepare_flexspline, slab_widths_mm
from hd_cad.check.mesh import Mesh, to_manifold as _manifold
from hd_cad.sections.rigid import rigid_gear_section


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def replace_args(args, **kw):
    out = argparse.Namespace(**vars(args))
    for k, v in kw.items():
        setattr(out, k, v)
    return out


def run_case(name: str, design, rs, rigid_mesh, args, targets=(5.0, 60.0)) -> None:
    print(f"\n== {name}")
    c2, t2 = _timed(lambda: check_2d(design, rs, n_angles=args.angles,
                                     n_sections=args.sections, teeth=section_teeth(design)))
    print(f"2D: {args.angles} angles x {args.sections} sections x "
          f"{design.gear.z_flexspline} teeth: {t2:.2f} s (target <= {targets[0]:g} s), "
          f"{1e3 * t2 / args.angles:.2f} ms per angle; max penetration "
          f"{c2.penetration_mm.max():.4f} mm, min clearance {c2.min_clearance_mm.min():.4f} mm")
    n_pen = int((c2.clearance_mm < 0.0).sum())
    if n_pen:
        _, t_no = _timed(lambda: check_2d(design, rs, n_angles=args.angles,
                                          n_sections=args.sections, areas=False,
                                          teeth=section_teeth(design)))
        print(f"    of which overlap areas of the {n_pen} penetrating tooth poses: "
              f"{t2 - t_no:.2f} s (distances alone {t_no:.2f} s; hd-cad check computes "
              "the areas only at its 3D angles)")
    solid, t_build = _timed(lambda: flexspline_solid(design))
    (v, f), t_mesh = _timed(lambda: tessellate(solid, design.check.mesh_tolerance_mm))
    flex = Mesh(v, f)
    prepared, t_prep = _timed(lambda: prepare_flexspline(design, flex, z_sections_mm=c2.z_mm))
    print(f"flexspline: built {t_build:.2f} s, meshed {t_mesh:.2f} s ({flex.n_triangles} "
          f"triangles, largest edge angle {flex.max_edge_angle_deg():.3f} deg), prepared "
          f"{t_prep:.2f} s ({prepared.n_triangles} triangles, largest edge angle "
          f"{prepared.max_edge_angle_deg:.3f} deg, z levels "
          f"{[round(float(z), 3) for z in prepared.z_levels_mm]})")
    thetas = wave_angles_rad(args.angles_3d)
    c3, t3 = _timed(lambda: check_3d(design, prepared, rigid_mesh, thetas,
                                     c2.z_mm))
    print(f"3D: {args.angles_3d} angles: {t3:.2f} s (target <= {targets[1]:g} s), "
          f"{c3.seconds_per_angle:.3f} s per angle, setup {c3.setup_seconds:.2f} s; "
          f"flexspline {c3.flex_triangles} / rigid {c3.rigid_triangles} triangles")
    print(f"    overlap volume max {c3.overlap_volume_mm3.max():.4f} mm^3 (threshold "
          f"{design.check.overlap_volume_threshold_mm3}), per section max "
          f"{np.round(c3.section_volume_mm3.max(axis=0), 4)} mm^3, depth max "
          f"{c3.depth_mm.max():.4f} mm (2D {c2.penetration_mm.max():.4f} mm)")
    print(f"peak memory so far: {_peak_mb():.0f} MB")


def refine_study(design, rs, rigid_mesh) -> None:
    d = replace(design, wave_generator=replace(design.wave_generator,
                                               deformation_coefficient=1.05))
    flex = Mesh(*tessellate(flexspline_solid(d), d.check.mesh_tolerance_mm))
    thetas = wave_angles_rad(6)
    print("\n== refinement (ring, k = 1.05 against a rigid gear for k = 1, 6 angles)")
    base = None
    for label, kw in (("none", {}), ("cells", {"cell_split": True}),
                      ("0.5 deg", {"refine_angle_deg": 0.5}),
                      ("0.2 deg", {"refine_angle_deg": 0.2})):
        p, t_prep = _timed(lambda kw=kw: prepare_flexspline(d, flex, **kw))
        c3 = check_3d(d, p, rigid_mesh, thetas, depths=False)
        vol = c3.overlap_volume_mm3
        base = vol if base is None else base
        print(f"{label:8s}: {p.n_triangles:7d} triangles, largest edge angle "
              f"{p.max_edge_angle_deg:.3f} deg, prepared {t_prep:.2f} s, "
              f"{c3.seconds_per_angle:.3f} s per angle, volume {vol.mean():.6f} mm^3 "
              f"(relative change {np.abs(vol / base - 1.0).max():.1e}), peak "
              f"{_peak_mb():.0f} MB")
    m = _manifold(flex, "flexspline")
    rigid = _manifold(rigid_mesh, "rigid")
    n = 12
    _, t_warp = _timed(lambda: [(m.warp_batch(lambda x, t=t: deform_xyz(d, t, x)) ^ rigid)
                                .volume() for t in wave_angles_rad(n)])
    _, t_new = _timed(lambda: [(_manifold(Mesh(deform_xyz(d, t, flex.vertices), flex.faces),
                                          "f") ^ rigid).volume() for t in wave_angles_rad(n)])
    print(f"warp_batch + intersection {t_warp / n:.3f} s per angle; rebuilding the "
          f"manifold + intersection {t_new / n:.3f} s per angle")


def convergence_study(design, rs) -> None:
    d = replace(design, wave_generator=replace(design.wave_generator,
                                               deformation_coefficient=1.05))
    ref = check_2d(replace(d, check=replace(d.check, mesh_tolerance_mm=1e-5)), rs, n_angles=4)
    flex_solid = flexspline_solid(d)
    rigid_solid = rigid_gear_solid(design, section=rs)
    print("\n== convergence (ring, k = 1.05; 3D slab volume / (2D area x slab width))")
    for tol in (0.01, 0.005, 0.002):
        flex = Mesh(*tessellate(flex_solid, tol))
        rigid = Mesh(*tessellate(rigid_solid, tol))
        c3 = check_3d(replace(d, check=replace(d.check, mesh_tolerance_mm=tol)),
                      prepare_flexspline(d, flex), rigid, wave_angles_rad(4), ref.z_mm)
        ratio = c3.section_volume_mm3 / (ref.overlap_area_mm2 * slab_widths_mm(d, ref.z_mm))
        print(f"{tol} mm: {flex.n_triangles} + {rigid.n_triangles} triangles, "
              f"{c3.seconds_per_angle:.3f} s per angle, ratio {ratio.min():.4f}..."
              f"{ratio.max():.4f}, depth {c3.section_depth_rigid_mm.min():.5f}..."
              f"{c3.section_depth_rigid_mm.max():.5f} mm (2D "
              f"{ref.penetration_mm.min():.5f}...{ref.penetration_mm.max():.5f})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--angles", type=int, default=360)
    ap.add_argument("--angles-3d", type=int, default=36)
    ap.add_argument("--sections", type=int, default=3)
    ap.add_argument("--refine", action="store_true")
    ap.add_argument("--convergence", action="store_true")
    ap.add_argument("--cup-sections", type=int, default=9)
    ap.add_argument("--no-cup", action="store_true")
    args = ap.parse_args()

    design = load_default_design()
    rs, t_rs = _timed(lambda: rigid_gear_section(design))
    rigid_solid, t_rb = _timed(lambda: rigid_gear_solid(design, section=rs))
    (v, f), t_rm = _timed(lambda: tessellate(rigid_solid, design.check.mesh_tolerance_mm))
    rigid_mesh = Mesh(v, f)
    print(f"rigid gear: section {t_rs:.2f} s, solid {t_rb:.2f} s, meshed {t_rm:.2f} s at "
          f"{design.check.mesh_tolerance_mm} mm ({rigid_mesh.n_triangles} triangles)")
    run_case("paper design, ring flexspline (backlash 0.02 mm)", design, rs, rigid_mesh, args)
    if not args.no_cup:
        cup_args = replace_args(args, sections=args.cup_sections)
        for method, what in (("none", "no compensation, so it overlaps"),
                             ("rigid", "a rigid gear clearing every station"),
                             ("axial", "the tooth lowered/thinned along the face")):
            cup = replace(design, flexspline=replace(design.flexspline, kind="cup",
                                                     coning_compensation=method))
            if method == "rigid":
                c_rs, t_crs = _timed(lambda: rigid_gear_section(cup))
                c_solid = rigid_gear_solid(cup, section=c_rs)
                c_mesh = Mesh(*tessellate(c_solid, design.check.mesh_tolerance_mm))
                print(f"\nrigid gear clearing the cup's stations: section {t_crs:.2f} s")
            else:
                c_rs, c_mesh = rs, rigid_mesh
            if method == "axial":
                from hd_cad.check.compensation import compensation
                _, t_comp = _timed(lambda: compensation(cup))
                print(f"\naxial compensation designed in {t_comp:.2f} s")
            run_case(f"paper design as a coning cup, coning_compensation = {method!r} "
                     f"({what})", cup, c_rs, c_mesh, cup_args, targets=(10.0, 30.0))
    if args.refine:
        refine_study(design, rs, rigid_mesh)
    if args.convergence:
        convergence_study(design, rs)


if __name__ == "__main__":
    main()

"""The 3D check's boolean: manifold3d called directly against trimesh's manifold engine.

    python benchmarks/bench_boolean.py [--angles N] [--repeat R]

On the check's real meshes (the paper design's flexspline and rigid gear, tessellated at
the design's mesh tolerance, the flexspline prepared as ``check_3d`` prepares it), at N
wave-generator angles over half a turn (default 36, the design's 3D angles), per angle:

* **direct** (what :func:`hd_cad.check.engine3d.check_3d` does): both
  ``manifold3d.Manifold`` built once; the flexspline's vertices moved by
  ``Manifold.warp_batch``; ``warped ^ rigid``; its volume;
* **trimesh**: the vertices deformed in numpy, a ``trimesh.Trimesh`` of them, then
  ``trimesh.boolean.intersection([flex, rigid], engine="manifold")`` (which converts both
  meshes to manifolds, in float32, on every call, and checks that they are volumes
  unless ``check_volume=False``); its volume;
* **trimesh, no volume check**: the same with ``check_volume=False``.

Two poses: the paper design (no overlap) and the same flexspline at k = 1.05 against the
rigid gear made for k = 1 (overlaps at every angle). Prints the seconds per angle (best of
R runs), the ratio to direct, and the largest difference of the overlap volumes.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np


def _best(fn, repeat: int):
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return out, best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--angles", type=int, default=36)
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args(argv)

    import trimesh
    from trimesh.boolean import intersection

    from hd_cad.cad.mesh import part_meshes
    from hd_cad.check.deform3d import deform_vertices
    from hd_cad.check.deformation import section_positions_mm
    from hd_cad.check.engine2d import wave_angles_rad
    from hd_cad.check.engine3d import prepare_flexspline
    from hd_cad.check.mesh import to_manifold
    from hd_cad.check.run import to_trimesh
    from hd_cad.io.design_file import load_default_design
    from hd_cad.sections.rigid import rigid_gear_section

    d = load_default_design()
    t0 = time.perf_counter()
    flex, rigid = part_meshes(d, section=rigid_gear_section(d))
    prepared = prepare_flexspline(d, flex, z_sections_mm=section_positions_mm(
        d, d.check.sections))
    print(f"meshes built in {time.perf_counter() - t0:.2f} s: flexspline "
          f"{prepared.n_triangles} triangles (prepared), rigid gear {rigid.n_triangles}; "
          f"trimesh {trimesh.__version__}; {args.angles} angles, best of {args.repeat}")
    thetas = wave_angles_rad(args.angles)
    faces = prepared.mesh.faces
    rigid_tm = to_trimesh(rigid)

    for name, design in (("paper design (k = 1, no overlap)", d),
                         ("k = 1.05 against the k = 1 rigid gear (overlap)",
                          replace(d, wave_generator=replace(d.wave_generator,
                                                            deformation_coefficient=1.05)))):
        base = to_manifold(prepared.mesh, "flexspline")
        rig = to_manifold(rigid, "rigid gear")

        def direct():
            out = []
            for th in thetas:
                w = base.warp_batch(lambda x, th=th: deform_vertices(design, float(th), x))
                o = w ^ rig
                out.append(0.0 if o.is_empty() else o.volume())
            return np.array(out)

        def via_trimesh(check_volume=True):
            out = []
            for th in thetas:
                f = trimesh.Trimesh(deform_vertices(design, float(th), prepared.mesh.vertices),
                                    faces, process=False)
                o = intersection([f, rigid_tm], engine="manifold", check_volume=check_volume)
                out.append(float(o.volume) if len(o.faces) else 0.0)
            return np.array(out)

        def deform_only():
            return [deform_vertices(design, float(th), prepared.mesh.vertices)
                    for th in thetas]

        v_d, t_d = _best(direct, args.repeat)
        v_t, t_t = _best(via_trimesh, args.repeat)
        v_n, t_n = _best(lambda: via_trimesh(False), args.repeat)
        _, t_def = _best(deform_only, args.repeat)
        n = len(thetas)
        print(f"\n== {name}: overlap volume {v_d.min():.6g}..{v_d.max():.6g} mm^3")
        print(f"  deformation alone (numpy)          {1e3 * t_def / n:7.1f} ms per angle")
        print(f"  direct manifold3d (warp_batch, ^)  {1e3 * t_d / n:7.1f} ms per angle  "
              f"({t_d:.2f} s)")
        print(f"  trimesh engine='manifold'          {1e3 * t_t / n:7.1f} ms per angle  "
              f"({t_t:.2f} s, {t_t / t_d:.2f}x direct); volumes differ by up to "
              f"{np.abs(v_t - v_d).max():.3g} mm^3")
        print(f"  trimesh, check_volume=False        {1e3 * t_n / n:7.1f} ms per angle  "
              f"({t_n:.2f} s, {t_n / t_d:.2f}x direct); volumes differ by up to "
              f"{np.abs(v_n - v_d).max():.3g} mm^3")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

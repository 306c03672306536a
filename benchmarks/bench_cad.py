"""Speed of the CAD layer: build, check, STEP export, STEP re-import and STL export.

    python benchmarks/bench_cad.py [--no-peers] [--out DIR]

Times, in one run: the flexspline (20 glued sectors, the default, and 1 sector), the wave
generator cam and, when :mod:`hd_cad.sections.rigid` is importable, the rigid gear (its 2D
section timed separately); then the peers' 200-tooth involute spur gears at module 0.5 and
the same face width, built, checked and written to STEP, if ``py-gearworks`` and
``bd-warehouse`` are installed. Prints the issue's targets (flexspline and rigid gear
built, checked and written as STEP and STL in <= 10 s together; each STEP re-imported in
<= 3 s) and the ratios peer / hd_cad.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

from hd_cad.cad import inspect, kernel
from hd_cad.cad.export import export_step, export_stl, import_step
from hd_cad.cad.parts import flexspline_solid, rigid_gear_solid, wave_generator_cam_solid
from hd_cad.io.design_file import load_default_design

STL_TOLERANCE_MM = 0.01


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def _valid(shape) -> bool:
    try:
        inspect.check_valid(shape.wrapped, "part")
        return True
    except kernel.CadError:
        return False


def _pipeline(name: str, build, out: Path, stl: bool = True) -> dict:
    """Build (without the check), check, write STEP, re-import it, write STL."""
    solid, t_build = _timed(build)
    valid, t_check = _timed(lambda: _valid(solid))
    step = out / f"{name}.step"
    _, t_step = _timed(lambda: export_step(solid, step, name))
    back, t_import = _timed(lambda: import_step(step))
    t_stl = math.nan
    if stl:
        _, t_stl = _timed(lambda: export_stl(solid, out / f"{name}.stl", STL_TOLERANCE_MM))
    v, v_back = inspect.volume(solid.wrapped), inspect.volume(back.wrapped)
    return {"name": name, "build": t_build, "check": t_check, "step": t_step,
            "import": t_import, "stl": t_stl, "valid": valid,
            "faces": len(inspect.face_kinds(solid.wrapped)),
            "step_mb": step.stat().st_size / 1e6, "volume_back_rel": abs(v_back - v) / v}


def _row(r: dict) -> str:
    total = r["build"] + r["check"] + r["step"] + (0.0 if math.isnan(r["stl"]) else r["stl"])
    stl = "    -" if math.isnan(r["stl"]) else f"{r['stl']:5.2f}"
    return (f"{r['name']:<28} {r['build']:6.2f} {r['check']:6.2f} {r['step']:6.2f} "
            f"{r['import']:7.2f} {stl} {total:7.2f}   {'yes' if r['valid'] else 'NO':>5} "
            f"{r['faces']:6d} {r['step_mb']:6.1f}  {r['volume_back_rel']:.1e}")


HEADER = (f"{'part':<28} {'build':>6} {'check':>6} {'STEP':>6} {'import':>7} {'STL':>5} "
          f"{'total':>7}   {'valid':>5} {'faces':>6} {'MB':>6}  dV(import)")


def _rigid_gear(design):
    """(section seconds, the rigid section) of the rigid gear."""
    from hd_cad.sections.rigid import rigid_gear_section
    rs, t = _timed(lambda: rigid_gear_section(design))
    return t, rs


def _peers(out: Path, width: float) -> list[dict]:
    rows = []
    try:
        import py_gearworks as pg

        def build_pg():
            return pg.SpurGear(number_of_teeth=200, module=0.5, height=width).build_part()

        rows.append(_pipeline("py_gearworks SpurGear z200", build_pg, out, stl=False))
    except ImportError as err:
        print(f"py_gearworks not installed ({err}): pip install py-gearworks")
    try:
        from bd_warehouse.gear import SpurGear

        def build_bd():
            return SpurGear(module=0.5, tooth_count=200, pressure_angle=20.0,
                            thickness=width, root_fillet=0.1)

        rows.append(_pipeline("bd_warehouse SpurGear z200", build_bd, out, stl=False))
    except ImportError as err:
        print(f"bd_warehouse not installed ({err}): pip install bd-warehouse")
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-peers", action="store_true", help="skip py_gearworks/bd_warehouse")
    parser.add_argument("--out", type=Path, default=None, help="keep the files in DIR")
    args = parser.parse_args(argv)
    design = load_default_design()
    width = design.gear.face_width_mm
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        rows = [
            _pipeline("flexspline (20 sectors)",
                      lambda: flexspline_solid(design, check=False), out),
            _pipeline("flexspline (1 sector)",
                      lambda: flexspline_solid(design, 1, check=False), out),
            _pipeline("wave_generator_cam",
                      lambda: wave_generator_cam_solid(design, check=False), out),
        ]
        t_section, rs = _rigid_gear(design)
        rows.append(_pipeline("rigid_gear (20 sectors)",
                              lambda: rigid_gear_solid(design, section=rs, check=False), out))
        peers = [] if args.no_peers else _peers(out, width)
        print(f"hd_cad CAD benchmark (seconds; STL at {STL_TOLERANCE_MM} mm; build excludes "
              "the check)")
        print(HEADER)
        for r in rows + peers:
            print(_row(r))
        flex = rows[0]

        def total(r):
            return r["build"] + r["check"] + r["step"] + r["stl"]

        print()
        both = total(flex) + total(rows[3]) + t_section
        print(f"target: flexspline + rigid gear built, checked, STEP + STL: {both:.2f} s "
              f"(rigid 2D section {t_section:.2f} s included) -> "
              f"{'OK' if both <= 10 else 'MISSED'} (<= 10 s)")
        imports = [flex["import"], rows[3]["import"]]
        print(f"target: STEP re-import <= 3 s each: "
              f"{', '.join(f'{t:.2f}' for t in imports)} s -> "
              f"{'OK' if max(imports) <= 3 else 'MISSED'}")

        def written(r):
            return r["build"] + r["check"] + r["step"]

        for p in peers:
            print(f"{p['name']}: build {p['build'] / flex['build']:.2f}x, build+check+STEP "
                  f"{written(p) / written(flex):.2f}x hd_cad flexspline's time; "
                  f"valid: {'yes' if p['valid'] else 'NO'}")


if __name__ == "__main__":
    main()

"""The shop pack's figures: the re-cut deviation on the working flank under refinement,
and the time of each stage.

    python benchmarks/bench_shop.py [--tooth paper|optimum|both] [--pancake]

For the flexspline (hob rack) and each internal gear (shaper cutter, the default z_c) of
the paper design and its GA optimum (seed 1, tests/golden/paper.json): the worst re-cut
deviation at the default sampling and at twice and four times as many points (converged
when the three agree), the pin dimension, and the time of each stage of ``hd-cad shop``
(the gears, the cutters, the re-cuts, the cutter checks and tables, the pins, the
inspection points, the files).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from hd_cad.api import default_design
from hd_cad.io.design_file import load_design
from hd_cad.io.staging import staged_output
from hd_cad.io.templates import templates_dir
from hd_cad.shop.gears import shop_gears
from hd_cad.shop.hob import hob_rack, recut_flexspline
from hd_cad.shop.inspection import flank_points
from hd_cad.shop.pins import pin_dimension
from hd_cad.shop.run import shop
from hd_cad.shop.shaper import (cutter_check, cutter_table, default_cutter_teeth,
                                recut_internal, scan_teeth, shaper_cutter)
from hd_cad.shop.write import write_shop

ROOT = Path(__file__).resolve().parents[1]


def _designs(which: str, pancake: bool):
    d = default_design()
    out = []
    if which in ("paper", "both"):
        out.append(("paper", d))
    if which in ("optimum", "both"):
        x = json.loads((ROOT / "tests" / "golden" / "paper.json").read_text())["ga_optima"][0]["x"]
        out.append(("GA optimum", d.with_tooth(replace(d.tooth, **x))))
    if pancake:
        out.append(("pancake", load_design(templates_dir() / "designs" / "pancake_example.toml")))
    return out


def _timed(fn, *a, **k):
    t = time.perf_counter()
    r = fn(*a, **k)
    return r, time.perf_counter() - t


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tooth", default="both", choices=("paper", "optimum", "both"))
    ap.add_argument("--pancake", action="store_true", help="also the pancake example")
    args = ap.parse_args(argv)
    print("| design | gear | tool | worst re-cut (um): default / 2x / 4x sampling | "
          "pin (mm) | M (mm) |")
    print("|---|---|---|---|---|---|")
    for label, d in _designs(args.tooth, args.pancake):
        for g in shop_gears(d):
            worst = []
            if not g.internal:
                tool = "hob rack"
                for k in (1, 2, 4):
                    rack = hob_rack(g, n_samples=600 * k)
                    worst.append(recut_flexspline(g, rack, n=1500 * k).worst_working_deviation_mm)
            else:
                z_c = default_cutter_teeth(g)
                tool = f"shaper cutter z_c = {z_c}"
                for k in (1, 2, 4):
                    c = shaper_cutter(g, z_c, n_per_piece=400 * k)
                    worst.append(recut_internal(g, c, n=3001 * k).worst_working_deviation_mm)
            p = pin_dimension(g)
            print(f"| {label} | {g.label} | {tool} | "
                  f"{' / '.join(f'{1e3 * w:.4f}' for w in worst)} | {p.pin_diameter_mm:g} | "
                  f"{p.dimension_mm:.6f} |")
    print()
    print("Time of each stage (s), default settings:")
    for label, d in _designs(args.tooth, args.pancake):
        gears, t_gears = _timed(shop_gears, d)
        print(f"- {label}: the gears (conjugate points, sections) {t_gears:.2f}")
        for g in gears:
            _, t_pins = _timed(pin_dimension, g)
            _, t_pts = _timed(flank_points, g, d.shop.inspection_points)
            if not g.internal:
                rack, t_tool = _timed(hob_rack, g)
                _, t_cut = _timed(recut_flexspline, g, rack)
                print(f"  - {g.label}: rack {t_tool:.2f}, re-cut {t_cut:.2f}, pins {t_pins:.2f},"
                      f" points {t_pts:.2f}")
                continue
            z_c, t_default = _timed(default_cutter_teeth, g)
            c, t_tool = _timed(shaper_cutter, g, z_c)
            _, t_cut = _timed(recut_internal, g, c)
            _, t_check = _timed(cutter_check, g, c)
            _, t_table = _timed(cutter_table, g, scan_teeth(g))
            print(f"  - {g.label}: default z_c {t_default:.2f}, cutter {t_tool:.2f}, re-cut "
                  f"{t_cut:.2f}, check {t_check:.2f}, table of {len(scan_teeth(g))} z_c "
                  f"{t_table:.2f}, pins {t_pins:.2f}, points {t_pts:.2f}")
        result, t_all = _timed(shop, d)
        with tempfile.TemporaryDirectory() as tmp:
            with staged_output(Path(tmp) / "out") as stage:
                _, t_write = _timed(write_shop, stage, result, design_label=label)
        print(f"  - the whole shop() {t_all:.2f}, write_shop (DXF, CSV, JSON, plots, drawings) "
              f"{t_write:.2f}")


if __name__ == "__main__":
    main()

"""The coning compensations of the paper's cup compared section by section.

    python benchmarks/bench_coning.py [--sections 9] [--kind cup|hat] [--tooth paper|optimum]
                                      [--out DIR]

For each ``[flexspline] coning_compensation`` ("none", "rigid", "axial"): per axial section
the least clearance over 360 wave-generator angles, the penetration, the most teeth within
10 um, and the dual-conjugate interval on the rigid flank (hd_cad.check.coning); then the
time of the 2D check of all sections per method. Writes coning.md, coning.json and
coning.png into DIR (default: the current folder).
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

from hd_cad.check.coning import compare_compensations, plot_comparison
from hd_cad.design import VARIABLES
from hd_cad.io.design_file import load_default_design


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sections", type=int, default=9)
    ap.add_argument("--kind", default="cup", choices=("cup", "hat"))
    ap.add_argument("--tooth", default="optimum", choices=("paper", "optimum"),
                    help="the paper's tooth (no dual-conjugate interval: T = 0.047 mm) or "
                         "the GA optimum of seed 1 (the main job's; optimised here, ~10 s)")
    ap.add_argument("--out", type=Path, default=Path("."))
    args = ap.parse_args(argv)
    d = load_default_design()
    if args.tooth == "optimum":
        from hd_cad.optimize.optimizers import optimize
        d = d.with_tooth(d.tooth.with_vector(optimize(d, seed=1).x))
        print("tooth: the GA optimum (seed 1):", dict(zip(VARIABLES, d.tooth.as_vector())))
    d = replace(d, flexspline=replace(d.flexspline, kind=args.kind))
    t0 = time.perf_counter()
    cmp = compare_compensations(d, n_sections=args.sections, log=print)
    print(f"compared in {time.perf_counter() - t0:.1f} s")
    print(cmp.markdown())
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "coning.md").write_text(cmp.markdown())
    (args.out / "coning.json").write_text(json.dumps(cmp.to_dict(), indent=1))
    plot_comparison(cmp, args.out / "coning.png")
    for m, rows in cmp.rows.items():
        worst = min(r.least_clearance_mm for r in rows)
        print(f"{m}: {'passes' if worst >= 0 else 'FAILS'} at {len(rows)} sections "
              f"(least clearance {worst * 1e3:.2f} um)")


if __name__ == "__main__":
    main()

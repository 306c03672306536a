"""The 2D check's memory estimate (``hd_cad.resources``) against the measured peak.

    python benchmarks/bench_memory.py [--angles 100 1000 5000 20000] [--sections 1 3]

For the paper design, each (angles, sections) pair: the peak of numpy's and Python's
allocations during ``check_2d`` (tracemalloc), the estimate that ``hd-cad check`` compares
with the machine's available memory before it starts, their ratio, and the wall time.
The estimate must bound the peak (ratio >= 1) without refusing runs that fit (ratio ~ 1-3).
"""

from __future__ import annotations

import argparse
import time
import tracemalloc
from dataclasses import replace

from hd_cad.design import Design
from hd_cad.check.engine2d import check_2d
from hd_cad.resources import available_memory_bytes, check_2d_bytes
from hd_cad.sections.rigid import rigid_gear_section


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--angles", type=int, nargs="+", default=[100, 1000, 5000, 20000])
    ap.add_argument("--sections", type=int, nargs="+", default=[1, 3])
    a = ap.parse_args()
    d = Design()
    rs = rigid_gear_section(d)
    print(f"available memory now: {available_memory_bytes() / 2**30:.1f} GiB")
    print(f"{'angles':>7} {'sections':>8} {'peak MB':>9} {'estimate MB':>12} {'ratio':>6} "
          f"{'s':>7}")
    for n_angles in a.angles:
        for n_sections in a.sections:
            dd = replace(d, check=replace(d.check, angles=n_angles, angles_3d=0,
                                          sections=n_sections))
            tracemalloc.start()
            t0 = time.perf_counter()
            check_2d(dd, rs, areas=False)
            wall = time.perf_counter() - t0
            _, peak = tracemalloc.get_traced_memory()
            tracemalloc.stop()
            est = check_2d_bytes(n_angles, n_sections, d.gear.z_flexspline)
            print(f"{n_angles:>7} {n_sections:>8} {peak / 1e6:>9.1f} {est / 1e6:>12.1f} "
                  f"{est / peak:>6.2f} {wall:>7.1f}")


if __name__ == "__main__":
    main()

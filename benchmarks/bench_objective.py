"""Speed and accuracy of the fast objective T at the paper point.

    python benchmarks/bench_objective.py

Prints: one evaluation of T (median of repeats), the per-design cost inside a population of
100, the accurate solver's time, and the relative agreement of the two T values.
"""

from __future__ import annotations

import time

import numpy as np

from hd_cad import api
from hd_cad.design import VARIABLES
from hd_cad.model.objective import FastObjective


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main() -> None:
    design = api.default_design()
    fo = FastObjective(design)
    x = np.array(design.tooth.as_vector())
    for _ in range(20):
        fo(x)
    single = _median_time(lambda: fo(x), 2000)
    rng = np.random.default_rng(0)
    bounds = np.array(design.optimizer.bounds.resolved(design.gear.module_mm))
    X = bounds[:, 0] + (bounds[:, 1] - bounds[:, 0]) * rng.random((100, len(VARIABLES)))
    fo.evaluate(X)
    pop = _median_time(lambda: fo.evaluate(X), 50)
    t0 = time.perf_counter()
    accurate = api.metrics(design)
    t_acc = time.perf_counter() - t0
    T_fast = fo(x)
    print(f"fast T at the paper point: {T_fast:.10e} mm")
    print(f"accurate T:                {accurate.T:.10e} mm")
    print(f"relative agreement:        {abs(T_fast / accurate.T - 1):.2e}")
    print(f"one evaluation of T:       {single * 1e3:.3f} ms (median of 2000)")
    print(f"population of 100:         {pop * 1e3:.2f} ms, {pop / 100 * 1e3:.3f} ms per design "
          f"(median of 50; random designs in the bounds)")
    print(f"accurate solver (all 6 branches, classification): {t_acc:.2f} s")


if __name__ == "__main__":
    main()

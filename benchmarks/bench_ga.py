"""Wall time of the paper's GA (population 100, 100 generations) on the paper design.

    python benchmarks/bench_ga.py [--workers 1 2] [--methods ga de nsga2]

Prints, per method and worker count: wall time, evaluations, generations and the optimum T.
"""

from __future__ import annotations

import argparse

from hd_cad import api
from hd_cad.optimize.optimizers import optimize


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--workers", type=int, nargs="+", default=[1])
    parser.add_argument("--methods", nargs="+", default=["ga"])
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    design = api.default_design()
    for method in args.methods:
        for workers in args.workers:
            r = optimize(design, method=method, seed=args.seed, workers=workers)
            print(f"{method:5s} workers={workers}: {r.wall_s:6.2f} s wall, {r.nfev} evaluations, "
                  f"{r.n_generations} generations, T = {r.fun:.4e} mm "
                  f"(polish gained {r.polish_gain_mm:.2e} mm; {r.message})")


if __name__ == "__main__":
    main()

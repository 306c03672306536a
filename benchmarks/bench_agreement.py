"""Agreement of the fast objective with the accurate solver over random designs in the bounds.

    python benchmarks/bench_agreement.py [N]        # default N = 80

Prints the median and worst relative difference of T over the designs that have a T.
"""

from __future__ import annotations

import sys

import numpy as np

from hd_cad import api
from hd_cad.design import VARIABLES
from hd_cad.errors import HdCadError
from hd_cad.model.objective import OK, FastObjective


def main(n: int = 80) -> None:
    design = api.default_design()
    fo = FastObjective(design)
    bounds = np.array(design.optimizer.bounds.resolved(design.gear.module_mm))
    rng = np.random.default_rng(0)
    rel = []
    while len(rel) < n:
        X = bounds[:, 0] + (bounds[:, 1] - bounds[:, 0]) * rng.random((4 * n, len(VARIABLES)))
        ev = fo.evaluate(X)
        for x, status, T in zip(X, ev.status, ev.T):
            if status != OK or len(rel) >= n:
                continue
            try:
                accurate = api.metrics(design.with_tooth(design.tooth.with_vector(x))).T
            except HdCadError:
                continue
            rel.append(abs(T / accurate - 1.0))
    rel = np.array(rel)
    print(f"{rel.size} random designs: relative difference of T, median {np.median(rel):.2e}, "
          f"worst {rel.max():.2e}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 80)

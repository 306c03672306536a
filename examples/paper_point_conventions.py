"""T at the paper's published point under the conventions the paper leaves unstated.

    python examples/paper_point_conventions.py

The paper gives neither w0 (deformation coefficient k), nor the polynomial degree, nor n,
nor how K is read. This prints T, T_ave and the polynomial-free direct deviation at the
paper's point for each choice, one at a time, around hd_cad's defaults (cosine cam, k = 1,
degree 4, n = 50, K = slot/tooth). Nothing here changes the defaults: it shows how far each
unstated choice moves T.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.optimize import minimize_scalar

from hd_cad import api
from hd_cad.errors import HdCadError
from hd_cad.model.objective import FastObjective


def row(label: str, design) -> str:
    try:
        m = api.metrics(design)
    except HdCadError as err:
        return f"{label:34s} {err}"
    return (f"{label:34s} T = {m.T:.4e} mm  T_ave = {m.T_ave:.3e} mm  direct RMS = "
            f"{m.direct_rms_mm * 1e3:6.3f} um  max = {m.direct_max_mm * 1e3:6.3f} um  "
            f"real 2/5: {m.real_fraction_2:.0%}/{m.real_fraction_5:.0%}")


def main() -> None:
    base = api.default_design()
    print(row("defaults (cosine, k=1, deg 4, n=50)", base))
    for k in (0.9, 0.95, 1.05, 1.1):
        print(row(f"k = {k}", replace(base, wave_generator=replace(base.wave_generator,
                                                                   deformation_coefficient=k))))
    print(row("elliptical cam, k = 1", replace(base, wave_generator=replace(
        base.wave_generator, type="elliptical"))))
    print(row("K read as tooth/slot", base.with_tooth(replace(base.tooth,
                                                              K_definition="tooth/slot"))))
    for degree in (2, 3, 5, 6):
        print(row(f"degree {degree}", replace(base, objective=replace(base.objective,
                                                                      degree=degree))))
    for n in (10, 20, 100):
        print(row(f"n = {n}", replace(base, objective=replace(base.objective, n_points=n))))
    # Diagnostic only (the default stays k = 1): the k at which the paper's tooth has least T.
    x = np.array(base.tooth.as_vector())

    def T_at_k(k: float) -> float:
        d = replace(base, wave_generator=replace(base.wave_generator, deformation_coefficient=k))
        return float(FastObjective(d)(x))

    best = minimize_scalar(T_at_k, bounds=(0.95, 1.05), method="bounded",
                           options=dict(xatol=1e-6))
    print(row(f"k = {best.x:.5f} (least T, diagnostic)", replace(
        base, wave_generator=replace(base.wave_generator, deformation_coefficient=best.x))))


if __name__ == "__main__":
    main()

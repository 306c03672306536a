"""Figures of the shop pack: the re-cut deviation along the flank (object API, no pyplot
state; the writer saves them). Radii in mm, deviations in microns."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:                                  # pragma: no cover - typing only
    from matplotlib.figure import Figure

    from hd_cad.shop.gears import ShopGear
    from hd_cad.shop.recut import Recut


def plot_recut(gear: "ShopGear", recut: "Recut", target_mm: float) -> "Figure":
    """The re-cut flank's signed deviation from the design (um) against the radius (mm),
    the working band shaded and the target drawn as +- lines."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 4.5), layout="constrained")
    ax = fig.add_subplot()
    order = np.argsort(recut.radius_mm)
    r, dev = recut.radius_mm[order], 1e3 * recut.deviation_mm[order]
    lo, hi = gear.working_radii_mm
    ax.axvspan(lo, hi, color="#2ca02c", alpha=0.12, label="working flank")
    ax.plot(r, dev, color="#1f77b4", lw=1.2, label=f"cut by the {recut.tool}")
    w = recut.working[order]
    ax.plot(r[w], dev[w], color="#1f77b4", lw=2.2)
    for sgn in (1.0, -1.0):
        ax.axhline(sgn * 1e3 * target_mm, color="#d62728", ls="--", lw=1.0,
                   label=f"target +-{1e3 * target_mm:g} um" if sgn > 0 else None)
    worst = recut.worst_working_deviation_mm
    # keep the working flank's scale readable where the root fillet departs far
    span = max(3.0 * 1e3 * target_mm, 1.5 * 1e3 * worst if np.isfinite(worst) else 0.0)
    ax.set_ylim(-span, span)
    ax.set_xlabel("radius (mm)")
    ax.set_ylabel("deviation from the design flank (um)\n+ material left on, - cut in")
    ax.set_title(f"{gear.label}: re-cut with the {recut.tool}; worst on the working flank "
                 f"{1e3 * worst:.3f} um")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return fig

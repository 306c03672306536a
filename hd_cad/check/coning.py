"""Per-section figures of a coning flexspline's mesh, and the comparison of the coning
compensations (``[flexspline] coning_compensation``; :mod:`hd_cad.sections.coning`,
:mod:`hd_cad.check.compensation`).

For each axial section: the least clearance over the wave generator's cycle, the
penetration, the most teeth within the contact tolerance (10 um by default) at one angle,
and the section's **dual-conjugate interval on the rigid flank**: the stretch (in x2, mm)
of the section's own dual-conjugate interval (profiles 2 and 5 of its tooth at its k
coinciding within ``objective.gap_tolerance_mm``, :func:`hd_cad.model.metrics.design_metrics`)
on which both profiles also lie within that tolerance of the rigid gear's flank before
backlash: where the section really meshes with both arcs. The reference section keeps its
whole interval when the rigid gear is its own ("axial", "none"); an envelope gear
("rigid") follows the sections at the ends instead.

    table = section_table(design)                  # the design's own compensation
    cmp = compare_compensations(design)            # "none", "rigid" and "axial"
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from hd_cad.design import Design


@dataclass(frozen=True)
class SectionRow:
    """One axial section of one compensation (mm; ``teeth_in_contact``: the most teeth
    within the contact tolerance at one angle; the dual interval None where empty)."""

    method: str
    z_mm: float
    k: float
    K: float
    radial_shift_mm: float
    least_clearance_mm: float
    penetration_mm: float
    teeth_in_contact: int
    dual_interval_x_lo_mm: float | None
    dual_interval_x_hi_mm: float | None
    dual_interval_length_mm: float
    own_dual_interval_length_mm: float

    @property
    def passed(self) -> bool:
        return self.least_clearance_mm >= 0.0


def _dual_on_flank(section: Design, flank_xy: np.ndarray) -> tuple:
    """(lo, hi, length on the flank, the section's own interval length) of the section's
    dual-conjugate interval where profiles 2 and 5 lie on the flank polyline ``flank_xy``."""
    from hd_cad.model.conjugate import solve
    from hd_cad.model.fit import longest_run, polyline_distance
    from hd_cad.model.metrics import branch_arrays, design_metrics

    pts = solve(section)
    m = design_metrics(section, pts)
    if m.dual_interval_x_lo_mm is None:
        return None, None, 0.0, 0.0
    tol = section.objective.gap_tolerance_mm
    xs = np.linspace(m.dual_interval_x_lo_mm, m.dual_interval_x_hi_mm, 400)
    on = np.ones(xs.size, dtype=bool)
    for branch in (2, 5):
        b = branch_arrays(pts, branch)
        o = np.argsort(b["x"])
        x, y = b["x"][o], b["y"][o]
        d = polyline_distance(x, y, flank_xy[:, 0], flank_xy[:, 1])
        on &= np.interp(xs, x, d) <= tol
    a, e = longest_run(on)
    if e <= a:
        return None, None, 0.0, float(m.dual_interval_length_mm)
    lo, hi = float(xs[a]), float(xs[e - 1])
    x5 = np.linspace(lo, hi, 200)
    b5 = branch_arrays(pts, 5)
    o = np.argsort(b5["x"])
    y5 = np.interp(x5, b5["x"][o], b5["y"][o])
    return lo, hi, float(np.sum(np.hypot(np.diff(x5), np.diff(y5)))), \
        float(m.dual_interval_length_mm)


def section_table(design: Design, n_sections: int = 9, rigid_section=None,
                  check2d=None, progress=None) -> list[SectionRow]:
    """The per-section rows of ``design`` (its own ``coning_compensation``) at
    ``n_sections`` sections from z = 0 to b. ``check2d``: a 2D check already run on
    those sections (:func:`hd_cad.check.engine2d.check_2d`)."""
    from hd_cad.check.compensation import check_sections, tooth_at
    from hd_cad.sections.coning import compensates, section_design
    from hd_cad.sections.rigid import rigid_gear_section

    rs = rigid_section if rigid_section is not None else rigid_gear_section(design)
    d2 = check2d if check2d is not None else check_sections(design, rs, n_sections=n_sections,
                                                            areas=False)
    flank = rs.boundary.points
    rows = []
    for si, z in enumerate(d2.z_mm):
        tooth = tooth_at(design, float(z))
        lo, hi, length, own = _dual_on_flank(section_design(design, float(z), tooth), flank)
        cl = float(d2.min_clearance_mm[:, si].min())
        rows.append(SectionRow(
            method=compensates(design), z_mm=float(z), k=float(d2.k_section[si]),
            K=float(tooth.K), radial_shift_mm=float(tooth.radial_shift_mm),
            least_clearance_mm=cl, penetration_mm=max(0.0, -cl),
            teeth_in_contact=int(d2.teeth_in_contact[:, si].max()),
            dual_interval_x_lo_mm=lo, dual_interval_x_hi_mm=hi,
            dual_interval_length_mm=length, own_dual_interval_length_mm=own))
        if progress is not None:
            progress(si + 1, len(d2.z_mm))
    return rows


def section_summary(design: Design, d2) -> dict | None:
    """check.json's ``coning`` block for a coning flexspline (None for one that does not
    cone): the compensation (:meth:`~hd_cad.sections.coning.ConingCompensation.to_dict`)
    and, per section of the 2D check ``d2``, the tooth there and its least clearance,
    penetration and most teeth in contact (no solve: the dual-conjugate interval is
    :func:`section_table`'s)."""
    from hd_cad.check.deformation import cones
    from hd_cad.check.compensation import compensation, tooth_at
    if not cones(design):
        return None
    out = compensation(design).to_dict()
    rows = []
    for si, z in enumerate(d2.z_mm):
        tooth = tooth_at(design, float(z))
        cl = float(d2.min_clearance_mm[:, si].min())
        rows.append({"z_mm": float(z), "k": float(d2.k_section[si]), "K": float(tooth.K),
                     "radial_shift_mm": float(tooth.radial_shift_mm),
                     "least_clearance_mm": cl, "penetration_mm": max(0.0, -cl),
                     "teeth_in_contact": int(d2.teeth_in_contact[:, si].max())})
    out["sections"] = rows
    return out


@dataclass(frozen=True)
class ConingComparison:
    """Per-section rows of each compensation method of one design."""

    rows: dict[str, list[SectionRow]]

    def to_dict(self) -> dict:
        return {m: [asdict(r) | {"passed": r.passed} for r in rows]
                for m, rows in self.rows.items()}

    def markdown(self) -> str:
        """The comparison as a Markdown table (um, mm)."""
        out = ["| method | z (mm) | k | K | shift (um) | least clearance (um) | "
               "penetration (um) | teeth within tol. | dual interval on the flank (mm) |",
               "|---|---|---|---|---|---|---|---|---|"]
        for m, rows in self.rows.items():
            for r in rows:
                dual = ("-" if r.dual_interval_x_lo_mm is None else
                        f"{r.dual_interval_length_mm:.4f} of {r.own_dual_interval_length_mm:.4f}")
                out.append(f"| {m} | {r.z_mm:.3f} | {r.k:.4f} | {r.K:.4f} | "
                           f"{r.radial_shift_mm * 1e3:.1f} | {r.least_clearance_mm * 1e3:.2f} | "
                           f"{r.penetration_mm * 1e3:.2f} | {r.teeth_in_contact} | {dual} |")
        return "\n".join(out) + "\n"


def compare_compensations(design: Design, methods=("none", "rigid", "axial"),
                          n_sections: int = 9, log=None) -> ConingComparison:
    """:func:`section_table` of ``design`` with each of ``methods``."""
    rows = {}
    for m in methods:
        if log is not None:
            log(f"hd-cad coning: {m}")
        d = replace(design, flexspline=replace(design.flexspline, coning_compensation=m))
        rows[m] = section_table(d, n_sections)
    return ConingComparison(rows=rows)


def plot_comparison(cmp: ConingComparison, path) -> None:
    """Least clearance and the dual-conjugate interval on the flank along the face, one
    line per method, as a PNG."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for m, rows in cmp.rows.items():
        z = [r.z_mm for r in rows]
        ax1.plot(z, [r.least_clearance_mm * 1e3 for r in rows], "o-", label=m)
        ax2.plot(z, [r.dual_interval_length_mm for r in rows], "o-", label=m)
    ax1.axhline(0.0, color="k", lw=0.8)
    ax1.set(xlabel="axial position z (mm; 0 = near face, b = open end)",
            ylabel="least clearance over the cycle (um)",
            title="clearance per section (< 0: interference)")
    ax2.set(xlabel="axial position z (mm)", ylabel="length (mm)",
            title="dual-conjugate interval on the rigid flank")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        ax.legend(title="coning_compensation")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


__all__ = ["ConingComparison", "SectionRow", "compare_compensations", "plot_comparison",
           "section_summary", "section_table"]

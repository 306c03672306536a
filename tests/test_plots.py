"""The figures of hd_cad.plots, built from real inputs (paper design, tiny optimisations)."""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from matplotlib.figure import Figure

from hd_cad import api, plots
from hd_cad.design import Design
from hd_cad.optimize import optimize
from hd_cad.profile import SEGMENTS
from hd_cad.sensitivity import PAPER_TOLERANCES, sensitivity


@pytest.fixture(scope="module")
def design() -> Design:
    return Design()


@pytest.fixture(scope="module")
def points(design):
    return api.conjugate(design)


@pytest.fixture(scope="module")
def metrics(design, points):
    return api.metrics(design, points)


@pytest.fixture(scope="module")
def tiny_design(design) -> Design:
    return replace(design, optimizer=replace(design.optimizer, population=10, generations=3,
                                             polish=False))


@pytest.fixture(scope="module")
def ga_result(tiny_design):
    return optimize(tiny_design, method="ga")


@pytest.fixture(scope="module")
def nsga2_result(tiny_design):
    return optimize(tiny_design, method="nsga2")


@pytest.fixture(scope="module")
def sens(design):
    # The paper point has T ~ 0.05 mm here, so read the ranges at a threshold above it.
    d = replace(design, sensitivity=replace(design.sensitivity, n_steps=9, threshold_T_mm=0.06))
    return sensitivity(d)


def legend_texts(ax_or_fig) -> list[str]:
    leg = ax_or_fig.get_legend() if hasattr(ax_or_fig, "get_legend") else None
    if leg is None and hasattr(ax_or_fig, "legends"):
        leg = ax_or_fig.legends[0] if ax_or_fig.legends else None
    return [t.get_text() for t in leg.get_texts()] if leg is not None else []


def all_texts(ax) -> list[str]:
    return [t.get_text() for t in ax.texts]


def assert_png(fig: Figure, path, min_bytes: int = 5000) -> None:
    fig.savefig(path)
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(data) > min_bytes


# -------------------------------------------------------------------------------------------
# profile
# -------------------------------------------------------------------------------------------

def test_plot_profile(design, tmp_path):
    g = api.profile(design)
    fig = plots.plot_profile(g, design)
    assert isinstance(fig, Figure)
    ax, side = fig.axes
    assert ax.get_aspect() == 1.0
    assert "mm" in ax.get_xlabel() and "mm" in ax.get_ylabel()
    assert "X1O1Y1" in ax.get_title()
    labels = [ln.get_label() for ln in ax.get_lines()]
    for seg in SEGMENTS:
        assert sum(lbl.startswith(seg + ":") for lbl in labels) == 1
    # The AB line is the exact convex arc: every point at rho_a from O_a.
    ab = next(ln for ln in ax.get_lines() if ln.get_label().startswith("AB:"))
    r = np.hypot(ab.get_xdata() - float(g.x_Oa), ab.get_ydata() - float(g.y_Oa))
    assert np.allclose(r, design.tooth.rho_a_mm)
    texts = all_texts(ax)
    for name in ("A", "B", "C", "D", r"$O_a$", r"$O_f$"):
        assert name in texts
    for name in ("tip", "pitch", "root", "bore"):
        assert any(t.startswith(name) for t in texts)
    dashed_h = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--"
                and np.ptp(ln.get_ydata()) == 0]
    assert sorted(float(ln.get_ydata()[0]) for ln in dashed_h) == pytest.approx(
        sorted([g.y_tip, g.y_pitch, g.y_root, g.y_bore]))
    box = "\n".join(all_texts(side))
    for key in ("x_p", "l_a", "l_f", r"\alpha_a", r"\alpha_f", "l_1", "l_2", "l_3"):
        assert key in box
    assert f"{math.degrees(float(g.alpha_a)):.4f} deg" in box
    assert f"{float(g.l3):.5f} mm" in box
    assert len(legend_texts(side)) == 6
    assert_png(fig, tmp_path / "profile.png")


# -------------------------------------------------------------------------------------------
# conjugate
# -------------------------------------------------------------------------------------------

def test_plot_conjugate_with_metrics(design, points, metrics, tmp_path):
    fig = plots.plot_conjugate(points, design, metrics)
    assert isinstance(fig, Figure)
    ax, axd = fig.axes
    assert ax.get_aspect() == 1.0
    assert ax.get_xlabel() == "x2 (mm)" and ax.get_ylabel() == "y2 (mm)"
    entries = [t for t in legend_texts(ax) if t.startswith("branch ")]
    assert len(entries) == 6
    for b, text in zip(range(1, 7), entries):
        sel = points.select(b)
        assert text == (f"branch {b} ({SEGMENTS[(b - 1) // 2]}, "
                        f"real {int(sel.real.sum())}/{len(sel)})")
    # The flexspline tooth at phi = 0 is drawn (a closed outline) with the pitch circle.
    assert any("tooth at" in t for t in legend_texts(ax))
    suptitle = fig.get_suptitle()
    assert f"T = {metrics.T:.4g} mm" in suptitle and f"T_ave = {metrics.T_ave:.4g} mm" in suptitle
    assert f"degree {metrics.degree}" in suptitle
    # Deviation axes: microns, the direct deviation of profiles 2 and 5.
    assert "µm" in axd.get_ylabel() and "mm" in axd.get_xlabel()
    dev = next(ln for ln in axd.get_lines() if ln.get_label().startswith("linear"))
    x = np.asarray(dev.get_xdata())
    assert x.min() == pytest.approx(metrics.common_domain_lo_mm)
    assert x.max() == pytest.approx(metrics.common_domain_hi_mm)
    peak = np.max(np.abs(dev.get_ydata()))
    assert metrics.direct_max_mm * 1e3 <= peak * (1 + 1e-9) <= 1.2 * metrics.direct_max_mm * 1e3
    poly = next(ln for ln in axd.get_lines() if ln.get_label().startswith("F = P1"))
    F_mm = np.asarray(poly.get_ydata()) * 1e-3
    assert len(F_mm) == metrics.n_points
    assert np.linalg.norm(F_mm) == pytest.approx(metrics.T, rel=1e-6)
    dtexts = legend_texts(axd)
    assert any(t.startswith("common domain") for t in dtexts)
    if metrics.dual_interval_x_lo_mm is None:
        assert any(t.startswith("no dual-conjugate interval") for t in dtexts)
    else:
        assert any(t.startswith("dual-conjugate interval") for t in dtexts)
    assert_png(fig, tmp_path / "conjugate.png", min_bytes=20000)


def test_plot_conjugate_shades_a_dual_interval(design, points, metrics):
    lo, hi = metrics.common_domain_lo_mm, metrics.common_domain_hi_mm
    m = replace(metrics, dual_interval_x_lo_mm=lo + 0.25 * (hi - lo),
                dual_interval_x_hi_mm=lo + 0.5 * (hi - lo), dual_interval_length_mm=0.05)
    fig = plots.plot_conjugate(points, design, m)
    axd = fig.axes[1]
    assert any(t.startswith("dual-conjugate interval, 0.0500 mm") for t in legend_texts(axd))
    spans = [p for p in axd.patches if p.get_label().startswith("dual-conjugate interval")]
    assert len(spans) == 1
    xs = spans[0].get_patch_transform().transform(spans[0].get_path().vertices)[:, 0]
    assert xs.min() == pytest.approx(m.dual_interval_x_lo_mm)
    assert xs.max() == pytest.approx(m.dual_interval_x_hi_mm)


def test_plot_conjugate_without_metrics(design, points, tmp_path):
    fig = plots.plot_conjugate(points, design)
    assert "T =" not in fig.get_suptitle()
    assert len([t for t in legend_texts(fig.axes[0]) if t.startswith("branch ")]) == 6
    assert fig.axes[1].get_lines()                    # the deviation is drawn anyway
    assert_png(fig, tmp_path / "conjugate_plain.png", min_bytes=20000)


# -------------------------------------------------------------------------------------------
# convergence
# -------------------------------------------------------------------------------------------

def test_plot_convergence_ga(ga_result, tmp_path):
    fig = plots.plot_convergence(ga_result)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 1
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    title = ax.get_title()
    assert "ga" in title and f"seed {ga_result.seed}" in title
    assert f"nfev {ga_result.nfev}" in title and f"{ga_result.T:.4g}" in title
    best = next(ln for ln in ax.get_lines() if ln.get_label().startswith("best T"))
    assert np.allclose(best.get_ydata(), ga_result.history_T)
    assert np.array_equal(best.get_xdata(), np.arange(1, len(ga_result.history_T) + 1))
    assert ax.get_xlabel() == "generation" and "mm" in ax.get_ylabel()
    assert_png(fig, tmp_path / "convergence.png")


def test_plot_convergence_nsga2_pareto(nsga2_result, tmp_path):
    assert nsga2_result.pareto_T
    fig = plots.plot_convergence(nsga2_result)
    assert len(fig.axes) == 2
    ax, axp = fig.axes
    assert "nsga2" in ax.get_title()
    front = next(ln for ln in axp.get_lines() if ln.get_label().startswith("Pareto front"))
    assert sorted(front.get_ydata()) == pytest.approx(sorted(nsga2_result.pareto_T))
    assert sorted(front.get_xdata()) == pytest.approx(sorted(nsga2_result.pareto_dual_mm))
    assert "mm" in axp.get_xlabel() and "mm" in axp.get_ylabel()
    assert len(legend_texts(axp)) == 2
    assert_png(fig, tmp_path / "pareto.png")


# -------------------------------------------------------------------------------------------
# sensitivity
# -------------------------------------------------------------------------------------------

def test_plot_sensitivity(sens, tmp_path):
    fig = plots.plot_sensitivity(sens)
    assert isinstance(fig, Figure)
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axes) == 6
    assert f"{sens.T_center:.4g}" in fig.get_suptitle()
    assert len(legend_texts(fig)) >= 4
    units = {"rho_a_mm": "(mm)", "rho_f_mm": "(mm)", "gamma_deg": "(deg)", "h_l1_mm": "(mm)",
             "h_l2_mm": "(mm)", "K": "(–)"}
    for ax, sw in zip(axes, sens.sweeps):
        assert ax.get_yscale() == "log"
        assert units[sw.name] in ax.get_xlabel()
        curve = ax.get_lines()[0]
        T = np.asarray(sw.T)
        ok = np.isfinite(T)
        assert np.allclose(curve.get_ydata(), T[ok])
        assert np.allclose(curve.get_xdata(), np.asarray(sw.values)[ok] - sw.center)
        horiz = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--"]
        assert any(np.allclose(ln.get_ydata(), sens.threshold_T_mm) for ln in horiz)
        # This model's tolerance range is shaded (the centre is below the threshold here).
        assert sw.lower is not None
        assert len(ax.patches) == 1
        # The paper's range at the paper's centre lies inside every sweep: two vertical lines.
        lo, hi = PAPER_TOLERANCES[sw.name]
        vert = sorted(float(ln.get_xdata()[0]) for ln in ax.get_lines()
                      if ln.get_linestyle() == "-.")
        assert vert == pytest.approx([lo - sw.center, hi - sw.center], abs=1e-12)
    assert_png(fig, tmp_path / "sensitivity.png", min_bytes=20000)


def test_plot_sensitivity_without_range(design):
    d = replace(design, sensitivity=replace(design.sensitivity, n_steps=5, threshold_T_mm=1e-4))
    s = sensitivity(d)
    fig = plots.plot_sensitivity(s)
    for ax in fig.axes:
        assert "no range" in ax.get_title()
        assert not ax.patches


def test_plots_leave_pyplot_alone():
    code = ("import sys\n"
            "from hd_cad import api, plots\n"
            "d = api.Design()\n"
            "plots.plot_profile(api.profile(d), d)\n"
            "assert 'matplotlib.pyplot' not in sys.modules\n")
    subprocess.run([sys.executable, "-c", code], check=True)

"""The figures of hd_cad.report.plots, built from real inputs (paper design, tiny optimisations)."""

from __future__ import annotations

import ast
import math
import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from hd_cad import api

from hd_cad.report import plots
from hd_cad.io.design_file import load_design
from hd_cad.design import Design, ToothVariables
from hd_cad.optimize.optimizers import optimize
from hd_cad.model.profile import SEGMENTS
from hd_cad.optimize.sensitivity import PAPER_TOLERANCES, sensitivity

#: The paper's tolerance table as centre and offsets: "10.44 deg ± 0.01 deg", ..., "K 1.18 - 1.20"
#: (its optimum, the centre of each range, is its first table's).
PAPER_TABLE = {"rho_a_mm": (0.71, -0.01, 0.01), "rho_f_mm": (0.80, -0.01, 0.01),
               "gamma_deg": (10.44, -0.01, 0.01), "h_l1_mm": (0.01, -0.0002, 0.0002),
               "h_l2_mm": (0.07, -0.0002, 0.0002), "K": (1.18, 0.0, 0.02)}

DESIGNS = Path(__file__).resolve().parents[1] / "templates" / "designs"

#: This model's GA optimum (docs/results.md, "The GA optimum"): far from the paper's point, with the
#: tangent BC only h_l1 + h_l2 = 0.017 mm tall.
GA_OPTIMUM = ToothVariables(rho_a_mm=0.8698, rho_f_mm=0.7329, gamma_deg=8.639, h_l1_mm=1.9e-5,
                            h_l2_mm=0.01746, K=1.3)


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


def drawn(fig: Figure):
    """Draw ``fig`` on an Agg canvas; its renderer (for window extents)."""
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def figure_strings(fig: Figure) -> list[str]:
    """Every label, title, tick-free text and legend entry of ``fig`` (insets included)."""
    out = [fig.get_suptitle()] if fig.get_suptitle() else []
    for leg in fig.legends:
        out += [t.get_text() for t in leg.get_texts()]
    axes = list(fig.axes)
    for ax in fig.axes:
        axes += [c for c in ax.child_axes if c not in axes]
    for ax in axes:
        out += [ax.get_xlabel(), ax.get_ylabel(), ax.get_title(), ax.get_title("left"),
                ax.get_title("right")]
        out += [t.get_text() for t in ax.texts]
        if ax.get_legend() is not None:
            out += [t.get_text() for t in ax.get_legend().get_texts()]
    return [t for t in out if t]


#: "um" written as a unit (a word of its own), where "µm" is meant.
UM_UNIT = re.compile(r"(?<![A-Za-zµ])um(?![A-Za-z])")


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


@pytest.mark.parametrize("case", ["paper_case.toml", "elliptical_example.toml", "ga_optimum"])
def test_plot_profile_point_labels_do_not_overlap(case):
    """Issue 9: the labels of B and C (ends of the short tangent BC) overlapped. The GA
    optimum's BC is 0.017 mm tall, the paper's 0.08 mm."""
    d = (Design().with_tooth(GA_OPTIMUM) if case == "ga_optimum"
         else load_design(DESIGNS / case))
    fig = plots.plot_profile(api.profile(d), d)
    renderer = drawn(fig)
    boxes = {t.get_text(): t.get_window_extent(renderer) for t in fig.axes[0].texts
             if t.get_text() in ("A", "B", "C", "D")}
    assert sorted(boxes) == ["A", "B", "C", "D"]
    assert not boxes["B"].overlaps(boxes["C"])
    names = sorted(boxes)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            assert not boxes[a].overlaps(boxes[b]), (a, b)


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


#: The GA's stall message, and the longest message an optimisation writes.
STALL_MESSAGE = "best fitness changed by less than 0.01 over 50 generations"
LONG_MESSAGE = STALL_MESSAGE + "; no design in the bounds gave usable profiles 2 and 5"


@pytest.mark.parametrize("message", [None, STALL_MESSAGE, LONG_MESSAGE])
@pytest.mark.parametrize("method", ["ga", "nsga2"])
def test_plot_convergence_title_inside_the_figure(request, method, message):
    """Issue 9: the convergence title ran off the figure (the message made it too wide)."""
    result = request.getfixturevalue(f"{method}_result")
    if message is not None:
        result = replace(result, message=message)
    fig = plots.plot_convergence(result)
    renderer = drawn(fig)
    fb = fig.bbox
    for ax in fig.axes:
        if not ax.get_title():
            continue
        e = ax.title.get_window_extent(renderer)
        assert fb.x0 <= e.x0 and e.x1 <= fb.x1 and fb.y0 <= e.y0 and e.y1 <= fb.y1, (e, fb)
    # The message is still in the title, whole (its words in order).
    title = " ".join(fig.axes[0].get_title().split())
    assert (message or result.message) in title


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
        assert len([p for p in ax.patches if p.get_gid() != "paper_tolerance"]) == 1
        # The paper's range at the paper's centre: its tolerance about this centre is the
        # paper's range itself.
        lo, hi = PAPER_TOLERANCES[sw.name]
        (paper,) = [p for p in ax.patches if p.get_gid() == "paper_tolerance"]
        xs = paper.get_patch_transform().transform(paper.get_path().vertices)[:, 0]
        assert [xs.min(), xs.max()] == pytest.approx([lo - sw.center, hi - sw.center],
                                                      abs=1e-12)
    assert_png(fig, tmp_path / "sensitivity.png", min_bytes=20000)


def test_plot_sensitivity_without_range(design):
    d = replace(design, sensitivity=replace(design.sensitivity, n_steps=5, threshold_T_mm=1e-4))
    s = sensitivity(d)
    fig = plots.plot_sensitivity(s)
    for ax in fig.axes:
        assert "no range" in ax.get_title()
        assert not [p for p in ax.patches if p.get_gid() != "paper_tolerance"]


@pytest.fixture(scope="module")
def sens_ga(design):
    """The sweeps at this model's GA optimum, where the paper's own ranges (at the paper's
    point) fall outside every sweep."""
    d = replace(design, sensitivity=replace(design.sensitivity, n_steps=5))
    return sensitivity(d, center=GA_OPTIMUM)


#: An internal upper-case identifier with an underscore (PAPER_TOLERANCES, T_MAX, ...).
IDENTIFIER = re.compile(r"\b[A-Z][A-Z0-9]*_[A-Z0-9_]*\b")


@pytest.mark.parametrize("which", ["sens", "sens_ga"])
def test_plot_sensitivity_legend_in_plain_words(request, which):
    """Issue 9: the legend named the paper's range by a module constant."""
    fig = plots.plot_sensitivity(request.getfixturevalue(which))
    texts = legend_texts(fig)
    assert texts
    for t in texts:
        assert not IDENTIFIER.search(t), t
    assert any("paper" in t for t in texts)


@pytest.mark.parametrize("which", ["sens", "sens_ga"])
def test_plot_sensitivity_draws_the_paper_tolerance_in_every_panel(request, which):
    """Issue 9: the paper's range the legend names was drawn in no panel at the GA optimum
    (its absolute values lie off every sweep there). Each panel shades the paper's
    tolerance (its range less its optimum) about the sweep's centre."""
    s = request.getfixturevalue(which)
    fig = plots.plot_sensitivity(s)
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axes) == len(s.sweeps) == 6
    handles = fig.legends[0].legend_handles
    for ax, sw in zip(axes, s.sweeps):
        centre, minus, plus = PAPER_TABLE[sw.name]
        assert PAPER_TOLERANCES[sw.name] == pytest.approx((centre + minus, centre + plus))
        spans = [p for p in ax.patches if p.get_gid() == "paper_tolerance"]
        assert len(spans) == 1
        span = spans[0]
        xs = span.get_patch_transform().transform(span.get_path().vertices)[:, 0]
        assert xs.min() == pytest.approx(minus, abs=1e-12)      # x is the change from centre
        assert xs.max() == pytest.approx(plus, abs=1e-12)
        lo, hi = ax.get_xlim()
        assert lo <= xs.min() and xs.max() <= hi                # inside the panel
        assert any(h.get_facecolor() == span.get_facecolor() for h in handles
                   if hasattr(h, "get_facecolor"))             # and in the legend


def test_plots_leave_pyplot_alone():
    code = ("import sys\n"
            "from hd_cad import api\nfrom hd_cad.report import plots\n"
            "d = api.Design()\n"
            "plots.plot_profile(api.profile(d), d)\n"
            "assert 'matplotlib.pyplot' not in sys.modules\n")
    subprocess.run([sys.executable, "-c", code], check=True)


# -------------------------------------------------------------------------------------------
# interference check (hd_cad.check.plots)
# -------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def check_case(design):
    """The paper design's 2D check at 6 angles and 2 sections, and its worst case."""
    from hd_cad.check.engine2d import check_2d, tooth_cell
    from hd_cad.sections.rigid import rigid_gear_section

    rs = rigid_gear_section(design)
    cell = tooth_cell(design)
    d2 = check_2d(design, rs, n_angles=6, n_sections=2, cell=cell, areas=False)
    a, si, j = np.unravel_index(np.argmin(d2.clearance_mm), d2.clearance_mm.shape)
    worst = dict(theta_rad=math.radians(float(d2.theta_deg[a])), z_mm=float(d2.z_mm[si]),
                 tooth=int(j), clearance_mm=float(d2.clearance_mm[a, si, j]))
    return rs, cell, d2, worst


def worst_pose_figure(design, check_case) -> Figure:
    from hd_cad.check.plots import plot_worst_pose

    rs, cell, _, worst = check_case
    return plot_worst_pose(design, rs, cell, **worst)


def test_check_angles_contact_ticks_are_whole_teeth(design, check_case):
    """Issue 9: the teeth-in-contact axis had ticks like 38.5 teeth."""
    from hd_cad.check.plots import plot_check_angles

    d2 = check_case[2]
    fig = plot_check_angles(d2, design.check)
    drawn(fig)
    ax = fig.axes[2]
    assert "teeth" in ax.get_ylabel()
    lo, hi = ax.get_ylim()
    ticks = [t for t in ax.get_yticks() if lo <= t <= hi]
    labels = [t.get_text().replace("\u2212", "-") for t in ax.get_yticklabels()
              if t.get_text()]
    assert len(ticks) >= 2 and labels
    assert all(float(t).is_integer() for t in ticks), ticks
    assert all(re.fullmatch(r"-?\d+", lbl) for lbl in labels), labels


def test_no_plot_writes_um_for_microns(design, points, metrics, ga_result, nsga2_result, sens,
                                       check_case):
    """Issue 9: the check plots wrote "um" where the others write "µm"."""
    from hd_cad.check import plots as check_plots

    d2 = check_case[2]
    figs = {"profile": plots.plot_profile(api.profile(design), design),
            "conjugate": plots.plot_conjugate(points, design, metrics),
            "convergence": plots.plot_convergence(ga_result),
            "pareto": plots.plot_convergence(nsga2_result),
            "sensitivity": plots.plot_sensitivity(sens),
            "check_angles": check_plots.plot_check_angles(d2, design.check),
            "check_worst_pose": worst_pose_figure(design, check_case)}
    for name, fig in figs.items():
        texts = figure_strings(fig)
        assert texts, name
        for t in texts:
            assert not UM_UNIT.search(t), (name, t)
    assert any("µm" in t for t in figure_strings(figs["check_angles"]))
    # Nor any string in the plot modules (labels built only on some inputs, too).
    for module in (plots, check_plots):
        tree = ast.parse(Path(module.__file__).read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                assert not UM_UNIT.search(node.value), (module.__name__, node.lineno,
                                                        node.value)


def _rgb(colour) -> tuple[float, ...]:
    from matplotlib.colors import to_rgba

    return tuple(round(c, 3) for c in to_rgba(colour)[:3])


def _colours(artist) -> set[tuple[float, ...]]:
    """The colours a reader sees of a patch (face, and edge if drawn) or a line (line if
    drawn, markers if any)."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    out = set()
    if isinstance(artist, Patch):
        if artist.get_fill() and artist.get_facecolor()[3] > 0:
            out.add(_rgb(artist.get_facecolor()))
        if artist.get_linewidth() > 0 and artist.get_edgecolor()[3] > 0:
            out.add(_rgb(artist.get_edgecolor()))
    elif isinstance(artist, Line2D):
        if artist.get_linestyle() not in ("None", "none", "", " "):
            out.add(_rgb(artist.get_color()))
        if artist.get_marker() not in (None, "None", "none", "", " "):
            out.add(_rgb(artist.get_markeredgecolor()))
    return out


def test_worst_pose_has_a_legend_for_every_colour(design, check_case, tmp_path):
    """Issue 9: the worst-pose picture had no legend for its colours."""
    fig = worst_pose_figure(design, check_case)
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend()]
    assert len(legends) == 1
    legend = legends[0]
    texts = [t.get_text() for t in legend.get_texts()]
    for word in ("flexspline", "rigid gear", f"tooth {check_case[3]['tooth']}", "closest"):
        assert any(word in t for t in texts), (word, texts)
    named = set().union(*(_colours(h) for h in legend.legend_handles))
    ax = fig.axes[0]
    drawn_artists = list(ax.patches) + list(ax.lines)
    for inset in ax.child_axes:
        drawn_artists += list(inset.patches) + list(inset.lines)
    families = set().union(*(_colours(a) for a in drawn_artists))
    assert len(families) >= 4
    assert families <= named, families - named
    assert_png(fig, tmp_path / "check_worst_pose.png")

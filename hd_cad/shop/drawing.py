"""A shop drawing per gear: the whole part, a magnified tooth (or tooth space) with its key
points, the tooth-data table and a title block, on one A3 landscape sheet (matplotlib object
API, no pyplot state; nothing is shown).

The sheet is laid out in paper millimetres (the ``*_BOX_MM`` constants: left, bottom, right,
top from the sheet's lower left corner), and each view's axes map the gear's millimetres onto
paper at a true drawing scale (ISO 5455 scales), so the printed sheet can be measured. Text is
plain Unicode (mathtext only for the symbol column and the key-point letters), so the SVG keeps
it as text and the PDF's text can be extracted. No dates are written: the same inputs give the
same files.
"""

from __future__ import annotations

import math
import textwrap
from typing import TYPE_CHECKING

import numpy as np

from hd_cad.design import ACCURACY_GRADES
from hd_cad.errors import DesignError
from hd_cad.sections.primitives import Circle, Loop
from hd_cad.shop.gears import ShopGear, outward_normals, sample_chain

if TYPE_CHECKING:                                  # pragma: no cover - typing only
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from hd_cad.shop.pins import PinDimension

__all__ = ["tooth_data_rows", "gear_drawing", "save_drawing", "SHEET_MM", "TABLE_BOX_MM", "TABLE_VALUES_BOX_MM",
           "MAIN_BOX_MM", "DETAIL_BOX_MM", "TITLE_BOX_MM", "KEYS_BOX_MM", "NOTES_BOX_MM",
           "ACCURACY_GRADES"]

#: A3 landscape (mm).
SHEET_MM = (420.0, 297.0)
#: The drawing frame (ISO 5457: 20 mm filing margin on the left, 10 mm elsewhere).
FRAME_MM = (20.0, 10.0, 410.0, 287.0)
#: Sheet regions (left, bottom, right, top; mm from the sheet's lower left corner).
MAIN_BOX_MM = (22.0, 147.0, 172.0, 285.0)
DETAIL_BOX_MM = (22.0, 12.0, 226.0, 144.0)
NOTES_BOX_MM = (176.0, 150.0, 286.0, 283.0)
TABLE_BOX_MM = (290.0, 148.0, 410.0, 287.0)
#: The tooth-data table's header height (mm) and its column splits (fractions of its width).
TABLE_HEAD_MM = 8.0
TABLE_COLUMNS = (0.55, 0.67)
#: The value column of the tooth-data table, below its header (mm).
TABLE_VALUES_BOX_MM = (TABLE_BOX_MM[0] + TABLE_COLUMNS[1] * (TABLE_BOX_MM[2] - TABLE_BOX_MM[0]),
                       TABLE_BOX_MM[1], TABLE_BOX_MM[2], TABLE_BOX_MM[3] - TABLE_HEAD_MM)
KEYS_BOX_MM = (290.0, 56.0, 410.0, 144.0)
TITLE_BOX_MM = (230.0, 10.0, 410.0, 52.0)

#: Drawing scales (ISO 5455): enlargements for the detail, reductions and 1:1 for the part.
_ENLARGE = (100.0, 50.0, 20.0, 10.0, 5.0, 2.0, 1.0)
_REDUCE = (5.0, 2.0, 1.0, 0.5, 0.2, 0.1, 0.05, 0.02)

_PT_PER_MM = 72.0 / 25.4
# ISO 128 line widths (mm -> pt): wide 0.5, narrow 0.25, extra narrow 0.18
_WIDE, _NARROW, _THIN = 0.5 * _PT_PER_MM, 0.25 * _PT_PER_MM, 0.18 * _PT_PER_MM
# line types in points (dashes not scaled by the width): long-dash dot, long-dash double-dot
_CHAIN = (0, (12.0, 2.5, 1.2, 2.5))
_PHANTOM = (0, (12.0, 2.0, 1.2, 2.0, 1.2, 2.0))
_FONT = 7.5                                        # body text (pt)
_INK = "black"

#: The symbol (mathtext) of each tooth-data row label.
SYMBOLS: dict[str, str] = {
    "Number of teeth": r"$z$", "Module": r"$m$", "Pitch diameter": r"$d$",
    "Tip diameter": r"$d_a$", "Root diameter": r"$d_f$",
    "Convex arc radius (tip flank)": r"$\rho_a$",
    "Concave arc radius (root flank)": r"$\rho_f$",
    "Tangent inclination to tooth axis": r"$\gamma$",
    "Height of B above pitch line": r"$h_{l1}$", "Depth of C below pitch line": r"$h_{l2}$",
    "Space/tooth ratio on pitch line": r"$K$", "Tooth/space ratio on pitch line": r"$K$",
    "Tooth thickness on pitch circle (arc)": r"$s$",
    "Space width on pitch circle (arc)": r"$e$",
    "Tooth thickness on reference circle (arc)": r"$s$",
    "Space width on reference circle (arc)": r"$e$",
    "Reference circle diameter (s, e, dM/ds)": r"$d_y$",
    "Chordal tooth thickness": r"$s_c$", "Chordal height": r"$h_c$",
    "Pin diameter": r"$D_M$", "Dimension over pins": r"$M_d$",
    "Dimension between pins": r"$M_d$", "Change of M per tooth thickness": r"$dM/ds$",
    "Backlash (circumferential, pitch circle)": r"$j_t$",
    "Working flank radii": r"$r_w$", "Mating circular spline teeth": r"$z_2$",
    "Mating flexspline teeth": r"$z_1$",
}


# --------------------------------------------------------------------------------------------
# Tooth data
# --------------------------------------------------------------------------------------------

def _mm(v: float, digits: int = 3) -> str:
    return f"{float(v):.{digits}f} mm"


def _dim(v: float) -> str:
    """A dimension as drawn: at most 3 decimals, no trailing zeros (112, 97.2, 106.95)."""
    s = f"{float(v):.3f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def tooth_data_rows(gear: ShopGear, pins: "PinDimension", *, accuracy_grade: int | None,
                    mating_teeth: int | None = None) -> tuple[tuple[str, str], ...]:
    """The tooth-data table of ``gear`` (ISO/DIN style): (label, value with unit) rows, mm.

    External gear (the flexspline): the DCA profile values, the arc tooth thickness, the
    chordal thickness and height and the dimension over pins. Internal gear: its flank is
    conjugate to the mating flexspline (``mating_teeth`` teeth), a B-spline (or biarcs)
    within its tolerance; the arc space width and the dimension between pins.
    ``accuracy_grade``: the ISO 1328-1 flank tolerance class (None: not stated)."""
    if accuracy_grade is not None and int(accuracy_grade) not in ACCURACY_GRADES:
        raise DesignError(f"shop.accuracy_grade = {accuracy_grade}: must be an ISO 1328-1 "
                          f"flank tolerance class, 1 to 11")
    if mating_teeth is not None and int(mating_teeth) < 1:
        raise DesignError(f"mating_teeth = {mating_teeth}: the mating gear's number of "
                          f"teeth must be positive")
    if pins.internal != gear.internal or pins.gear != gear.name:
        raise ValueError(f"pin dimension of {pins.gear!r} given for the {gear.name!r}")
    v = gear.values
    on_pitch = abs(float(getattr(pins, "reference_radius_mm", gear.pitch_radius_mm))
                   - gear.pitch_radius_mm) < 1e-9
    circ = "pitch circle" if on_pitch else "reference circle"
    rows: list[tuple[str, str]] = [
        ("Number of teeth", f"{gear.teeth:d}"),
        ("Module", f"{gear.module_mm:g} mm"),
    ]
    if not gear.internal:
        kdef = str(v.get("K_definition", "slot/tooth"))
        k_label = ("Space/tooth ratio on pitch line" if kdef == "slot/tooth"
                   else "Tooth/space ratio on pitch line")
        rows += [
            ("Tooth profile", "double circular arc (DCA)"),
            ("Pitch diameter", _mm(2.0 * gear.pitch_radius_mm)),
            ("Tip diameter", _mm(2.0 * gear.tip_radius_mm)),
            ("Root diameter", _mm(2.0 * gear.root_radius_mm)),
            ("Convex arc radius (tip flank)", _mm(v["rho_a_mm"])),
            ("Concave arc radius (root flank)", _mm(v["rho_f_mm"])),
            ("Tangent inclination to tooth axis", f"{float(v['gamma_deg']):.2f}°"),
            ("Height of B above pitch line", _mm(v["h_l1_mm"])),
            ("Depth of C below pitch line", _mm(v["h_l2_mm"])),
            (k_label, f"{float(v['K']):.3f}"),
            (f"Tooth thickness on {circ} (arc)", _mm(pins.tooth_thickness_mm)),
            ("Chordal tooth thickness", _mm(pins.chordal_thickness_mm)),
            ("Chordal height", _mm(pins.chordal_height_mm)),
        ]
    else:
        flank = str(v.get("flank", "bspline"))
        form = "B-spline" if flank == "bspline" else "biarcs"
        tol = v.get("tolerance_mm")
        rows += [
            ("Tooth profile", "conjugate to DCA flexspline"),
            ("Flank form", f"{form} within {float(tol):.4f} mm" if tol is not None else form),
            ("Pitch diameter", _mm(2.0 * gear.pitch_radius_mm)),
            ("Tip diameter", _mm(2.0 * gear.tip_radius_mm)),
            ("Root diameter", _mm(2.0 * gear.root_radius_mm)),
            (f"Space width on {circ} (arc)", _mm(pins.space_width_mm)),
            (f"Tooth thickness on {circ} (arc)", _mm(pins.tooth_thickness_mm)),
        ]
    if not on_pitch:
        rows.append(("Reference circle diameter (s, e, dM/ds)",
                     _mm(2.0 * pins.reference_radius_mm)))
    rows += [
        ("Pin diameter", _mm(pins.pin_diameter_mm)),
        (f"Dimension {pins.kind}", _mm(pins.dimension_mm)),
        # per tooth thickness s for every gear: an internal gear's space narrows as s grows
        ("Change of M per tooth thickness", f"{float(pins.dM_ds):.3f}"),
    ]
    if "backlash_mm" in v:
        rows.append(("Backlash (circumferential, pitch circle)", _mm(v["backlash_mm"])))
    else:
        rows.append(("Backlash (circumferential, pitch circle)", "in the mating gear"))
    lo, hi = gear.working_radii_mm
    rows.append(("Working flank radii", f"{lo:.3f} to {hi:.3f} mm"))
    rows.append(("Accuracy grade", "not stated" if accuracy_grade is None
                 else f"ISO 1328-1 grade {int(accuracy_grade)}"))
    if mating_teeth is not None:
        rows.append(("Mating flexspline teeth" if gear.internal
                     else "Mating circular spline teeth", f"{int(mating_teeth):d}"))
    return tuple(rows)


# --------------------------------------------------------------------------------------------
# Sheet helpers
# --------------------------------------------------------------------------------------------

def _frac(box: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """(left, bottom, width, height) figure fractions of a sheet box in mm."""
    w, h = SHEET_MM
    return (box[0] / w, box[1] / h, (box[2] - box[0]) / w, (box[3] - box[1]) / h)


def _paper_axes(fig: "Figure", box) -> "Axes":
    """Axes over ``box`` whose data units are sheet millimetres (origin at the box's lower
    left)."""
    ax = fig.add_axes(_frac(box))
    ax.set_xlim(0.0, box[2] - box[0])
    ax.set_ylim(0.0, box[3] - box[1])
    ax.set_axis_off()
    return ax


def _view_axes(fig: "Figure", box, centre: tuple[float, float], scale: float) -> "Axes":
    """Axes over ``box`` showing the gear frame (mm) around ``centre`` at ``scale`` (paper
    mm per part mm)."""
    ax = fig.add_axes(_frac(box))
    w, h = (box[2] - box[0]) / scale, (box[3] - box[1]) / scale
    ax.set_xlim(centre[0] - w / 2.0, centre[0] + w / 2.0)
    ax.set_ylim(centre[1] - h / 2.0, centre[1] + h / 2.0)
    ax.set_aspect("auto")
    ax.set_axis_off()
    return ax


def _text_width_mm(s: str, size: float, weight: str = "normal") -> float:
    from matplotlib.font_manager import FontProperties
    from matplotlib.textpath import TextToPath

    prop = FontProperties(size=size, weight=weight)
    w, _, _ = TextToPath().get_text_width_height_descent(s, prop, ismath=False)
    return w / _PT_PER_MM


def _fit_size(s: str, width_mm: float, size: float, weight: str = "normal",
              smallest: float = 5.0) -> float:
    """The font size (pt) at most ``size`` at which ``s`` fits in ``width_mm``."""
    w = _text_width_mm(s, size, weight)
    return size if w <= width_mm else max(smallest, size * width_mm / w)


def _wrap(s: str, width_mm: float, size: float) -> list[str]:
    """``s`` broken into lines no wider than ``width_mm`` at ``size`` pt."""
    per_char = _text_width_mm("abcdefghijklmnopqrstuvwxyz0123456789 ", size) / 37.0
    lines = textwrap.wrap(s, max(8, int(width_mm / per_char)))
    while any(_text_width_mm(x, size) > width_mm for x in lines):
        n = max(len(x) for x in lines) - 2
        lines = textwrap.wrap(s, max(8, n))
    return lines


def _scale_label(s: float) -> str:
    return f"{_dim(s)}:1" if s >= 1.0 else f"1:{_dim(1.0 / s)}"


def _pick_scale(candidates, need_w: float, need_h: float, box) -> float:
    w, h = box[2] - box[0], box[3] - box[1]
    for s in candidates:
        if need_w * s <= w and need_h * s <= h:
            return s
    return candidates[-1]


def _toothed_loop(gear: ShopGear) -> Loop:
    """The section's loop that carries the teeth (its radii straddle the middle of the
    teeth)."""
    loops = [gear.section.outer] + [h for h in gear.section.holes if isinstance(h, Loop)]
    r_mid = 0.5 * (gear.tip_radius_mm + gear.root_radius_mm)
    for lp in loops:
        r = np.hypot(*lp.sample(4).T)
        if r.min() < r_mid < r.max():
            return lp
    return gear.section.outer


def _line(ax, xy, lw=_WIDE, ls="-", **kw):
    ax.plot(xy[:, 0], xy[:, 1], color=kw.pop("color", _INK), lw=lw, ls=ls,
            solid_capstyle="round", **kw)


def _circle_xy(cx: float, cy: float, r: float, n: int = 721,
               t0: float = 0.0, t1: float = 2.0 * math.pi) -> np.ndarray:
    t = np.linspace(t0, t1, n)
    return np.column_stack([cx + r * np.cos(t), cy + r * np.sin(t)])


def _arrow(ax, tip, tail, lw=_NARROW):
    ax.annotate("", xy=tip, xytext=tail,
                arrowprops=dict(arrowstyle="-|>,head_length=0.7,head_width=0.22",
                                lw=lw, color=_INK, shrinkA=0, shrinkB=0,
                                mutation_scale=10))


# --------------------------------------------------------------------------------------------
# The views
# --------------------------------------------------------------------------------------------

def _main_view(fig, gear: ShopGear, detail_centre, detail_radius, detail_letter):
    sec = gear.section
    loops = [sec.outer] + [h for h in sec.holes if isinstance(h, Loop)]
    circles = [h for h in sec.holes if isinstance(h, Circle)]
    r_out = max(float(np.hypot(*lp.sample(2).T).max()) for lp in loops)
    box = MAIN_BOX_MM
    scale = _pick_scale(_REDUCE, 2.0 * r_out + 24.0, 2.0 * r_out + 24.0, box)
    ax = _view_axes(fig, box, (0.0, 0.0), scale)
    ax.set_label("main view")
    toothed = _toothed_loop(gear)
    for lp in loops:
        n = 4 if lp is toothed else 48
        xy = lp.sample(n)
        xy = np.vstack([xy, xy[:1]])
        _line(ax, xy, lw=_NARROW if lp is toothed else _WIDE)
    for c in circles:
        _line(ax, _circle_xy(c.center[0], c.center[1], c.radius, 181), lw=_WIDE)
    # centre lines and the pitch circle (narrow long-dash dot)
    ext = r_out + 5.0 / scale
    for xy in (np.array([[-ext, 0.0], [ext, 0.0]]), np.array([[0.0, -ext], [0.0, ext]])):
        _line(ax, xy, lw=_THIN, ls=_CHAIN)
    _line(ax, _circle_xy(0.0, 0.0, gear.pitch_radius_mm), lw=_THIN, ls=_CHAIN)
    # bolt holes: count, diameter and the hole circle
    holes = [c for c in circles if math.hypot(*c.center) > 1e-6]
    bores = [c for c in circles if math.hypot(*c.center) <= 1e-6]
    dims = []                                   # (radius, angle deg, text)
    if holes:
        pcd = float(np.mean([math.hypot(*c.center) for c in holes]))
        _line(ax, _circle_xy(0.0, 0.0, pcd), lw=_THIN, ls=_CHAIN)
        for c in holes:
            a = math.atan2(c.center[1], c.center[0])
            u = np.array([math.cos(a), math.sin(a)])
            d = 1.4 * c.radius
            _line(ax, np.array([c.center - d * u, c.center + d * u]), lw=_THIN, ls="-")
        # leader to the hole nearest 60 deg from +X (upper right)
        h = min(holes, key=lambda c: abs(math.atan2(c.center[1], c.center[0])
                                         - math.radians(60.0)))
        a = math.atan2(h.center[1], h.center[0])
        p_edge = (h.center[0] + h.radius * math.cos(a), h.center[1] + h.radius * math.sin(a))
        knee = (h.center[0] + (h.radius + 9.0 / scale) * math.cos(a),
                h.center[1] + (h.radius + 9.0 / scale) * math.sin(a))
        _arrow(ax, p_edge, knee)
        end = (knee[0] + 4.0 / scale, knee[1])
        _line(ax, np.array([knee, end]), lw=_NARROW)
        ax.text(end[0] + 0.8 / scale, end[1], f"{len(holes)}× ⌀{_dim(2 * h.radius)} "
                f"on ⌀{_dim(2 * pcd)}", fontsize=_FONT, va="center", ha="left")
    outer_c = [(lp, float(np.hypot(*lp.sample(8).T).max())) for lp in loops
               if lp is not toothed]
    for lp, r in outer_c:
        dims.append((r, 150.0, f"⌀{_dim(2 * r)}"))
    for c in bores:
        dims.append((c.radius, 210.0, f"⌀{_dim(2 * c.radius)}"))
    for r, ang, text in dims:
        _diameter_dim(ax, r, math.radians(ang), text, scale)
    # detail callout
    cx, cy = detail_centre
    _line(ax, _circle_xy(cx, cy, detail_radius, 181), lw=_NARROW)
    lx, ly = cx + detail_radius * 0.7071, cy + detail_radius * 0.7071
    tx, ty = lx + 5.0 / scale, ly + 5.0 / scale
    _line(ax, np.array([[lx, ly], [tx, ty]]), lw=_NARROW)
    ax.text(tx + 0.6 / scale, ty, detail_letter, fontsize=10, fontweight="bold",
            ha="left", va="bottom")
    return ax, scale


def _diameter_dim(ax, r: float, ang: float, text: str, scale: float):
    """A diameter dimension across the circle of radius ``r`` at angle ``ang``, the value
    written outside beyond its upper end."""
    u = np.array([math.cos(ang), math.sin(ang)])
    p0, p1 = -r * u, r * u
    _arrow(ax, tuple(p1), tuple(0.6 * p1))
    _arrow(ax, tuple(p0), tuple(0.6 * p0))
    _line(ax, np.array([0.6 * p0, 0.6 * p1]), lw=_NARROW)
    # the value outside, on a short leader beyond p0 or p1 (whichever is above)
    p = p1 if p1[1] >= p0[1] else p0
    q = p + (7.0 / scale) * (p / np.linalg.norm(p))
    _line(ax, np.array([p, q]), lw=_NARROW)
    side = 1.0 if q[0] >= 0 else -1.0
    e = q + np.array([side * 3.0 / scale, 0.0])
    _line(ax, np.array([q, e]), lw=_NARROW)
    ax.text(e[0] + side * 0.6 / scale, e[1], text, fontsize=_FONT, va="center",
            ha="left" if side > 0 else "right")


def _loop_run(loop: Loop, half_angle: float, n: int) -> np.ndarray:
    """The points of ``loop`` within ``half_angle`` (rad) of +Y, in loop order (m, 2)."""
    xy = loop.sample(n)
    phi = np.arctan2(xy[:, 0], xy[:, 1])                 # from +Y, + towards +X
    start = int(np.argmax(np.abs(phi)))
    xy, phi = np.roll(xy, -start, axis=0), np.roll(phi, -start)
    idx = np.nonzero(np.abs(phi) < half_angle)[0]
    return xy[idx[0]: idx[-1] + 1]


def _detail_view(fig, gear: ShopGear, pins: "PinDimension | None", letter: str):
    box = DETAIL_BOX_MM
    title_h = 9.0
    vbox = (box[0], box[1], box[2], box[3] - title_h)
    h_tooth = abs(gear.root_radius_mm - gear.tip_radius_mm)
    pitch = math.pi * gear.module_mm
    scale = _pick_scale(_ENLARGE, 1.7 * pitch, 2.3 * h_tooth, vbox)
    r_lo = min(gear.tip_radius_mm, gear.root_radius_mm)
    r_hi = max(gear.tip_radius_mm, gear.root_radius_mm)
    yc = 0.5 * (r_lo + r_hi) + 0.04 * h_tooth
    ax = _view_axes(fig, vbox, (0.0, yc), scale)
    ax.set_label("detail view")
    x0, x1 = ax.get_xlim()
    half = 0.5 * (x1 - x0)
    loop = _toothed_loop(gear)
    per_item = max(1, len(loop.items) // gear.teeth)
    # material lightly tinted, outline as a visible (wide) line
    run = _loop_run(loop, 1.15 * half / r_lo, 40 if per_item <= 16 else 8)
    far = (r_lo - 2.0 * h_tooth) if not gear.internal else (r_hi + 2.0 * h_tooth)
    a0, a1 = math.atan2(run[-1, 0], run[-1, 1]), math.atan2(run[0, 0], run[0, 1])
    poly = np.vstack([run, [[far * math.sin(a0), far * math.cos(a0)],
                            [far * math.sin(a1), far * math.cos(a1)]]])
    ax.fill(poly[:, 0], poly[:, 1], color="0.90", lw=0, zorder=0)
    _line(ax, run, lw=_WIDE, zorder=3)
    obstacles = [run]                               # drawn points the labels keep off
    # the local tip, pitch and root circles (narrow; the pitch circle long-dash dot)
    span = 1.3 * half / r_lo
    t0, t1 = math.pi / 2 - span, math.pi / 2 + span
    circles = [("tip circle", r"d_a", gear.tip_radius_mm, "-"),
               ("pitch circle", r"d", gear.pitch_radius_mm, _CHAIN),
               ("root circle", r"d_f", gear.root_radius_mm, "-")]
    if pins is not None and abs(pins.reference_radius_mm - gear.pitch_radius_mm) > 1e-9:
        circles.append(("reference circle", r"d_y", pins.reference_radius_mm, "--"))
    circles.sort(key=lambda c: c[2])
    for i, (name, sym, r, ls) in enumerate(circles):
        _line(ax, _circle_xy(0.0, 0.0, r, 201, t0, t1), lw=_THIN, ls=ls, zorder=2)
        # label at the left edge, above the circle (below it when the next is close)
        below = i + 1 < len(circles) and (circles[i + 1][2] - r) * scale < 5.0
        xl = x0 + 1.5 / scale
        yl = math.sqrt(max(r * r - xl * xl, 0.0))
        ax.text(xl, yl + (-0.6 if below else 0.6) / scale, f"{name} ⌀{2 * r:.3f}",
                fontsize=_FONT - 0.5, ha="left", va="top" if below else "bottom", zorder=5,
                bbox=dict(fc="white", ec="none", pad=0.3, alpha=0.85))
    # centre line of the tooth (flexspline) or space (internal gear) 0 on +Y, and of the
    # space the right flank bounds
    axes_ = [math.pi / 2]
    if not gear.internal:
        axes_.append(gear.space_axis_rad)
    for a in axes_:
        c = np.array([math.cos(a), math.sin(a)])
        _line(ax, np.array([(r_lo - 0.35 * h_tooth) * c, (r_hi + 0.35 * h_tooth) * c]),
              lw=_THIN, ls=_CHAIN, zorder=2)
    # the working band: a wide long-dash dot line just off each flank, in the space
    fp = sample_chain(gear.right_flank, 200)
    nrm = outward_normals(gear, fp)
    r = np.hypot(*fp.xy.T)
    lo, hi = gear.working_radii_mm
    w = (r >= lo - 1e-9) & (r <= hi + 1e-9)
    off = 1.6 / scale
    band = fp.xy[w] + off * nrm[w]
    order = np.argsort(np.hypot(*band.T))
    band = band[order]
    for sgn in (1.0, -1.0):                     # the right flank and its mirror image
        b = band * np.array([sgn, 1.0])
        _line(ax, b, lw=_WIDE, ls=_CHAIN, color="#1f4e9c", zorder=4)
    # arcs' radii and centres (flexspline), key points on the right flank
    kp = gear.key_points
    if not gear.internal:
        arcs = [(p, kind) for p, kind in zip(gear.right_flank, gear.flank_kinds)
                if type(p).__name__ == "Arc"]
        for p, kind in arcs:
            c = np.asarray(p.center)
            for q in (p.start, p.end):
                _line(ax, np.array([c, q]), lw=_THIN, ls="-", color="0.35", zorder=2)
                obstacles.append(c + np.linspace(0, 1, 30)[:, None] * (np.asarray(q) - c))
            mid = np.asarray(p.mid)
            _arrow(ax, tuple(mid), tuple(c + 0.3 * (mid - c)), lw=_NARROW)
            _line(ax, np.array([c, c + 0.3 * (mid - c)]), lw=_NARROW, zorder=2)
            t = c + 0.62 * (mid - c)
            ang = math.degrees(math.atan2(mid[1] - c[1], mid[0] - c[0]))
            if ang > 90 or ang < -90:
                ang += 180
            obstacles.append(np.array([t]))
            ax.text(t[0], t[1], f"R{p.radius:.3f}", fontsize=_FONT - 0.5, rotation=ang,
                    rotation_mode="anchor", ha="center", va="bottom", zorder=5)
    if pins is not None:
        a = gear.space_axis_rad
        rc = pins.pin_centre_radius_mm
        rp = 0.5 * pins.pin_diameter_mm
        pc = np.array([rc * math.cos(a), rc * math.sin(a)])
        _line(ax, _circle_xy(pc[0], pc[1], rp, 181), lw=_NARROW, ls=_PHANTOM, color="0.25",
              zorder=3)
        obstacles.append(_circle_xy(pc[0], pc[1], rp, 90))
        # the label in the free space beyond the tip circle, on a leader from the pin
        # (internal gear: to the left, away from the key points' letters on the right)
        up = -1.0 if gear.internal else 1.0
        side = -1.0 if gear.internal else 1.0
        edge = pc + rp * np.array([side * math.cos(math.radians(60)),
                                   up * math.sin(math.radians(60))])
        yt = gear.tip_radius_mm + up * 10.0 / scale
        tx = edge[0] + side * 10.0 / scale
        ax.annotate(f"pin ⌀{pins.pin_diameter_mm:.3f}", xy=tuple(edge), xytext=(tx, yt),
                    fontsize=_FONT, ha="left" if side > 0 else "right",
                    va="bottom" if up > 0 else "top",
                    color="0.2", zorder=5,
                    arrowprops=dict(arrowstyle="-", lw=_THIN, color="0.3", shrinkA=0,
                                    shrinkB=0))
    _key_labels(ax, gear, kp, scale, np.vstack(obstacles))
    # the view's title
    tax = _paper_axes(fig, (box[0], box[3] - title_h, box[2], box[3]))
    what = "tooth space 0" if gear.internal else "tooth 0"
    tax.text(0.5 * (box[2] - box[0]), 4.4, f"{letter} ({_scale_label(scale)})",
             fontsize=11, fontweight="bold", ha="center", va="bottom")
    tax.text(0.5 * (box[2] - box[0]), 0.8, f"{what}, both flanks; working flank: wide "
             f"long-dash dot line", fontsize=_FONT - 0.5, ha="center", va="bottom")
    return ax, scale


def _key_labels(ax, gear: ShopGear, kp: dict, scale: float, obstacles: np.ndarray):
    """Dots on the key points, the letters set off into the space (internal gear: into the
    tooth) on leaders, spread so that no two overlap; an arc centre's letter beside it, on
    the side farthest from the drawn ``obstacles`` (m, 2)."""
    fp = sample_chain(gear.right_flank, 50)
    nrm = outward_normals(gear, fp)
    names = list(kp)
    pts = np.array([kp[k] for k in names], float)
    on_flank = np.array([not k.startswith("O") for k in names])
    # label positions: along the outward normal of the nearest flank point (paper 6 mm)
    lab = np.empty_like(pts)
    for i, p in enumerate(pts):
        j = int(np.argmin(np.hypot(*(fp.xy - p).T)))
        side = -1.0 if gear.internal else 1.0          # internal: into the tooth
        d = side * nrm[j] if on_flank[i] else np.array([1.0, 0.0])
        if on_flank[i]:                                # turned up to 40 deg for clearance
            best = -1.0
            for a in np.radians([0.0, -20.0, 20.0, -40.0, 40.0]):
                c, sn = math.cos(a), math.sin(a)
                u = np.array([c * d[0] - sn * d[1], sn * d[0] + c * d[1]])
                q = p + (6.0 / scale) * u
                clear = float(np.min(np.hypot(*(obstacles - q).T)))
                if clear > best + 0.5 / scale:
                    best, dd = clear, u
            d = dd
        lab[i] = p + (6.0 / scale) * d
    # spread the flank labels vertically, in the points' order: at least 5 mm apart
    idx = [i for i in np.argsort(pts[:, 1]) if on_flank[i]]
    for a, b in zip(idx, idx[1:]):
        lab[b, 1] = max(lab[b, 1], lab[a, 1])
    gap = 5.0 / scale
    for a, b in zip(idx, idx[1:]):
        if lab[b, 1] - lab[a, 1] < gap:
            lab[b, 1] = lab[a, 1] + gap
    for i, k in enumerate(names):
        p = pts[i]
        ax.plot([p[0]], [p[1]], "o", ms=3.2, color=_INK, zorder=6)
        text = k if not k.startswith("O_") else rf"$O_{k[2:]}$"
        if k.startswith("J"):
            text = rf"$J_{k[1:]}$"
        if on_flank[i]:
            ax.annotate(text, xy=tuple(p), xytext=tuple(lab[i]), fontsize=_FONT + 1,
                        ha="left" if lab[i, 0] >= p[0] else "right", va="center",
                        zorder=6, arrowprops=dict(arrowstyle="-", lw=_THIN, color="0.3",
                                                  shrinkA=1, shrinkB=2))
        else:
            best, where = -1.0, None
            for a in np.radians(np.arange(0.0, 360.0, 22.5)):
                u = np.array([math.cos(a), math.sin(a)])
                q = p + (3.2 / scale) * u
                clear = float(np.min(np.hypot(*(obstacles - q).T)))
                if clear > best + 1e-12:
                    best, where = clear, (q, u)
            q, u = where
            ax.text(q[0], q[1], text, fontsize=_FONT + 1, zorder=6,
                    ha="left" if u[0] > 0.38 else ("right" if u[0] < -0.38 else "center"),
                    va="bottom" if u[1] > 0.38 else ("top" if u[1] < -0.38 else "center"))


# --------------------------------------------------------------------------------------------
# Tables and the title block
# --------------------------------------------------------------------------------------------

def _table(fig, rows, box):
    ax = _paper_axes(fig, box)
    w, h = box[2] - box[0], box[3] - box[1]
    head = TABLE_HEAD_MM
    rh = min(6.0, (h - head) / max(len(rows), 1))
    c1, c2 = TABLE_COLUMNS[0] * w, TABLE_COLUMNS[1] * w      # designation | symbol | value
    lw = _NARROW
    ax.plot([0, w, w, 0, 0], [h, h, h - head - rh * len(rows), h - head - rh * len(rows), h],
            color=_INK, lw=_WIDE)
    ax.text(1.5, h - head / 2, "TOOTH DATA", fontsize=9, fontweight="bold", va="center")
    ax.text(w - 1.5, h - head / 2, "dimensions in mm", fontsize=_FONT - 1, va="center",
            ha="right")
    ax.plot([0, w], [h - head] * 2, color=_INK, lw=_WIDE)
    for i, (label, value) in enumerate(rows):
        yt = h - head - i * rh
        yb = yt - rh
        ax.plot([0, w], [yb, yb], color=_INK, lw=lw)
        ym = 0.5 * (yt + yb)
        ax.text(1.2, ym, label, fontsize=_fit_size(label, c1 - 2.0, _FONT), va="center")
        sym = SYMBOLS.get(label, "")
        if sym:
            ax.text(0.5 * (c1 + c2), ym, sym, fontsize=_FONT + 0.5, va="center",
                    ha="center")
        ax.text(c2 + 1.2, ym, value, fontsize=_fit_size(value, w - c2 - 2.0, _FONT),
                va="center")
    yb = h - head - rh * len(rows)
    for x in (c1, c2):
        ax.plot([x, x], [h - head, yb], color=_INK, lw=lw)
    return ax


def _keys_table(fig, gear: ShopGear, box):
    ax = _paper_axes(fig, box)
    w, h = box[2] - box[0], box[3] - box[1]
    kp = gear.key_points
    head, sub = 8.0, 5.5
    rh = min(5.5, (h - head - sub) / max(len(kp), 1))
    cols = (0.0, 0.2 * w, 0.47 * w, 0.74 * w, w)
    bottom = h - head - sub - rh * len(kp)
    ax.plot([0, w, w, 0, 0], [h, h, bottom, bottom, h], color=_INK, lw=_WIDE)
    what = "tooth space 0" if gear.internal else "tooth 0"
    ax.text(1.5, h - head / 2, f"KEY POINTS, {what.upper()} (right flank)", fontsize=8,
            fontweight="bold", va="center")
    ax.plot([0, w], [h - head] * 2, color=_INK, lw=_WIDE)
    for c, t in zip(cols, ("point", "x", "y", "radius r")):
        ax.text(c + 1.2, h - head - sub / 2, t, fontsize=_FONT - 0.5, va="center",
                style="italic")
    ax.plot([0, w], [h - head - sub] * 2, color=_INK, lw=_NARROW)
    for i, (k, (x, y)) in enumerate(kp.items()):
        ym = h - head - sub - (i + 0.5) * rh
        name = rf"$O_{k[2:]}$" if k.startswith("O_") else (
            rf"$J_{k[1:]}$" if k.startswith("J") else k)
        ax.text(cols[0] + 1.2, ym, name, fontsize=_FONT + 0.5, va="center")
        for c, v in zip(cols[1:4], (x, y, math.hypot(x, y))):
            ax.text(c + 1.2, ym, f"{v:.4f}", fontsize=_FONT, va="center")
        ax.plot([0, w], [ym - rh / 2] * 2, color=_INK, lw=_THIN)
    for c in cols[1:4]:
        ax.plot([c, c], [h - head, bottom], color=_INK, lw=_NARROW)
    # what runs between the points: the right flank's pieces, in its order
    names = list(kp)
    flank_names = [k for k in names if not k.startswith("O")]
    if gear.internal:
        seq = flank_names                               # J0 (tip) ... Jn (root)
    else:
        seq = ["D", "C", "B", "A"] if set("ABCD") <= set(flank_names) else flank_names
    plain = {k: (k.replace("_", "") if k.startswith("O_") else k) for k in names}
    pieces = [f"{plain[a]}-{plain[b]} {kind}" for a, b, kind in
              zip(seq, seq[1:], gear.flank_kinds)]
    note = ("Right flank: " + ", ".join(pieces) + ". Gear frame: origin on the gear axis, "
            f"+Y through the middle of {what}; the left flank is the mirror image in the Y axis.")
    for j, line in enumerate(_wrap(note, w - 2.0, _FONT - 0.5)):
        ax.text(1.0, bottom - 3.5 - j * 3.4, line, fontsize=_FONT - 0.5, va="center")
    return ax


def _notes(fig, gear: ShopGear, detail_letter: str, detail_scale: float, box):
    ax = _paper_axes(fig, box)
    w, h = box[2] - box[0], box[3] - box[1]
    lo, hi = gear.working_radii_mm
    kind = "internal" if gear.internal else "external"
    notes = [
        "Dimensions in mm. Tooth data and flank form in the TOOTH DATA table.",
        f"{gear.teeth} {kind} teeth drawn from the exact flank; detail {detail_letter} "
        f"({_scale_label(detail_scale)}) shows {'tooth space' if gear.internal else 'tooth'}"
        " 0 with both flanks and the key points.",
        f"Working flank (wide long-dash dot line): radius {lo:.3f} to {hi:.3f} mm, on every "
        "flank; the flank tolerances of the accuracy grade apply there.",
        "Pitch circle and centre lines: narrow long-dash dot lines.",
    ]
    if gear.internal:
        notes.append("The flank is conjugate to the DCA flexspline's tooth; its form is "
                     "the spline stated in the table, within the stated tolerance of the "
                     "conjugate points.")
    else:
        notes.append("Profile: convex arc A-B (centre Oa), tangent line B-C, concave arc "
                     "C-D (centre Of); D and A on the root and tip circles.")
    ax.text(0.0, h - 1.0, "NOTES", fontsize=9, fontweight="bold", va="top")
    y = h - 7.5
    for i, s in enumerate(notes, 1):
        lines = _wrap(s, w - 6.0, _FONT)
        ax.text(0.0, y, f"{i}.", fontsize=_FONT, va="top")
        for line in lines:
            ax.text(5.0, y, line, fontsize=_FONT, va="top")
            y -= 3.6
        y -= 1.6
    return ax


def _title_block(fig, gear: ShopGear, title: dict[str, str], scales: str):
    box = TITLE_BOX_MM
    ax = _paper_axes(fig, box)
    w, h = box[2] - box[0], box[3] - box[1]
    c = 112.0
    frame = dict(color=_INK, lw=_WIDE)
    ax.plot([0, w, w, 0, 0], [0, 0, h, h, 0], **frame)
    ax.plot([c, c], [0, h], **frame)
    for y in (14.0, 28.0):
        ax.plot([0, c], [y, y], color=_INK, lw=_NARROW)
    for y in (14.0, 28.0):
        ax.plot([c, w], [y, y], color=_INK, lw=_NARROW)
    ax.plot([c + 34.0, c + 34.0], [14.0, 28.0], color=_INK, lw=_NARROW)

    def cell(x, y, cw, label, value, size=_FONT + 1.5, weight="normal"):
        ax.text(x + 1.2, y + 11.6, label, fontsize=5.5, va="center", color="0.25")
        ax.text(x + 1.5, y + 5.0, value, va="center", weight=weight,
                fontsize=_fit_size(value, cw - 3.0, size, weight))

    part = title.get("part", gear.label)
    kind = "internal gear" if gear.internal else "external gear"
    desc = (f"{kind}, z = {gear.teeth}, m = {gear.module_mm:g} mm; transverse section")
    extra = [f"{k}: {v}" for k, v in title.items() if k not in ("part", "design",
                                                                  "software")]
    if extra:
        desc += "; " + "; ".join(extra)
    ax.text(1.2, 28.0 + 11.6, "Title", fontsize=5.5, va="center", color="0.25")
    ax.text(1.5, 28.0 + 5.5, part.upper(), va="center", fontweight="bold",
            fontsize=_fit_size(part.upper(), c - 3.0, 14.0, "bold"))
    cell(0.0, 14.0, c, "Description", desc)
    cell(0.0, 0.0, c, "Design file", title.get("design") or "-")
    cell(c, 28.0, w - c, "Scale", scales)
    cell(c, 14.0, 34.0, "Dimensions", "mm")
    cell(c + 34.0, 14.0, w - c - 34.0, "Sheet", "A3, 1 of 1")
    cell(c, 0.0, w - c, "Software", title.get("software") or "hd_cad")


# --------------------------------------------------------------------------------------------
# The sheet
# --------------------------------------------------------------------------------------------

def gear_drawing(gear: ShopGear, rows: tuple[tuple[str, str], ...], *,
                 title: dict[str, str], pins: "PinDimension | None" = None) -> "Figure":
    """The shop drawing of ``gear`` on an A3 landscape sheet: the whole part at a true scale
    with its bore or outside, holes and pitch circle; detail Z, tooth (space) 0 enlarged
    with both flanks, the local tip, pitch and root circles, the key points, the arc radii
    and the working band; the tooth-data table ``rows`` (from :func:`tooth_data_rows`); the
    key-point coordinates; notes; a title block from ``title`` ("part", "design",
    "software"; other keys go into the description). ``pins``: draws the measuring pin in
    the detail."""
    from matplotlib import rc_context
    from matplotlib.figure import Figure

    with rc_context({"lines.scale_dashes": False, "font.family": "DejaVu Sans",
                     "mathtext.fontset": "dejavusans", "path.simplify": False}):
        fig = Figure(figsize=(SHEET_MM[0] / 25.4, SHEET_MM[1] / 25.4), dpi=100)
        frame = _paper_axes(fig, (0.0, 0.0) + SHEET_MM)
        fl, fb, fr, ft = FRAME_MM
        frame.plot([fl, fr, fr, fl, fl], [fb, fb, ft, ft, fb], color=_INK, lw=0.7 * _PT_PER_MM)
        # centring marks (ISO 5457) at the middle of each side
        mx, my = 0.5 * SHEET_MM[0], 0.5 * SHEET_MM[1]
        for xy in (([mx, mx], [0, fb]), ([mx, mx], [ft, SHEET_MM[1]]),
                   ([0, fl], [my, my]), ([fr, SHEET_MM[0]], [my, my])):
            frame.plot(*xy, color=_INK, lw=0.7 * _PT_PER_MM)
        letter = "Z"
        d_ax, d_scale = _detail_view(fig, gear, pins, letter)
        (x0, x1), (y0, y1) = d_ax.get_xlim(), d_ax.get_ylim()
        centre = (0.5 * (x0 + x1), 0.5 * (y0 + y1))
        radius = 0.5 * math.hypot(x1 - x0, y1 - y0) * 0.6
        _, m_scale = _main_view(fig, gear, centre, radius, letter)
        _table(fig, rows, TABLE_BOX_MM)
        _keys_table(fig, gear, KEYS_BOX_MM)
        _notes(fig, gear, letter, d_scale, NOTES_BOX_MM)
        _title_block(fig, gear, title,
                     f"{_scale_label(m_scale)}, detail {letter} {_scale_label(d_scale)}")
    fig.hd_cad_scales = {"main": m_scale, "detail": d_scale}     # for callers and tests
    return fig


def save_drawing(fig: "Figure", svg_path, pdf_path) -> None:
    """Write ``fig`` as SVG (text kept as text) and PDF (TrueType Type 42 fonts, extractable
    text), without dates, so the same drawing gives the same bytes."""
    from matplotlib import rc_context

    with rc_context({"svg.fonttype": "none", "pdf.fonttype": 42, "svg.hashsalt": "hd_cad",
                     "path.simplify": False}):
        fig.savefig(svg_path, format="svg", metadata={"Date": None})
        fig.savefig(pdf_path, format="pdf", metadata={"CreationDate": None, "ModDate": None})

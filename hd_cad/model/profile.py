"""The double-circular-arc flexspline tooth in its own frame X1O1Y1 (docs/model.md sections 1-2).

Origin on the neutral line, Y1 outward along the tooth centre line. The right flank runs from
the tip point A (arc length s = 0) over the convex arc AB, the common tangent BC and the
concave arc CD to the root point D. Every function here broadcasts: pass floats for one
design, or arrays of shape (P, 1) for a population and sample arrays of shape (n,).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from hd_cad.design import GearData, ToothVariables
from hd_cad.errors import NotAToothError

#: Half the narrowest root land (mm, along the root circle) between two teeth on the ring:
#: below it the land between the two concave arcs is no edge a solid can be built with.
MIN_HALF_ROOT_LAND_MM = 1e-3

#: Segment codes used in arrays and CSV files.
SEGMENTS: tuple[str, ...] = ("AB", "BC", "CD")


@dataclass(frozen=True)
class ToothGeometry:
    """Derived quantities of the DCA tooth (floats, or arrays for a population).

    Lengths in mm, angles in radians. ``x_Oa, y_Oa`` and ``x_Of, y_Of`` are the arc centres;
    ``l1 < l2 < l3`` the arc lengths at B, C and D measured from A.
    """

    rho_a: np.ndarray
    rho_f: np.ndarray
    gamma: np.ndarray
    h_l1: np.ndarray
    h_l2: np.ndarray
    x_p: np.ndarray
    X_a: np.ndarray
    X_f: np.ndarray
    l_a: np.ndarray
    l_f: np.ndarray
    sin_alpha_a: np.ndarray
    sin_alpha_f: np.ndarray
    alpha_a: np.ndarray
    alpha_f: np.ndarray
    x_Oa: np.ndarray
    y_Oa: np.ndarray
    x_Of: np.ndarray
    y_Of: np.ndarray
    l1: np.ndarray
    l2: np.ndarray
    l3: np.ndarray
    x_A: np.ndarray
    x_D: np.ndarray
    y_tip: float
    y_pitch: float
    y_root: float
    y_bore: float
    half_pitch: float
    r_m: float
    half_pitch_rad: float

    def as_dict(self) -> dict[str, float]:
        """Scalar fields as floats (for reports); angles stay in radians."""
        return {f.name: float(np.asarray(getattr(self, f.name))) for f in fields(self)}


def half_thickness_mm(module_mm: float, K, K_definition: str = "slot/tooth"):
    """Half tooth thickness on the pitch line x_p from the thickness ratio K.

    ``"slot/tooth"``: K = slot / tooth, 2 x_p = pi m / (1 + K).
    ``"tooth/slot"``: K = tooth / slot, 2 x_p = pi m K / (1 + K).
    """
    pitch = math.pi * module_mm
    if K_definition == "slot/tooth":
        return pitch / (1.0 + K) / 2.0
    if K_definition == "tooth/slot":
        return pitch * K / (1.0 + K) / 2.0
    raise ValueError(f"K_definition must be 'slot/tooth' or 'tooth/slot', got {K_definition!r}")


def derive(gear: GearData, rho_a, rho_f, gamma_rad, h_l1, h_l2, K,
           K_definition: str = "slot/tooth", radial_shift_mm: float = 0.0) -> ToothGeometry:
    """All derived tooth quantities (docs/model.md section 2), broadcasting over the inputs.

    ``radial_shift_mm`` moves the whole tooth (not the bore) along y1.
    No validity check here: arcsine arguments are clipped to [-1, 1]. Use
    :func:`violations` (population) or :func:`tooth_geometry` (one design, raises).
    """
    m, h_a, h_f, t = gear.module_mm, gear.addendum_mm, gear.dedendum_mm, gear.wall_thickness_mm
    y0 = t / 2.0 + radial_shift_mm if radial_shift_mm else t / 2.0     # the root land's y1
    sg, cg = np.sin(gamma_rad), np.cos(gamma_rad)
    tg = sg / cg
    x_p = half_thickness_mm(m, K, K_definition)
    X_a = rho_a * sg - h_l1
    X_f = rho_f * sg - h_l2
    l_a = rho_a * cg + h_l1 * tg - x_p
    l_f = rho_f * cg + h_l2 * tg + x_p - math.pi * m / 2.0
    sin_alpha_a = (h_a + X_a) / rho_a
    sin_alpha_f = (h_f + X_f) / rho_f
    # Clipped so that an out-of-range argument gives a finite angle; violations() reports it.
    alpha_a = np.arcsin(np.clip(sin_alpha_a, -1.0, 1.0))
    alpha_f = np.arcsin(np.clip(sin_alpha_f, -1.0, 1.0))
    x_Oa = -l_a
    y_Oa = y0 + h_f - X_a
    x_Of = math.pi * m / 2.0 + l_f
    y_Of = h_f + y0 + X_f
    l1 = rho_a * (alpha_a - gamma_rad)
    l2 = l1 + (h_l1 + h_l2) / cg
    l3 = l2 + rho_f * (alpha_f - gamma_rad)
    x_A = rho_a * np.cos(alpha_a) + x_Oa
    x_D = x_Of - rho_f * np.cos(alpha_f)
    return ToothGeometry(
        rho_a=rho_a, rho_f=rho_f, gamma=gamma_rad, h_l1=h_l1, h_l2=h_l2, x_p=x_p,
        X_a=X_a, X_f=X_f, l_a=l_a, l_f=l_f, sin_alpha_a=sin_alpha_a, sin_alpha_f=sin_alpha_f,
        alpha_a=alpha_a, alpha_f=alpha_f, x_Oa=x_Oa, y_Oa=y_Oa, x_Of=x_Of, y_Of=y_Of,
        l1=l1, l2=l2, l3=l3, x_A=x_A, x_D=x_D,
        y_tip=y0 + h_f + h_a, y_pitch=y0 + h_f, y_root=y0, y_bore=-t / 2.0,
        half_pitch=math.pi * m / 2.0,
        r_m=gear.neutral_radius_mm, half_pitch_rad=math.pi / gear.z_flexspline,
    )


def violations(g: ToothGeometry) -> dict[str, np.ndarray]:
    """Each validity condition's margin; a condition is violated where its margin is <= 0.

    Keys name the condition. Margins are dimensionless for the arcsines and mm otherwise.
    """
    return {
        "convex radius rho_a > 0": np.asarray(g.rho_a, dtype=float),
        "concave radius rho_f > 0": np.asarray(g.rho_f, dtype=float),
        "convex arcsine argument (h_a + X_a)/rho_a in [-1, 1]": 1.0 - np.abs(g.sin_alpha_a),
        "concave arcsine argument (h_f + X_f)/rho_f in [-1, 1]": 1.0 - np.abs(g.sin_alpha_f),
        "convex arc length l1 > 0": np.asarray(g.l1),
        "tangent length h_l / cos(gamma) > 0": np.asarray(g.l2 - g.l1),
        "concave arc length l3 - l2 > 0": np.asarray(g.l3 - g.l2),
        "top land half-width x_A > 0": np.asarray(g.x_A),
        "root point D before the slot centre pi m / 2": np.asarray(g.half_pitch - g.x_D),
        # On the ring the teeth sit on the neutral circle, so the root land between two teeth
        # is shorter than in the flat tooth frame: D must stay within pi / z1 of the axis,
        # by at least half the smallest root land a solid can have.
        f"root point D before the slot centre on the ring (root land at least "
        f"{2e3 * MIN_HALF_ROOT_LAND_MM:g} um)":
            np.asarray((g.half_pitch_rad - np.arctan2(g.x_D, g.r_m + g.y_root))
                       * (g.r_m + g.y_root) - MIN_HALF_ROOT_LAND_MM),
    }


def feasible_mask(g: ToothGeometry) -> np.ndarray:
    """True where every validity margin is positive (and finite)."""
    ok = None
    for margin in violations(g).values():
        good = np.isfinite(margin) & (margin > 0)
        ok = good if ok is None else ok & good
    return ok


def tooth_geometry(gear: GearData, tooth: ToothVariables) -> ToothGeometry:
    """Derived geometry of one design; raises :class:`NotAToothError` naming the condition."""
    g = derive(gear, tooth.rho_a_mm, tooth.rho_f_mm, tooth.gamma_rad, tooth.h_l1_mm,
               tooth.h_l2_mm, tooth.K, tooth.K_definition, tooth.radial_shift_mm)
    for condition, margin in violations(g).items():
        if not (np.isfinite(margin) and margin > 0):
            values = (f"rho_a_mm={tooth.rho_a_mm}, rho_f_mm={tooth.rho_f_mm}, "
                      f"gamma_deg={tooth.gamma_deg}, h_l1_mm={tooth.h_l1_mm}, "
                      f"h_l2_mm={tooth.h_l2_mm}, K={tooth.K}")
            raise NotAToothError(
                f"tooth: not a tooth: condition '{condition}' fails (margin {float(margin):.6g}) "
                f"for {values}")
    return g


@dataclass(frozen=True)
class FlankSamples:
    """Points on the right flank: arrays of shape (..., n).

    ``x, y`` position (mm); ``tx, ty`` unit tangent dp/ds; ``dtheta_ds`` the tangent's
    turning rate (1/mm, so dt/ds = (cos theta, sin theta) * dtheta_ds with t = (sin, -cos)).
    """

    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    tx: np.ndarray
    ty: np.ndarray
    dtheta_ds: np.ndarray


def sample_segment(g: ToothGeometry, segment: str, u: np.ndarray) -> FlankSamples:
    """Sample one segment at normalised arc length ``u`` in [0, 1] (shape (n,)).

    With population geometry of shape (P, 1) the result has shape (P, n).
    """
    u = np.asarray(u, dtype=float)
    if segment == "AB":
        s = u * g.l1
        theta = g.alpha_a - s / g.rho_a
        x = g.rho_a * np.cos(theta) + g.x_Oa
        y = g.rho_a * np.sin(theta) + g.y_Oa
        rate = -1.0 / g.rho_a + 0.0 * s
    elif segment == "BC":
        sigma = u * (g.l2 - g.l1)
        s = g.l1 + sigma
        theta = g.gamma + 0.0 * s
        x = g.rho_a * np.cos(g.gamma) + g.x_Oa + sigma * np.sin(g.gamma)
        y = g.rho_a * np.sin(g.gamma) + g.y_Oa - sigma * np.cos(g.gamma)
        rate = 0.0 * s
    elif segment == "CD":
        sigma = u * (g.l3 - g.l2)
        s = g.l2 + sigma
        theta = g.gamma + sigma / g.rho_f
        x = g.x_Of - g.rho_f * np.cos(theta)
        y = g.y_Of - g.rho_f * np.sin(theta)
        rate = 1.0 / g.rho_f + 0.0 * s
    else:
        raise ValueError(f"segment must be one of {SEGMENTS}, got {segment!r}")
    return FlankSamples(s=s, x=x, y=y, tx=np.sin(theta), ty=-np.cos(theta), dtheta_ds=rate)


def flank_x_at_y(g: ToothGeometry, y: np.ndarray) -> np.ndarray:
    """Half-width x of the tooth at height ``y`` (mm) for t/2 <= y <= tip; exact per segment.

    Outside that band the value is extended from the nearest end (callers mask it).
    """
    y = np.asarray(y, dtype=float)
    y_B = g.y_pitch + g.h_l1
    y_C = g.y_pitch - g.h_l2
    yc = np.clip(y, g.y_root, g.y_tip)
    x_ab = g.x_Oa + np.sqrt(np.maximum(g.rho_a**2 - (yc - g.y_Oa) ** 2, 0.0))
    x_bc = g.x_p + (g.y_pitch - yc) * np.tan(g.gamma)
    x_cd = g.x_Of - np.sqrt(np.maximum(g.rho_f**2 - (g.y_Of - yc) ** 2, 0.0))
    return np.where(yc >= y_B, x_ab, np.where(yc >= y_C, x_bc, x_cd))


def outline(g: ToothGeometry, n_per_segment: int = 100) -> np.ndarray:
    """Closed outline of one tooth pitch in frame 1, shape (N, 2), counter-clockwise.

    Root land from the left slot centre, left flank, top land, right flank, right root land,
    then down to the bore (y = -t/2) and back: the region a tooth and its rim occupy.
    """
    u = np.linspace(0.0, 1.0, n_per_segment)
    xs, ys = [], []
    for seg in SEGMENTS:
        f = sample_segment(g, seg, u)
        xs.append(f.x if seg == "AB" else f.x[1:])
        ys.append(f.y if seg == "AB" else f.y[1:])
    xr = np.concatenate(xs)
    yr = np.concatenate(ys)
    right = np.column_stack([xr, yr])                     # A ... D (tip to root)
    left = right[::-1] * np.array([-1.0, 1.0])            # D' ... A'
    hp = float(g.half_pitch)
    pts = np.vstack([
        [[-hp, g.y_bore], [hp, g.y_bore], [hp, g.y_root]],
        right[::-1],                                       # D ... A on the right (upwards)
        left[::-1],                                        # A' ... D' on the left (downwards)
        [[-hp, g.y_root]],
    ])
    return pts


def tooth_depth_mm(g: ToothGeometry, x1: np.ndarray, y1: np.ndarray) -> np.ndarray:
    """Signed depth (mm) of frame-1 points inside one tooth pitch with its rim.

    Positive inside, negative outside. Near a flank it is the normal distance to first order
    (horizontal gap times the flank's |t_y|); elsewhere the distance to the tip, root line,
    bore or pitch edge. The region is the one :func:`outline` bounds.
    """
    ax = np.abs(x1)
    yc = np.clip(y1, g.y_root, g.y_tip)
    y_B = g.y_pitch + g.h_l1
    y_C = g.y_pitch - g.h_l2
    sin_ab = np.clip((yc - g.y_Oa) / g.rho_a, -1.0, 1.0)
    sin_cd = np.clip((g.y_Of - yc) / g.rho_f, -1.0, 1.0)
    cos_t = np.where(yc >= y_B, np.sqrt(1.0 - sin_ab**2),
                     np.where(yc >= y_C, np.cos(g.gamma), np.sqrt(1.0 - sin_cd**2)))
    flank = (flank_x_at_y(g, yc) - ax) * cos_t
    d_tooth = np.minimum(flank, g.y_tip - y1)
    d_rim = np.minimum(g.y_root - y1, y1 - g.y_bore)
    return np.minimum(np.minimum(np.maximum(d_tooth, d_rim), g.half_pitch - ax), y1 - g.y_bore)

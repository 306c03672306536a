"""The wave generator cam (plug) outline (pure numpy, no CAD kernel).

The flexspline's bore follows the deformed neutral line offset inward by t/2; the flexible
bearing's radial thickness h_b sits between the bore and the cam. So the cam outline is the
deformed neutral line offset inward along its true normal by t/2 + h_b:

    P(phi) = rho(phi) (cos theta, sin theta),  theta = phi + nu / r_m,
    cam(phi) = P(phi) - (t/2 + h_b) n(phi),    n the curve's true outward unit normal,

with the major axis along +Y (where tooth 0 and tooth space 0 sit at phi = 0). The outline
is four clamped cubic B-spline quarters, each interpolating the exact points with the exact
end tangents, so the quarters join with G1 continuity by symmetry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import make_interp_spline

from hd_cad.design import Design
from hd_cad.errors import DesignError
from hd_cad.sections.primitives import BSpline, Loop, Section
from hd_cad.model.metrics import polyline_distance
from hd_cad.model.wave import make_wave_generator


@dataclass(frozen=True)
class CamOutline:
    """The cam section, its offset from the neutral line (mm) and the worst deviation (mm)
    of the B-spline quarters from the exact offset curve, checked on a 4x denser grid."""

    section: Section
    offset_mm: float
    worst_deviation_mm: float
    major_radius_mm: float
    minor_radius_mm: float


def cam_points(design: Design, phi_rad: np.ndarray, offset_mm: float):
    """Exact cam outline points and unit tangents at undeformed angles ``phi_rad``.

    Returns (points (n, 2), tangents (n, 2)) in the part frame (major axis along +Y).
    """
    wave = make_wave_generator(design.gear, design.wave_generator)
    w = wave.state(phi_rad)
    theta = w.phi + w.nu / wave.r_m
    # polar angle measured from +Y, increasing clockwise as in frame 2 (x = rho sin theta);
    # the tangent of an offset curve is the tangent of the base curve.
    dtheta = 1.0 + w.nu_d / wave.r_m
    tx = w.rho_d * np.sin(theta) + w.rho * np.cos(theta) * dtheta
    ty = w.rho_d * np.cos(theta) - w.rho * np.sin(theta) * dtheta
    norm = np.hypot(tx, ty)
    tx, ty = tx / norm, ty / norm
    # The curve runs clockwise, so the outward normal is the tangent turned by -90 degrees.
    # (The cosine cam's mu = -atan(rho'/rho) is the model's tooth-axis convention and not
    # quite this normal: here the physical offset needs the true one.)
    nx, ny = -ty, tx
    px = w.rho * np.sin(theta) - offset_mm * nx
    py = w.rho * np.cos(theta) - offset_mm * ny
    return np.column_stack([px, py]), np.column_stack([tx, ty])


def _quarter(design: Design, a: float, b: float, offset: float, n: int):
    phi = np.linspace(a, b, n)
    pts, tan = cam_points(design, phi, offset)
    s = np.r_[0.0, np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]
    span = s[-1]
    spline = make_interp_spline(s / span, pts, k=3,
                                bc_type=([(1, tan[0] * span)], [(1, tan[-1] * span)]))
    return BSpline(tuple(map(tuple, spline.c)), tuple(spline.t), 3), spline


def check_cam_fits(design: Design, bearing_radial_thickness_mm: float | None = None) -> float:
    """Raise :class:`DesignError` unless the bearing leaves a cam; returns the cam's offset
    inward from the neutral line (mm). Default thickness: the design's."""
    t = (design.wave_generator.bearing_radial_thickness_mm
         if bearing_radial_thickness_mm is None else bearing_radial_thickness_mm)
    offset = design.gear.wall_thickness_mm / 2.0 + t
    min_radius = design.gear.neutral_radius_mm - (design.wave_generator.deformation_coefficient
                                                  * design.gear.module_mm) - offset
    if not t > 0 or not min_radius > 0:
        raise DesignError(
            f"wave_generator.bearing_radial_thickness_mm = {t}: must be > 0 and leave a cam "
            f"(minor radius {min_radius:.4g} mm)")
    return offset


def cam_outline(design: Design, bearing_radial_thickness_mm: float,
                n_per_quarter: int = 91) -> CamOutline:
    """The cam section for the design's wave generator and a flexible bearing of radial
    thickness ``bearing_radial_thickness_mm``."""
    offset = check_cam_fits(design, bearing_radial_thickness_mm)
    items = []
    worst = 0.0
    for q in range(4):
        a, b = q * math.pi / 2.0, (q + 1) * math.pi / 2.0
        prim, spline = _quarter(design, a, b, offset, n_per_quarter)
        items.append(prim)
        # deviation: exact points on a denser grid against the spline's nearest parameter
        fine = np.linspace(a, b, 4 * n_per_quarter)
        exact, _ = cam_points(design, fine, offset)
        curve = spline(np.linspace(0.0, 1.0, 40 * n_per_quarter))   # chord sag ~1e-6 mm
        d = polyline_distance(exact[:, 0], exact[:, 1], curve[:, 0], curve[:, 1])
        worst = max(worst, float(d.max()))
    loop = Loop(tuple(items))
    # The curve runs clockwise in the x-y plane (theta from +Y towards +X): reverse it so
    # the outer loop is counter-clockwise.
    loop = loop.reversed()
    major = float(np.hypot(*cam_points(design, np.array([0.0]), offset)[0][0]))
    minor = float(np.hypot(*cam_points(design, np.array([math.pi / 2]), offset)[0][0]))
    return CamOutline(Section(loop), offset, worst, major, minor)


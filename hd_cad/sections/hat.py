"""The hat flexspline's body without the teeth: dimensions, axial profile, exact volume
(pure numpy, no CAD kernel).

The hat (axis +Z) is the toothed ring of :mod:`hd_cad.sections.flexspline`, from z = 0 to
z = b (the face width) at the OPEN end, on a short thin cylindrical wall that ends at its
far end in an OUTWARD flange: a flat annular disc from the bore out to the flange
diameter, well past the toothed ring, with axial bolt holes on a bolt circle between the
wall and the flange's outside (where the cup has a diaphragm and a hub inside the bore).
With r_b = r_m - t/2 the bore radius, w the hat wall, L the hat length (from the ring's
far face z = b to the flange's inner face), s the flange thickness and R_F the flange's
outer radius::

    z = b            open end (the ring's far face)
    z = 0            the ring's near face: the wall ends here, under the ring
    z_f = b - L      the flange's inner face (the plane where the wall is held)
    z_o = z_f - s    the flange's outer face

The body is the solid of revolution of one polygon in the (r, z) half-plane
(:func:`hat_profile`, counter-clockwise)::

    (r_b, z_o) -> (R_F, z_o) -> (R_F, z_f) -> (r_b + w, z_f) -> (r_b + w, 0) -> (r_b, 0)

that is the wall r_b..r_b + w from z_f up to z = 0 and the flange r_b..R_F from z_o to
z_f (the bore r_b runs through both), minus ``flange_bolt_holes`` axial holes through the
flange on the bolt circle (hole k centred at the polar angle pi/2 + 2 pi k / n, tooth 0's
direction). As for the cup, the wall's outer radius r_b + w lies below the ring's root
circle, so the ring overhangs the wall and the two touch only on the annulus r_b..r_b + w
of the plane z = 0: the part's volume is exactly
``ring_section(...).area() * b + hat_volume_mm3(design)``. The flange lies wholly below
z = 0 (L > b), axially clear of the rigid gear (z = 0..b) and of the ring. Lengths in mm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hd_cad.design import Design
from hd_cad.model.profile import tooth_geometry
from hd_cad.sections.cup import (MIN_LIGAMENT_MM, _fail, bolt_circle_points,
                                 check_bolt_circle, check_wall_under_root, min_radius_mm,
                                 require_positive, revolved_volume_mm3)
from hd_cad.sections.flexspline import bore_radius_mm, outer_loop
from hd_cad.sections.primitives import Arc, Line, Loop


@dataclass(frozen=True)
class HatDimensions:
    """The resolved hat, as radii and axial positions (mm); see the module docstring."""

    r_bore: float           # r_b: bore of the ring, the wall and the flange
    r_wall: float           # r_b + w: outside of the wall
    r_root: float           # smallest radius of the ring's toothed outline
    r_tip: float            # largest radius of the ring's toothed outline
    r_flange: float         # R_F = flange_diameter / 2
    r_bolt_circle: float    # flange_bolt_circle_diameter / 2
    r_bolt_hole: float      # flange_bolt_hole_diameter / 2
    bolt_holes: int
    z_open: float           # b: the ring's far face, the open end
    z_flange: float         # z_f = b - L: the flange's inner face, where the wall is held
    z_outer: float          # z_o = z_f - s: the flange's outer face

    def bolt_hole_centres(self) -> np.ndarray:
        """Centres (x, y) of the flange's bolt holes, shape (n, 2); hole 0 on +Y."""
        return bolt_circle_points(self.r_bolt_circle, self.bolt_holes)


def max_radius_mm(loop: Loop) -> float:
    """The largest distance from the axis (the origin) to a loop of lines and arcs (exact)."""
    best = 0.0
    for p in loop.items:
        if isinstance(p, Line):         # a segment is farthest at one of its ends
            best = max(best, math.hypot(*p.start), math.hypot(*p.end))
        elif isinstance(p, Arc):
            best = max(best, math.hypot(*p.start), math.hypot(*p.end))
            cx, cy = p.center
            theta = math.atan2(cy, cx)            # the circle's point farthest from the origin
            lo = min(p.theta0, p.theta0 + p.sweep)
            if (theta - lo) % (2.0 * math.pi) <= abs(p.sweep):
                best = max(best, math.hypot(cx, cy) + p.radius)
        else:
            best = max(best, float(np.hypot(*p.sample(257).T).max()))
    return best


def hat_dimensions(design: Design) -> HatDimensions:
    """The hat of ``design.flexspline`` (0 values replaced by their proportional defaults,
    :meth:`~hd_cad.design.FlexsplineSpec.resolved`), checked.

    Raises:
        NotAToothError: the tooth variables do not describe a tooth.
        DesignError: a proportion leaves no hat; the message names the ``flexspline.<key>``
            and its value.
    """
    gear = design.gear
    spec = design.flexspline.resolved(gear)
    require_positive(spec, ("hat_length_mm", "hat_wall_thickness_mm", "flange_diameter_mm",
                            "flange_thickness_mm", "flange_bolt_circle_diameter_mm",
                            "flange_bolt_hole_diameter_mm"), "flange_bolt_holes")
    lig = MIN_LIGAMENT_MM
    b = gear.face_width_mm
    r_b = bore_radius_mm(gear)
    loop = outer_loop(gear, tooth_geometry(gear, design.tooth))
    r_root, r_tip = min_radius_mm(loop), max_radius_mm(loop)
    w = spec.hat_wall_thickness_mm
    length = spec.hat_length_mm
    if not length >= b + lig:
        raise _fail("hat_length_mm", length,
                    f"must exceed the face width gear.face_width_mm = {b:g} mm by at least "
                    f"{lig:g} mm (the flange must stay axially clear of the ring and of the "
                    f"rigid gear, which span z = 0 to {b:g} mm)")
    check_wall_under_root(design, "hat_wall_thickness_mm", w, r_root, r_b, "hat")
    r_f = 0.5 * spec.flange_diameter_mm
    if not r_f >= r_tip + lig:
        raise _fail("flange_diameter_mm", spec.flange_diameter_mm,
                    f"must exceed the ring's tip diameter {2 * r_tip:.6g} mm by at least "
                    f"{2 * lig:g} mm (the flange reaches outward past the toothed ring)")
    r_w, n = r_b + w, spec.flange_bolt_holes
    check_bolt_circle(spec, "flange_bolt_circle_diameter_mm", "flange_bolt_hole_diameter_mm",
                      n, r_w, r_f, f"the hat wall's outside diameter {2 * r_w:.6g} mm and "
                      f"flexspline.flange_diameter_mm = {2 * r_f:g}",
                      "the hat wall, the flange's outside")
    r_bc, r_bh = (0.5 * spec.flange_bolt_circle_diameter_mm,
                  0.5 * spec.flange_bolt_hole_diameter_mm)
    z_f = b - length
    return HatDimensions(r_bore=r_b, r_wall=r_w, r_root=r_root, r_tip=r_tip, r_flange=r_f,
                         r_bolt_circle=r_bc, r_bolt_hole=r_bh, bolt_holes=n, z_open=b,
                         z_flange=z_f, z_outer=z_f - spec.flange_thickness_mm)


def hat_profile(design: Design) -> np.ndarray:
    """The hat body's axial profile: the polygon (r, z) whose revolution about the Z axis is
    the wall and the flange (without the bolt holes), shape (6, 2), counter-clockwise in
    the (r, z) plane, r > 0 everywhere.

    Raises:
        DesignError: see :func:`hat_dimensions`.
    """
    c = hat_dimensions(design)
    return np.array([
        (c.r_bore, c.z_outer), (c.r_flange, c.z_outer),       # flange outer face
        (c.r_flange, c.z_flange), (c.r_wall, c.z_flange),     # flange rim, inner face
        (c.r_wall, 0.0), (c.r_bore, 0.0),                     # wall outside, top annulus
    ])


def hat_volume_mm3(design: Design) -> float:
    """The exact volume (mm^3) of the hat body: wall + flange (the revolved
    :func:`hat_profile`) - the bolt holes (cylinders through the flange thickness).

    Raises:
        DesignError: see :func:`hat_dimensions`.
    """
    c = hat_dimensions(design)
    holes = c.bolt_holes * math.pi * c.r_bolt_hole**2 * (c.z_flange - c.z_outer)
    return revolved_volume_mm3(hat_profile(design)) - holes


__all__ = ["HatDimensions", "hat_dimensions", "hat_profile", "hat_volume_mm3",
           "max_radius_mm"]

"""The cup flexspline's body without the teeth: dimensions, axial profile, exact volume
(pure numpy, no CAD kernel).

The cup (axis +Z) is the toothed ring of :mod:`hd_cad.sections.flexspline`, from z = 0 to
z = b (the face width) at the OPEN end, on a thin cylindrical wall closed at its far end by
a diaphragm with a hub. With r_b = r_m - t/2 the bore radius, w the cup wall, L the cup
length (from the ring's far face z = b to the diaphragm's inner face), s the diaphragm and
h the hub thickness::

    z = b            open end (the ring's far face)
    z = 0            the ring's near face: the tube ends here, under the ring
    z_d = b - L      the diaphragm's inner face
    z_o = z_d - s    the outer (bottom) face, one plane for the diaphragm and the hub
    z_h = z_o + h    the hub's inner face (the hub stands inside the cup)

The body is the solid of revolution of one polygon in the (r, z) half-plane
(:func:`cup_profile`, counter-clockwise)::

    (r_hb, z_o) -> (r_b + w, z_o) -> (r_b + w, 0) -> (r_b, 0) -> (r_b, z_d)
      -> (r_h, z_d) -> (r_h, z_h) -> (r_hb, z_h)

that is the tube r_b..r_b + w from z_o up to z = 0, the diaphragm r_h..r_b + w from z_o to
z_d, and the hub r_hb..r_h from z_o to z_h, minus ``bolt_holes`` axial holes through the hub
on the bolt circle (hole k centred at the polar angle pi/2 + 2 pi k / n, tooth 0's
direction). The tube's outer radius r_b + w lies below the ring's smallest outline radius
(the root circle), so the ring overhangs the tube and the two touch only on the annulus
r_b..r_b + w of the plane z = 0. The part's volume is therefore exactly
``ring_section(...).area() * b + cup_volume_mm3(design)``. Lengths in mm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hd_cad.design import Design
from hd_cad.errors import DesignError
from hd_cad.sections.flexspline import bore_radius_mm, outer_loop
from hd_cad.sections.primitives import Arc, Line, Loop
from hd_cad.model.profile import tooth_geometry

#: Smallest wall of material (mm) the checks leave between two surfaces of the cup that
#: would otherwise touch (tube and root circle, hub and bore, a hole and its neighbours).
MIN_LIGAMENT_MM = 0.01


@dataclass(frozen=True)
class CupDimensions:
    """The resolved cup, as radii and axial positions (mm); see the module docstring."""

    r_bore: float           # r_b: bore of the ring and of the tube
    r_wall: float           # r_b + w: outside of the tube and of the diaphragm
    r_root: float           # smallest radius of the ring's toothed outline
    r_hub: float            # hub_diameter / 2
    r_hub_bore: float       # hub_bore_diameter / 2
    r_bolt_circle: float    # bolt_circle_diameter / 2
    r_bolt_hole: float      # bolt_hole_diameter / 2
    bolt_holes: int
    z_open: float           # b: the ring's far face, the open end
    z_diaphragm: float      # z_d = b - L: the diaphragm's inner face
    z_outer: float          # z_o = z_d - s: the outer bottom face
    z_hub: float            # z_h = z_o + h: the hub's inner face

    def bolt_hole_centres(self) -> np.ndarray:
        """Centres (x, y) of the bolt holes, shape (n, 2); hole 0 on +Y."""
        return bolt_circle_points(self.r_bolt_circle, self.bolt_holes)


def bolt_circle_points(radius_mm: float, n: int) -> np.ndarray:
    """``n`` points evenly on a circle about the axis, shape (n, 2); point 0 on +Y (tooth
    0's direction)."""
    a = 0.5 * math.pi + 2.0 * math.pi * np.arange(n) / max(n, 1)
    return radius_mm * np.column_stack([np.cos(a), np.sin(a)])


def min_radius_mm(loop: Loop) -> float:
    """The smallest distance from the axis (the origin) to a loop of lines and arcs (exact)."""
    best = math.inf
    for p in loop.items:
        if isinstance(p, Line):
            a, b = np.asarray(p.start), np.asarray(p.end)
            d = b - a
            u = float(np.clip(-a @ d / (d @ d), 0.0, 1.0))
            best = min(best, float(np.hypot(*(a + u * d))))
        elif isinstance(p, Arc):
            best = min(best, math.hypot(*p.start), math.hypot(*p.end))
            cx, cy = p.center
            theta = math.atan2(-cy, -cx)           # the arc's point nearest the origin
            lo = min(p.theta0, p.theta0 + p.sweep)
            if (theta - lo) % (2.0 * math.pi) <= abs(p.sweep):
                best = min(best, abs(math.hypot(cx, cy) - p.radius))
        else:
            best = min(best, float(np.hypot(*p.sample(257).T).min()))
    return best


def _fail(key: str, value: float, rule: str) -> DesignError:
    return DesignError(f"flexspline.{key} = {value:g}: {rule}")


def require_positive(spec, keys: tuple[str, ...], count_key: str) -> None:
    """Raise DesignError naming ``flexspline.<key>`` unless every length in ``keys`` is
    > 0 (after the defaults) and the hole count ``count_key`` >= 0."""
    for key in keys:
        v = getattr(spec, key)
        if not (math.isfinite(v) and v > 0.0):
            raise _fail(key, v, "must be > 0 (0 means the default)")
    if getattr(spec, count_key) < 0:
        raise _fail(count_key, getattr(spec, count_key), "must be >= 0")


def check_bolt_circle(spec, circle_key: str, hole_key: str, n: int, r_in_mm: float,
                      r_out_mm: float, between: str, fit_between: str) -> None:
    """Raise DesignError unless ``n`` holes of diameter ``spec.<hole_key>`` on the circle of
    diameter ``spec.<circle_key>`` lie between the radii ``r_in_mm`` and ``r_out_mm`` and
    apart from each other, by :data:`MIN_LIGAMENT_MM`. ``between``: the two limits as the
    message says them; ``fit_between``: what the holes must fit between."""
    if not n:
        return
    lig = MIN_LIGAMENT_MM
    d_bc, d_bh = getattr(spec, circle_key), getattr(spec, hole_key)
    r_bc, r_bh = 0.5 * d_bc, 0.5 * d_bh
    if not (r_in_mm + lig <= r_bc <= r_out_mm - lig):
        raise _fail(circle_key, d_bc, f"must lie between {between}")
    room = min(r_bc - r_in_mm, r_out_mm - r_bc) - lig
    if n > 1:
        room = min(room, r_bc * math.sin(math.pi / n) - 0.5 * lig)
    if not r_bh <= room:
        raise _fail(hole_key, d_bh, f"the {n} holes on the {2 * r_bc:g} mm bolt circle do not "
                    f"fit between {fit_between} and each other (at most {2 * room:.6g} mm)")


def check_wall_under_root(design: Design, key: str, wall_mm: float, r_root_mm: float,
                          r_bore_mm: float, what: str) -> None:
    """Raise DesignError naming ``flexspline.<key>`` unless the wall (from the bore) stays
    :data:`MIN_LIGAMENT_MM` under the ring's root circle, lowered towards the faces by the
    axial coning compensation."""
    from hd_cad.sections.coning import max_lowering_mm
    r_low = r_root_mm - max_lowering_mm(design)
    if not wall_mm <= r_low - r_bore_mm - MIN_LIGAMENT_MM:
        low = "" if r_low == r_root_mm else (
            f" (the root lowered by {r_root_mm - r_low:.4g} mm at the faces by the axial "
            "coning compensation)")
        raise _fail(key, wall_mm, f"must be below the ring's root radius minus its bore, "
                    f"{r_low - r_bore_mm:.6g} mm{low}, by at least {MIN_LIGAMENT_MM:g} mm "
                    f"(the ring overhangs the {what} wall)")


def cup_dimensions(design: Design) -> CupDimensions:
    """The cup of ``design.flexspline`` (0 values replaced by their proportional defaults,
    :meth:`~hd_cad.design.FlexsplineSpec.resolved`), checked.

    Raises:
        NotAToothError: the tooth variables do not describe a tooth.
        DesignError: a proportion leaves no cup; the message names the ``flexspline.<key>``
            and its value.
    """
    gear = design.gear
    spec = design.flexspline.resolved(gear)
    require_positive(spec, ("cup_length_mm", "cup_wall_thickness_mm", "diaphragm_thickness_mm",
                            "hub_diameter_mm", "hub_thickness_mm", "hub_bore_diameter_mm",
                            "bolt_circle_diameter_mm", "bolt_hole_diameter_mm"), "bolt_holes")
    lig = MIN_LIGAMENT_MM
    b = gear.face_width_mm
    r_b = bore_radius_mm(gear)
    r_root = min_radius_mm(outer_loop(gear, tooth_geometry(gear, design.tooth)))
    w = spec.cup_wall_thickness_mm
    length = spec.cup_length_mm
    if not length > b + lig:
        raise _fail("cup_length_mm", length,
                    f"must exceed the face width gear.face_width_mm = {b:g} mm (the wall "
                    "runs from the diaphragm up to the ring)")
    check_wall_under_root(design, "cup_wall_thickness_mm", w, r_root, r_b, "cup")
    s, h = spec.diaphragm_thickness_mm, spec.hub_thickness_mm
    if not s <= h - lig:
        raise _fail("diaphragm_thickness_mm", s,
                    f"must be below flexspline.hub_thickness_mm = {h:g} mm (the hub is the "
                    "thicker disc)")
    if not h - s <= length - b - lig:
        raise _fail("hub_thickness_mm", h,
                    f"the hub must stay below the ring: hub_thickness_mm - "
                    f"diaphragm_thickness_mm must be below cup_length_mm - face width = "
                    f"{length - b:g} mm")
    r_h = 0.5 * spec.hub_diameter_mm
    if not r_h <= r_b - lig:
        raise _fail("hub_diameter_mm", spec.hub_diameter_mm,
                    f"must be below the bore diameter {2 * r_b:.6g} mm")
    r_hb = 0.5 * spec.hub_bore_diameter_mm
    if not r_hb <= r_h - lig:
        raise _fail("hub_bore_diameter_mm", spec.hub_bore_diameter_mm,
                    f"must be below flexspline.hub_diameter_mm = {spec.hub_diameter_mm:g}")
    n = spec.bolt_holes
    check_bolt_circle(spec, "bolt_circle_diameter_mm", "bolt_hole_diameter_mm", n, r_hb, r_h,
                      f"flexspline.hub_bore_diameter_mm = {2 * r_hb:g} and "
                      f"flexspline.hub_diameter_mm = {2 * r_h:g}",
                      "the hub bore, the hub's outside")
    r_bc, r_bh = 0.5 * spec.bolt_circle_diameter_mm, 0.5 * spec.bolt_hole_diameter_mm
    z_d = b - length
    z_o = z_d - s
    return CupDimensions(r_bore=r_b, r_wall=r_b + w, r_root=r_root, r_hub=r_h,
                         r_hub_bore=r_hb, r_bolt_circle=r_bc, r_bolt_hole=r_bh, bolt_holes=n,
                         z_open=b, z_diaphragm=z_d, z_outer=z_o, z_hub=z_o + h)


def cup_profile(design: Design) -> np.ndarray:
    """The cup body's axial profile: the polygon (r, z) whose revolution about the Z axis is
    the tube, the diaphragm and the hub (without the bolt holes), shape (8, 2),
    counter-clockwise in the (r, z) plane, r > 0 everywhere.

    Raises:
        DesignError: see :func:`cup_dimensions`.
    """
    c = cup_dimensions(design)
    return np.array([
        (c.r_hub_bore, c.z_outer), (c.r_wall, c.z_outer),     # outer bottom face
        (c.r_wall, 0.0), (c.r_bore, 0.0),                     # tube outside, top annulus
        (c.r_bore, c.z_diaphragm),                            # tube bore
        (c.r_hub, c.z_diaphragm), (c.r_hub, c.z_hub),         # diaphragm inner face, hub
        (c.r_hub_bore, c.z_hub),                              # hub inner face
    ])


def revolved_volume_mm3(profile: np.ndarray) -> float:
    """Volume of the solid of revolution of a closed (r, z) polygon about the Z axis, by
    Pappus / Green: V = 2 pi integral of r dA = pi * closed integral of r^2 dz, exact for
    straight edges (r linear along an edge): pi sum (z1 - z0)(r0^2 + r0 r1 + r1^2) / 3.
    Positive for a counter-clockwise polygon in the (r, z) plane. ``profile``: (n, 2)."""
    p = np.asarray(profile, dtype=float)
    r0, z0 = p[:, 0], p[:, 1]
    r1, z1 = np.roll(r0, -1), np.roll(z0, -1)
    return float(math.pi * np.sum((z1 - z0) * (r0 * r0 + r0 * r1 + r1 * r1)) / 3.0)


def cup_volume_mm3(design: Design) -> float:
    """The exact volume (mm^3) of the cup body: tube + diaphragm + hub - hub bore (the
    revolved :func:`cup_profile`) - the bolt holes (cylinders through the hub thickness).

    Raises:
        DesignError: see :func:`cup_dimensions`.
    """
    c = cup_dimensions(design)
    holes = c.bolt_holes * math.pi * c.r_bolt_hole**2 * (c.z_hub - c.z_outer)
    return revolved_volume_mm3(cup_profile(design)) - holes


__all__ = ["MIN_LIGAMENT_MM", "CupDimensions", "cup_dimensions", "cup_profile",
           "cup_volume_mm3", "min_radius_mm", "revolved_volume_mm3"]

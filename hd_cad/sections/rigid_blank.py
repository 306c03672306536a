"""The rigid gear's blank: its root circle, outer diameter, mounting holes and outer
chamfers (pure numpy/scipy, no CAD kernel; the root circle needs no conjugate solve).

**Outer diameter, mounting holes, chamfer** (``[rigid_gear]``): ``mounting_holes`` axial
through holes (:class:`~hd_cad.sections.primitives.Circle`) of ``mounting_hole_diameter_mm``, evenly
spaced on the mounting circle (diameter ``mounting_circle_diameter_mm``; 0: midway between
the root circle and the outer circle), hole 0 on +Y2 (the centre line of tooth space 0), so
the section stays mirror-symmetric about Y2. Each hole keeps at least :data:`MIN_WALL_MM` to
the root circle, to the inner edge of the outer chamfer (outer radius minus ``chamfer_mm``:
a hole never cuts the chamfer, so its volume stays exact) and to its neighbours. Without an
``outer_diameter_mm`` the outer diameter is m (z2 + 10), or, if that cannot hold the holes,
the smallest whole number of millimetres that can (:func:`outer_radius_mm`; 112 mm for the
paper case, whose root circle is 101.9 mm across: m (z2 + 10) = 106 mm leaves a 2 mm wall
for 3.4 mm holes). The 45-degree chamfer on both outer circular edges is a solid feature
(:func:`hd_cad.cad.parts.rigid_gear_solid`); it removes :func:`chamfer_volume_mm3`, exactly
2 (c^2 / 2) 2 pi (R - c / 3) by Pappus, and must leave the wall :data:`MIN_WALL_MM` above
the root circle and less than half the face width.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hd_cad.design import Design, RigidGearSpec
from hd_cad.errors import DesignError
from hd_cad.sections.primitives import Circle
from hd_cad.sections.rigid_sweep import SweepKinematics

#: Least wall (mm) a mounting hole keeps to the root circle, to the outer chamfer's inner
#: edge and to its neighbours, and the least wall the chamfer leaves above the root circle;
#: also the least distance from a hole to a sector cut line
#: (:func:`hd_cad.sections.rigid_sectors.sector_sections`).
MIN_WALL_MM = 0.5


@dataclass(frozen=True)
class GearBlank:
    """The blank's circles (mm): the root circle, the outside, and the mounting holes
    (hole 0 on +Y2) on the circle of radius ``mounting_radius_mm`` (0 without holes)."""

    root_radius_mm: float
    outer_radius_mm: float
    mounting_holes: tuple[Circle, ...]
    mounting_radius_mm: float


def pappus_chamfer_volume_mm3(chamfer_mm: float, outer_radius_mm: float) -> float:
    """Volume removed by 45-degree chamfers of leg ``chamfer_mm`` on both circular edges of
    a cylinder of radius ``outer_radius_mm``: each is a right triangle of area c^2 / 2
    whose centroid runs round the circle of radius R - c / 3 (Pappus), so
    2 (c^2 / 2) 2 pi (R - c / 3)."""
    c = float(chamfer_mm)
    return 2.0 * math.pi * c * c * (float(outer_radius_mm) - c / 3.0)


def _min_outer_radius(spec: RigidGearSpec, gear, r_root: float) -> float:
    """The outer radius a design without ``outer_diameter_mm`` gets: m (z2 + 10) / 2, or
    the smallest whole-millimetre diameter that holds the mounting holes with their walls
    and the chamfer."""
    r0 = gear.module_mm * (gear.z_rigid + 10) / 2.0
    if spec.mounting_holes == 0:
        return r0
    d, w, c = spec.mounting_hole_diameter_mm, MIN_WALL_MM, spec.chamfer_mm
    if spec.mounting_circle_diameter_mm > 0.0:
        need = spec.mounting_circle_diameter_mm / 2.0 + d / 2.0 + w + c
    else:   # midway: (R - r_root) / 2 >= d / 2 + w + c
        need = r_root + d + 2.0 * w + 2.0 * c
    return max(r0, math.ceil(2.0 * need - 1e-9) / 2.0)


def root_radius_mm(design: Design, spec: RigidGearSpec | None = None) -> float:
    """The rigid root circle's radius (the largest radius of the flexspline tip land over
    the meshing cycle plus ``root_clearance_mm``), without solving the conjugate."""
    spec = spec or design.rigid_gear
    kin = SweepKinematics(design)
    return kin.max_radius(float(kin.g.x_A), float(kin.g.y_tip)) + spec.root_clearance_mm


def outer_radius_mm(design: Design, spec: RigidGearSpec | None = None,
                    root_radius: float | None = None) -> float:
    """The rigid gear's outer radius: ``outer_diameter_mm / 2``, or without it m (z2 + 10)
    / 2 enlarged to the smallest whole-millimetre diameter that holds the mounting holes
    (see the module notes). ``root_radius``: the root circle's, if known."""
    spec = spec or design.rigid_gear
    if spec.outer_diameter_mm is not None:
        return spec.outer_diameter_mm / 2.0
    if spec.mounting_holes == 0:
        return _min_outer_radius(spec, design.gear, 0.0)
    r_root = root_radius if root_radius is not None else root_radius_mm(design, spec)
    return _min_outer_radius(spec, design.gear, r_root)


def chamfer_volume_mm3(design: Design, spec: RigidGearSpec | None = None) -> float:
    """Volume the outer chamfers remove from the rigid gear's prism (exact, no kernel and
    no conjugate solve): :func:`pappus_chamfer_volume_mm3` at :func:`outer_radius_mm`."""
    spec = spec or design.rigid_gear
    if spec.chamfer_mm == 0.0:
        return 0.0
    return pappus_chamfer_volume_mm3(spec.chamfer_mm, outer_radius_mm(design, spec))


def _check_chamfer(spec: RigidGearSpec, r_root: float, r_out: float, width: float) -> None:
    c = spec.chamfer_mm
    if c == 0.0:
        return
    if r_out - c - r_root < MIN_WALL_MM:
        raise DesignError(
            f"rigid_gear.chamfer_mm = {c}: larger than the ring: it must leave at least "
            f"{MIN_WALL_MM} mm of the {r_out - r_root:.4f} mm wall between the root circle "
            f"(diameter {2 * r_root:.4f} mm) and the outside (diameter {2 * r_out:.4f} mm), "
            f"so at most {max(r_out - r_root - MIN_WALL_MM, 0.0):.4f} mm")
    if not 2.0 * c < width:
        raise DesignError(f"rigid_gear.chamfer_mm = {c}: the chamfers of both outer edges "
                         f"must together be narrower than the face width {width} mm")


def _mounting_holes(spec: RigidGearSpec, r_root: float,
                    r_out: float) -> tuple[tuple[Circle, ...], float]:
    """The mounting holes (hole 0 on +Y2) and their circle's radius, checked to fit."""
    n = spec.mounting_holes
    if n == 0:
        return (), 0.0
    d, w, c = spec.mounting_hole_diameter_mm, MIN_WALL_MM, spec.chamfer_mm
    rh = d / 2.0
    r_in = r_out - c                      # where the chamfer begins on the end faces
    explicit = spec.mounting_circle_diameter_mm > 0.0
    r_m = spec.mounting_circle_diameter_mm / 2.0 if explicit else 0.5 * (r_root + r_out)
    where = (f"the root circle (diameter {2 * r_root:.4f} mm) and the outside (diameter "
             f"{2 * r_out:.4f} mm" + (f", {c} mm chamfer)" if c else ")"))
    if explicit and not r_root < r_m < r_in:
        raise DesignError(f"rigid_gear.mounting_circle_diameter_mm = "
                         f"{spec.mounting_circle_diameter_mm}: must lie between {where}")
    inner, outer = r_m - rh - r_root, r_in - (r_m + rh)
    if min(inner, outer) < w:
        if inner >= w and r_out - (r_m + rh) >= w:     # they would fit but for the chamfer
            raise DesignError(
                f"rigid_gear.chamfer_mm = {c}: the chamfer reaches within {outer:.4f} mm of "
                f"the mounting holes (diameter {d} mm on the {2 * r_m:.4f} mm circle); at "
                f"least {w} mm is needed, so a chamfer of at most "
                f"{r_out - r_m - rh - w:.4f} mm")
        d_max = 2.0 * (min(r_m - r_root, r_in - r_m) - w)
        raise DesignError(
            f"rigid_gear.mounting_hole_diameter_mm = {d}: the holes do not fit on the "
            f"mounting circle (diameter {2 * r_m:.4f} mm) between {where}: they leave "
            f"{min(inner, outer):.4f} mm of wall where at least {w} mm is needed; holes of at "
            f"most {max(d_max, 0.0):.4f} mm fit there (or enlarge "
            "rigid_gear.outer_diameter_mm)")
    if n >= 2:
        gap = 2.0 * r_m * math.sin(math.pi / n) - d
        if gap < w:
            q = (d + w) / (2.0 * r_m)
            n_max = math.floor(math.pi / math.asin(q) + 1e-9) if q < 1.0 else 1
            raise DesignError(
                f"rigid_gear.mounting_holes = {n}: {n} holes of diameter {d} mm on the "
                f"{2 * r_m:.4f} mm circle overlap or leave {gap:.4f} mm between neighbours "
                f"where at least {w} mm is needed; at most {n_max} fit")
    holes = []
    for j in range(n):
        a = math.pi / 2.0 + 2.0 * math.pi * j / n
        holes.append(Circle((r_m * math.cos(a), r_m * math.sin(a)), rh))
    return tuple(holes), r_m


def gear_blank(design: Design, spec: RigidGearSpec) -> GearBlank:
    """The root circle, the outside, the chamfer and the mounting holes of ``design``'s
    rigid gear, checked to fit (cheap: the root circle needs no solve)."""
    gear = design.gear
    r_root = root_radius_mm(design, spec)
    r_out = outer_radius_mm(design, spec, r_root)
    if not r_out > r_root:
        raise DesignError(f"rigid_gear.outer_diameter_mm = {2 * r_out}: must exceed the root "
                         f"diameter {2 * r_root:.6f} mm")
    _check_chamfer(spec, r_root, r_out, gear.face_width_mm)
    holes, r_mount = _mounting_holes(spec, r_root, r_out)
    return GearBlank(r_root, r_out, holes, r_mount)

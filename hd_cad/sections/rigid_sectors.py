"""The rigid gear's ring cut into sectors along radial lines through rigid tooth tips,
each holding its mounting holes whole (pure numpy, no CAD kernel): a solid glued from
sectors imports far faster from STEP than one bounded by a single huge wire.
"""

from __future__ import annotations

import math

import numpy as np

from hd_cad.errors import DesignError
from hd_cad.sections.primitives import Arc, Circle, Line, Loop, Primitive, Section
from hd_cad.sections.rigid import RigidSection
from hd_cad.sections.rigid_blank import MIN_WALL_MM


def _cut_clears_holes(angle: float, holes: tuple[Circle, ...]) -> bool:
    """True if the radial cut at polar ``angle`` passes every hole by MIN_WALL_MM."""
    for h in holes:
        r = math.hypot(*h.center)
        da = math.remainder(math.atan2(h.center[1], h.center[0]) - angle, 2.0 * math.pi)
        if abs(da) < math.pi / 2.0 and r * abs(math.sin(da)) < h.radius + MIN_WALL_MM:
            return False
    return True


def _sector_bounds(rs: RigidSection, n_sectors: int, z2: int, cut_angle) -> list[int]:
    """The tooth indices k of the cuts (through the tip middle before space k): spread as
    evenly as possible, each moved to the nearest k whose cut clears the mounting holes."""
    ideal = [int(k) for k in np.round(np.linspace(0, z2, n_sectors + 1)).astype(int)]
    holes = rs.mounting_holes
    if not holes:
        return ideal

    def nearest(target: int, lo: int, hi: int) -> int | None:
        """The k in (lo, hi) nearest ``target`` whose cut clears the holes."""
        for step in range(z2):
            for k in ((target,) if step == 0 else (target - step, target + step)):
                if lo < k < hi and _cut_clears_holes(cut_angle(k), holes):
                    return k
        return None

    first = nearest(0, -z2 // 2 - 1, z2 // 2 + 1)
    bounds = [first] if first is not None else []
    for target in ideal[1:-1]:
        if not bounds:
            break
        k = nearest(first + target, bounds[-1], first + z2)
        if k is None:
            bounds = []
            break
        bounds.append(k)
    if not bounds:
        raise DesignError(
            f"n_sectors = {n_sectors}: the sector cuts cannot all pass the "
            f"{len(holes)} mounting holes by {MIN_WALL_MM} mm (each sector must hold its "
            "holes whole); use fewer sectors")
    return bounds + [first + z2]


def sector_sections(rs: RigidSection, n_sectors: int) -> list[Section]:
    """The ring cut into ``n_sectors`` sectors along radial lines through the middles of
    rigid tooth tips; the spaces are shared out as evenly as possible (z2 = 202 has no
    divisor near 20, so sizes may differ by one), except that a cut which would pass
    within :data:`MIN_WALL_MM` of a mounting hole moves to the nearest tooth tip clear of
    the holes: the first cut to the nearest clear tip, the others keeping their spacing from
    it where they can (for the default 12 holes and 20 sectors every cut turns back by one
    tooth, one of them by two, and the sizes stay 10 and 11). Each sector is one
    counter-clockwise loop: outer arc, radial cut in, the toothed boundary backwards,
    radial cut out, with the mounting holes it holds whole as its holes. The sectors'
    areas add up to the ring's; a solid glued from sectors imports far faster from STEP
    than one bounded by a single huge wire."""
    items = rs.space_items
    z2 = len(rs.toothed_loop.items) // len(items)
    if not 1 <= n_sectors <= z2:
        raise DesignError(f"n_sectors must be between 1 and {z2}, got {n_sectors}")
    pitch = 2.0 * math.pi / z2
    tip = items[-1]                                   # the tip arc after space 0
    half = 0.5 * tip.sweep
    first_half = Arc(tip.center, tip.radius, tip.theta0, half)
    second_half = Arc(tip.center, tip.radius, tip.theta0 + half, half)
    body = items[:-1]
    r_out = rs.outer_radius_mm

    def cut_angle(k: int) -> float:                   # polar angle of the cut before space k
        return second_half.theta0 + (k - 1) * pitch

    bounds = _sector_bounds(rs, n_sectors, z2, cut_angle)
    hole_angles = [math.atan2(h.center[1], h.center[0]) for h in rs.mounting_holes]
    placed = [0] * len(hole_angles)
    out = []
    for k0, k1 in zip(bounds[:-1], bounds[1:]):
        curve: list[Primitive] = [second_half.transformed((k0 - 1) * pitch)]
        for k in range(k0, k1):
            curve.extend(p.transformed(k * pitch) for p in body)
            curve.append((tip if k < k1 - 1 else first_half).transformed(k * pitch))
        a0 = cut_angle(k0)                            # polar angles of the cuts
        a1 = first_half.theta0 + half + (k1 - 1) * pitch
        o0 = (r_out * math.cos(a0), r_out * math.sin(a0))
        o1 = (r_out * math.cos(a1), r_out * math.sin(a1))
        loop = [Arc((0.0, 0.0), r_out, a0, a1 - a0), Line(o1, curve[-1].end)]
        loop.extend(p.reversed() for p in reversed(curve))
        loop.append(Line(curve[0].start, o0))
        mine = []
        for j, a in enumerate(hole_angles):
            if (a - a0) % (2.0 * math.pi) < a1 - a0:
                mine.append(rs.mounting_holes[j])
                placed[j] += 1
        out.append(Section(Loop(tuple(loop)), tuple(mine)))
    if any(n != 1 for n in placed):       # cannot happen: the cuts clear every hole
        raise DesignError(f"mounting holes shared out to the sectors {placed} times")
    return out

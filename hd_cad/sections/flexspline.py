"""The flexspline's transverse section as exact arcs and lines (pure numpy, no CAD kernel).

The undeformed flexspline: tooth i is the DCA tooth of :mod:`hd_cad.model.profile` placed with its
frame-1 origin on the neutral circle r_m at polar angle pi/2 + 2 pi i / z1, Y1 radial. Each
tooth contributes eight primitives to the counter-clockwise outer loop: the concave arc,
the tangent line and the convex arc of the right flank (upwards), the top land (an arc about
the gear axis), the left flank (downwards) and the root land to the next tooth (an arc about
the axis). The bore is a circle of radius r_m - t/2.
"""

from __future__ import annotations

import math

from hd_cad.design import GearData
from hd_cad.sections.primitives import Arc, Circle, Line, Loop, Primitive, Section
from hd_cad.model.profile import ToothGeometry


def tooth_primitives(g: ToothGeometry, r_m: float) -> list[Primitive]:
    """Tooth 0 (centred on +Y) from its right root point D up and over to its left root
    point D' (seven primitives)."""
    gamma, a_a, a_f = float(g.gamma), float(g.alpha_a), float(g.alpha_f)
    ca = (float(g.x_Oa), r_m + float(g.y_Oa))           # convex arc centre
    cf = (float(g.x_Of), r_m + float(g.y_Of))           # concave arc centre
    rho_a, rho_f = float(g.rho_a), float(g.rho_f)
    B = (rho_a * math.cos(gamma) + ca[0], rho_a * math.sin(gamma) + ca[1])
    C = (cf[0] - rho_f * math.cos(gamma), cf[1] - rho_f * math.sin(gamma))
    y_tip = r_m + float(g.y_tip)
    x_A = float(g.x_A)
    top0 = math.atan2(y_tip, x_A)
    right = [
        Arc(cf, rho_f, a_f + math.pi, gamma - a_f),          # D -> C, concave (clockwise)
        Line(C, B),                                          # C -> B
        Arc(ca, rho_a, gamma, a_a - gamma),                  # B -> A, convex
    ]
    top = Arc((0.0, 0.0), math.hypot(x_A, y_tip), top0, math.pi - 2.0 * top0)
    left = [
        Arc((-ca[0], ca[1]), rho_a, math.pi - a_a, a_a - gamma),       # A' -> B'
        Line((-B[0], B[1]), (-C[0], C[1])),                            # B' -> C'
        Arc((-cf[0], cf[1]), rho_f, -gamma, gamma - a_f),              # C' -> D'
    ]
    return right + [top] + left


def _root_arc(g: ToothGeometry, r_m: float, pitch_rad: float) -> Arc:
    """The root land from tooth 0's D' to the next tooth's D, an arc about the gear axis."""
    y_root = r_m + float(g.y_root)
    beta_D = math.atan2(y_root, float(g.x_D))
    return Arc((0.0, 0.0), math.hypot(float(g.x_D), y_root), math.pi - beta_D,
               2.0 * beta_D + pitch_rad - math.pi)


def outer_loop(gear: GearData, g: ToothGeometry) -> Loop:
    """The toothed outer boundary: 8 primitives per tooth, counter-clockwise."""
    r_m = gear.neutral_radius_mm
    pitch = 2.0 * math.pi / gear.z_flexspline
    tooth = tooth_primitives(g, r_m)
    one = tooth + [_root_arc(g, r_m, pitch)]
    items: list[Primitive] = []
    for i in range(gear.z_flexspline):
        items.extend(p.transformed(i * pitch) for p in one)
    return Loop(tuple(items))


def bore_radius_mm(gear: GearData) -> float:
    """The flexspline bore (inner wall) radius r_m - t/2."""
    return gear.neutral_radius_mm - gear.wall_thickness_mm / 2.0


def ring_section(gear: GearData, g: ToothGeometry) -> Section:
    """The whole toothed ring: outer loop minus the bore."""
    return Section(outer_loop(gear, g), (Circle((0.0, 0.0), bore_radius_mm(gear)),))


def sector_sections(gear: GearData, g: ToothGeometry, n_sectors: int) -> list[Section]:
    """The ring cut into ``n_sectors`` sectors along radial lines through root-land middles.

    Each sector holds whole teeth, floor or ceil of z1 / n_sectors (1 <= n_sectors <= z1);
    the sectors' areas add up to the ring's. A solid glued from sectors has end faces bounded by
    many small wires instead of one huge one, which STEP readers import far faster.
    """
    z1 = gear.z_flexspline
    if not 1 <= n_sectors <= z1:
        raise ValueError(f"n_sectors must be between 1 and z_flexspline = {z1}, got "
                         f"{n_sectors}")
    r_m = gear.neutral_radius_mm
    pitch = 2.0 * math.pi / z1
    tooth = tooth_primitives(g, r_m)
    root = _root_arc(g, r_m, pitch)
    half = 0.5 * root.sweep
    first_half = Arc(root.center, root.radius, root.theta0, half)           # D' -> middle
    second_half = Arc(root.center, root.radius, root.theta0 + half, half)   # middle -> D
    r_bore = bore_radius_mm(gear)
    bounds = [(k * z1) // n_sectors for k in range(n_sectors + 1)]
    out = []
    for k in range(n_sectors):
        items: list[Primitive] = []
        start, per = bounds[k], bounds[k + 1] - bounds[k]
        # the root half-arc before the first tooth belongs to the previous tooth's root arc
        items.append(second_half.transformed((start - 1) * pitch))
        for i in range(start, start + per):
            items.extend(p.transformed(i * pitch) for p in tooth)
            if i < start + per - 1:
                items.append(root.transformed(i * pitch))
        items.append(first_half.transformed((start + per - 1) * pitch))
        a_end = first_half.theta0 + half + (start + per - 1) * pitch   # polar angle of the cut
        a_start = second_half.theta0 + (start - 1) * pitch
        p_end_out = items[-1].end
        p_end_in = (r_bore * math.cos(a_end), r_bore * math.sin(a_end))
        p_start_in = (r_bore * math.cos(a_start), r_bore * math.sin(a_start))
        items.append(Line(p_end_out, p_end_in))
        items.append(Arc((0.0, 0.0), r_bore, a_end, a_start - a_end))
        items.append(Line(p_start_in, items[0].start))
        out.append(Section(Loop(tuple(items))))
    return out

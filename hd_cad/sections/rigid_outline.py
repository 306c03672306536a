"""The rigid gear's toothed loop (the outline of its tooth spaces) from the swept flank
(:mod:`hd_cad.sections.rigid_flank`), with backlash (pure numpy/scipy, no CAD kernel).

The left flank is the mirror image (x2 -> -x2). Backlash: each flank (with its root wall)
is rotated about the gear axis by backlash / (2 R2), R2 = m z2 / 2, away from the space
centre line. That opens the space by exactly ``backlash_mm`` along the pitch circle
(by backlash r / R2 at radius r); the normal clearance at a flank point is
backlash r / (2 R2) times the sine of the angle between the flank and the radial
direction. A rotation maps arcs to arcs and B-splines to B-splines (control points), so it
is exact for both flank representations, and it keeps the root and tip radii.

Each piece is fitted on its own, as one clamped cubic B-spline (``flank="bspline"``) or as a
G1 chain of arcs and lines (``flank="biarc"``), within ``tolerance_mm`` of its
(backlash-rotated) points. A space is: the right flank from the tip circle up, the root
wall, the root arc, the mirrored left side reversed, then the tip arc to the next space; the
z2 spaces by rotation through 2 pi k / z2. The toothed loop runs counter-clockwise; the
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hd_cad.design import GearData, RigidGearSpec
from hd_cad.errors import DesignError
from hd_cad.sections.biarc import fit_biarcs, fit_bspline
from hd_cad.sections.primitives import Arc, BSpline, Line, Loop, Primitive
from hd_cad.sections.rigid_flank import CONJUGATE, TIP_PATH, FlankBoundary


@dataclass(frozen=True)
class ToothedLoop:
    """The toothed loop and how well its flanks hold the points (mm, rad).

    ``loop``: the z2 tooth spaces, counter-clockwise; ``right_flank``: the right flank of
    space 0 after backlash (the fitted pieces, then the root wall); ``space_items``: the
    primitives of space 0 with the tip arc after it (the loop is these rotated by
    2 pi k / z2); ``flank_points``: the right flank's points after backlash, tip circle to
    the top (``conjugate_points`` the conjugate ones among them);
    ``worst_deviation_mm``: the largest distance of a flank point from the fitted flank,
    per kind (CONJUGATE, TIP_PATH); ``backlash_rad``: the rotation of each flank,
    backlash / (2 R2).
    """

    loop: Loop = field(repr=False, compare=False)
    right_flank: tuple[Primitive, ...] = field(repr=False, compare=False)
    space_items: tuple[Primitive, ...] = field(repr=False, compare=False)
    flank_points: np.ndarray = field(repr=False, compare=False)
    conjugate_points: np.ndarray = field(repr=False, compare=False)
    worst_deviation_mm: dict[str, float]
    backlash_rad: float


def _mirror(p: Primitive) -> Primitive:
    """Mirror x -> -x and reverse the direction of travel."""
    if isinstance(p, Line):
        return Line((-p.end[0], p.end[1]), (-p.start[0], p.start[1]))
    if isinstance(p, Arc):
        end = p.theta0 + p.sweep
        return Arc((-p.center[0], p.center[1]), p.radius, math.pi - end, p.sweep)
    k = np.asarray(p.knots)
    ctrl = [(-x, y) for x, y in reversed(p.control)]
    return BSpline(tuple(ctrl), tuple(map(float, (k[0] + k[-1] - k)[::-1])), p.degree)


def _rotate_pts(pts: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return pts @ np.array([[c, s], [-s, c]])


def _fit(pts, tan, spec: RigidGearSpec):
    """One flank piece: primitives and the worst deviation of its points."""
    if spec.flank == "bspline":
        f = fit_bspline(pts, spec.tolerance_mm, tangents=tan)
        return (f.spline,), f.worst_deviation_mm
    f = fit_biarcs(pts, tan, spec.tolerance_mm)
    return f.items, f.worst_deviation_mm


def toothed_loop(fb: FlankBoundary, spec: RigidGearSpec, gear: GearData) -> ToothedLoop:
    """The toothed loop of ``gear`` from the flank boundary ``fb``: each piece
    backlash-rotated and fitted, the root wall, the root arc, the mirrored left side and
    the tip arc, repeated over the z2 spaces (see the module notes)."""
    z2 = gear.z_rigid
    delta = spec.backlash_mm / (2.0 * gear.rigid_pitch_radius_mm)
    # rotate the right flank by -delta (clockwise, towards +x2: away from the centre line)
    right: list[Primitive] = []
    worst = {CONJUGATE: 0.0, TIP_PATH: 0.0}
    conj = []
    for pts, tan, kind in zip(fb.pieces, fb.tangents, fb.kinds):
        p, t = _rotate_pts(pts, -delta), _rotate_pts(tan, -delta)
        items, dev = _fit(p, t, spec)
        right.extend(items)
        worst[kind] = max(worst[kind], dev)
        if kind == CONJUGATE:
            conj.append(p)
    top = np.asarray(right[-1].end)
    wall_end = top * (fb.root_radius_mm / math.hypot(*top))
    right.append(Line(tuple(map(float, top)), tuple(map(float, wall_end))))
    # polar angles (counter-clockwise from +x) of the root wall and of the lowest point
    th_root = math.atan2(wall_end[1], wall_end[0])
    bottom = right[0].start
    th_tip = math.atan2(bottom[1], bottom[0])
    pitch = 2.0 * math.pi / z2
    tip_sweep = 2.0 * th_tip + pitch - math.pi
    if not tip_sweep > 0.0:
        raise DesignError(f"the rigid tooth has no tip land: the spaces overlap on the tip "
                         f"circle r = {fb.tip_radius_mm:.6f} mm by "
                         f"{-tip_sweep * fb.tip_radius_mm:.4g} mm")
    root_arc = Arc((0.0, 0.0), fb.root_radius_mm, th_root, math.pi - 2.0 * th_root)
    left = [_mirror(p) for p in reversed(right)]
    tip_arc = Arc((0.0, 0.0), fb.tip_radius_mm, math.pi - th_tip, tip_sweep)
    one = right + [root_arc] + left + [tip_arc]
    loop_items: list[Primitive] = []
    for k in range(z2):
        loop_items.extend(p.transformed(k * pitch) for p in one)
    flank_pts = _rotate_pts(fb.points, -delta)
    return ToothedLoop(
        loop=Loop(tuple(loop_items)), right_flank=tuple(right), space_items=tuple(one),
        flank_points=flank_pts, conjugate_points=np.vstack(conj), worst_deviation_mm=worst,
        backlash_rad=delta)

"""A gear cut back by its tool, compared with the design flank (pure numpy)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hd_cad.sections.biarc import distance_to
from hd_cad.shop.gears import ShopGear, sample_chain


@dataclass(frozen=True)
class Recut:
    """Points of the right flank as the tool cuts it, against the design.

    ``tool``: what cut it ("hob rack", "shaper cutter z_c = 60"); arrays of shape (n,):
    ``xy_mm`` (n, 2) the cut flank in the gear frame, ``radius_mm`` their radii,
    ``deviation_mm`` the signed normal distance from the design flank (+: material left on,
    the tool cut less than the design; -: cut into the design), ``working`` True inside the
    gear's working band; ``worst_working_deviation_mm`` the largest |deviation| there."""

    gear: str
    tool: str
    xy_mm: np.ndarray = field(repr=False)
    radius_mm: np.ndarray = field(repr=False)
    deviation_mm: np.ndarray = field(repr=False)
    working: np.ndarray = field(repr=False)
    worst_working_deviation_mm: float

    def to_dict(self) -> dict:
        """The summary for JSON (mm)."""
        w = self.working
        return {"gear": self.gear, "tool": self.tool, "points": int(self.radius_mm.size),
                "working_points": int(w.sum()),
                "worst_working_deviation_mm": self.worst_working_deviation_mm,
                "working_deviation_range_mm": [float(self.deviation_mm[w].min()),
                                               float(self.deviation_mm[w].max())]
                if w.any() else None}


def polar_from_axis_rad(xy: np.ndarray, axis_rad: float) -> np.ndarray:
    """Polar angle (rad, in [-pi, pi)) of points (n, 2) measured from the direction
    ``axis_rad`` (counter-clockwise)."""
    a = np.arctan2(xy[:, 1], xy[:, 0]) - axis_rad
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def signed_deviation_mm(gear: ShopGear, xy_mm: np.ndarray, n_dense: int = 4001) -> np.ndarray:
    """Signed normal distance (mm) of points near the right flank from it: + in the space
    (a cut surface there leaves material on), - inside the design's material (the tooth of
    an external gear, the rim of an internal one: a cut surface there has cut into it).

    The magnitude is exact (:func:`hd_cad.sections.biarc.distance_to`); the side comes from
    the polar angle against the flank's at the same radius (the flank is a polar graph)."""
    xy = np.asarray(xy_mm, float).reshape(-1, 2)
    d = distance_to(xy, gear.right_flank)
    fp = sample_chain(gear.right_flank, n_dense)
    r_f = np.hypot(*fp.xy.T)
    order = np.argsort(r_f)
    a_f = polar_from_axis_rad(fp.xy, np.pi / 2.0)[order]
    r = np.hypot(*xy.T)
    a = polar_from_axis_rad(xy, np.pi / 2.0)
    a_at_r = np.interp(r, r_f[order], a_f)
    # the right flank lies at x > 0 (negative angle from +Y); the flexspline's tooth 0 is
    # on the axis side of it, an internal gear's rim on the far side
    inside_tooth = a > a_at_r
    material = ~inside_tooth if gear.internal else inside_tooth
    return np.where(material, -d, d)


def make_recut(gear: ShopGear, tool: str, xy_mm: np.ndarray) -> Recut:
    """A :class:`Recut` of the cut flank points ``xy_mm`` (n, 2), gear frame. Points outside
    the blank, beyond the band between the gear's tip and root circles (where the tool cuts
    air), are dropped."""
    xy = np.asarray(xy_mm, float).reshape(-1, 2)
    r = np.hypot(*xy.T)
    r_lo, r_hi = sorted((gear.tip_radius_mm, gear.root_radius_mm))
    keep = (r >= r_lo - 1e-9) & (r <= r_hi + 1e-9)
    xy, r = xy[keep], r[keep]
    dev = signed_deviation_mm(gear, xy)
    lo, hi = gear.working_radii_mm
    working = (r >= lo) & (r <= hi)
    worst = float(np.abs(dev[working]).max()) if working.any() else float("nan")
    return Recut(gear=gear.name, tool=tool, xy_mm=xy, radius_mm=r, deviation_mm=dev,
                 working=working, worst_working_deviation_mm=worst)

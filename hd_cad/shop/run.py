"""The shop pack of a design: for every gear the shop makes, its cutter, the gear cut back
with it, the pin dimension and the inspection points (:func:`shop`; writes nothing)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

from hd_cad.design import Design
from hd_cad.shop.gears import FLEXSPLINE, ShopGear, shop_gears

#: The target of the re-cut deviation on the working flank (mm).
RECUT_TARGET_MM = 1.0e-3


@dataclass(frozen=True)
class GearPack:
    """One gear's shop data: the gear, its cutter (a hob rack for the flexspline, a shaper
    cutter of ``cutter_teeth`` teeth for an internal gear, with its interference check and
    the table of cutter sizes), the re-cut comparison, the pins and the inspection points."""

    gear: ShopGear = field(repr=False)
    tool: Any = field(repr=False)
    recut: Any = field(repr=False)
    pins: Any
    points: Any = field(repr=False)
    cutter_teeth: int | None = None
    cutter_check: Any = None
    cutter_table: tuple = field(default=(), repr=False)

    @property
    def name(self) -> str:
        return self.gear.name

    @property
    def tool_name(self) -> str:
        """The cutter's file stem: ``hob_rack`` or ``shaper_cutter``."""
        return "hob_rack" if self.gear.name == FLEXSPLINE else "shaper_cutter"

    @property
    def meets_target(self) -> bool:
        return self.recut.worst_working_deviation_mm <= RECUT_TARGET_MM


@dataclass(frozen=True)
class ShopResult:
    """The shop pack of ``design``: one :class:`GearPack` per gear, flexspline first."""

    design: Design = field(repr=False)
    gears: tuple[GearPack, ...]

    def gear(self, name: str) -> GearPack:
        return next(g for g in self.gears if g.name == name)

    @property
    def meets_target(self) -> bool:
        """Whether every re-cut stays within :data:`RECUT_TARGET_MM` on its working flank."""
        return all(g.meets_target for g in self.gears)


def _no_log(text: str) -> None:
    pass


def pin_warning(gear: ShopGear, pins, key: str) -> str | None:
    """A warning when the pin touches the flank outside the gear's working flank (a
    reading there says little about the flank that carries load), else None."""
    lo, hi = gear.working_radii_mm
    r = pins.contact_radius_mm
    if lo <= r <= hi:
        return None
    return (f"hd-cad shop: warning: {key} = {pins.pin_diameter_mm:g}: the pin touches the "
            f"{gear.label}'s flank at r = {r:.4f} mm, outside its working flank "
            f"r = {lo:.4f} to {hi:.4f} mm")


def shop(design: Design, *, points=None, log: Callable[[str], None] | None = None
         ) -> ShopResult:
    """The shop pack of ``design`` (``points``: its conjugate points, if solved).

    Raises :class:`~hd_cad.errors.DesignError` naming the key for a shaper cutter that
    would interfere (``shop.cutter_teeth``) and for a pin that does not rest on the flanks
    (``shop.*_pin_diameter_mm``), before any cutter is derived."""
    from hd_cad.model.profile import tooth_geometry
    from hd_cad.shop.hob import hob_rack, recut_flexspline
    from hd_cad.shop.inspection import flank_points
    from hd_cad.shop.pins import pin_dimension
    from hd_cad.shop.shaper import (cutter_table, default_cutter_teeth, recut_internal,
                                    require_safe_cutter, scan_teeth, shaper_cutter)

    log = log or _no_log
    tooth_geometry(design.gear, design.tooth)
    spec = design.shop
    log("hd-cad shop: the gears' flanks and working flanks, the pins, the cutters' sizes")
    gears = shop_gears(design, points)
    # the checks that can refuse the design first: the cutters' sizes and the pins
    pins, checks = {}, {}
    for g in gears:
        key, pin = spec.pin_for(g.name)
        pins[g.name] = pin_dimension(g, pin or None, key=key)
        warning = pin_warning(g, pins[g.name], key)
        if warning:
            log(warning)
        if g.internal:
            key, z_c = spec.cutter_teeth_for(g.name)
            z_c = z_c or default_cutter_teeth(g)
            checks[g.name] = (z_c, key, require_safe_cutter(g, z_c, key=key))
    packs = []
    for g in gears:
        pts = flank_points(g, spec.inspection_points, every_tooth=spec.inspection_every_tooth)
        if not g.internal:
            log(f"hd-cad shop: {g.label}: the hob's basic rack and the re-cut")
            rack = hob_rack(g)
            packs.append(GearPack(g, rack, recut_flexspline(g, rack), pins[g.name], pts))
            continue
        z_c, key, check = checks[g.name]
        log(f"hd-cad shop: {g.label}: the shaper cutter (z_c = {z_c}), the re-cut, and the "
            "tooth counts that neither interfere at the tip nor trim")
        cutter = shaper_cutter(g, z_c, key=key)
        packs.append(GearPack(g, cutter, recut_internal(g, cutter), pins[g.name], pts,
                              cutter_teeth=z_c, cutter_check=check,
                              cutter_table=cutter_table(g, scan_teeth(g))))
    return ShopResult(design=design, gears=tuple(packs))

"""The rigid gear's transverse section (internal, z2 teeth) from the conjugate branches
(pure numpy/scipy, no CAD kernel): :func:`rigid_gear_section` assembles it from

* :mod:`hd_cad.sections.rigid_flank`: the swept flank, the right flank of tooth space 0 (the
  boundary of the region the flexspline tooth sweeps; its kinematics in
  :mod:`hd_cad.sections.rigid_sweep`);
* :mod:`hd_cad.sections.rigid_outline`: the toothed loop (the flank with backlash, fitted as
  B-splines or biarcs, mirrored and repeated over the z2 spaces);
* :mod:`hd_cad.sections.rigid_blank`: the root circle, the outer diameter, the mounting holes
  and the outer chamfers.

The ring's sectors are in :mod:`hd_cad.sections.rigid_sectors`.

Frame 2 (docs/model.md section 3): origin on the gear axis, tooth space 0 centred on +Y2; the
rigid gear's material lies outside the toothed loop, its tooth spaces open towards the axis.
The toothed loop runs counter-clockwise; the section is the annulus between it and the
outer circle (two arcs), less the mounting holes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hd_cad.design import FLANK_KINDS, Design, RigidGearSpec  # noqa: F401  (re-exported)
from hd_cad.model.conjugate import ConjugatePoints
from hd_cad.sections.biarc import end_tangent, start_tangent
from hd_cad.sections.primitives import Arc, Circle, Loop, Primitive, Section
from hd_cad.sections.rigid_blank import gear_blank, pappus_chamfer_volume_mm3
from hd_cad.sections.rigid_flank import (
    CONJUGATE,
    TIP_PATH,
    FlankBoundary,
    flank_boundary,
)
from hd_cad.sections.rigid_outline import toothed_loop


@dataclass(frozen=True)
class RigidSection:
    """The rigid gear's section and how well its flanks hold the points.

    ``section``: outer circle (two arcs) with the toothed loop as its first hole and the
    mounting holes (circles) after it;
    ``worst_deviation_mm``: largest distance of a flank point (real conjugate, inserted and
    tip-path points, after the backlash rotation) from the fitted flank;
    ``worst_conjugate_deviation_mm`` / ``worst_tip_path_deviation_mm``: the same per kind;
    ``flank_points``: the right flank's points after backlash, tip circle to the top
    (``conjugate_points`` the conjugate ones among them); ``right_flank``: its primitives
    (the pieces, then the root wall); ``space_items``: the primitives of space 0 with the tip
    arc after it (the loop is these rotated by 2 pi k / z2); ``items_per_space``: their
    counts by kind; ``backlash_rad``: the rotation of each flank, backlash / (2 R2).
    """

    section: Section
    spec: RigidGearSpec
    worst_deviation_mm: float
    worst_conjugate_deviation_mm: float
    worst_tip_path_deviation_mm: float
    n_flank_points: int
    flank_points: np.ndarray = field(repr=False, compare=False)
    conjugate_points: np.ndarray = field(repr=False, compare=False)
    right_flank: tuple[Primitive, ...] = field(repr=False, compare=False)
    space_items: tuple[Primitive, ...] = field(repr=False, compare=False)
    items_per_space: dict[str, int]
    tip_radius_mm: float
    root_radius_mm: float
    outer_radius_mm: float
    backlash_rad: float
    boundary: FlankBoundary
    #: the mounting holes (also ``section.holes[1:]``) and the radius of their circle
    mounting_holes: tuple[Circle, ...] = ()
    mounting_radius_mm: float = 0.0

    @property
    def toothed_loop(self) -> Loop:
        return self.section.holes[0]

    @property
    def chamfer_volume_mm3(self) -> float:
        """Volume the two outer chamfers remove from the prism (Pappus, exact)."""
        return pappus_chamfer_volume_mm3(self.spec.chamfer_mm, self.outer_radius_mm)


def rigid_gear_section(design: Design, spec: RigidGearSpec | None = None,
                       points: ConjugatePoints | None = None) -> RigidSection:
    """The rigid gear's transverse section for ``design`` (``points``: a precomputed
    :func:`hd_cad.model.conjugate.solve` of the same design)."""
    spec = spec or design.rigid_gear
    spec.check()
    # the outside, the chamfer and the holes first (cheap: the root circle needs no solve)
    blank = gear_blank(design, spec)
    fb = swept_flank(design, spec, points)
    tl = toothed_loop(fb, spec, design.gear)
    r_out, holes = blank.outer_radius_mm, blank.mounting_holes
    outer = Loop((Arc((0.0, 0.0), r_out, 0.0, math.pi),
                  Arc((0.0, 0.0), r_out, math.pi, math.pi)))
    worst = tl.worst_deviation_mm
    return RigidSection(
        section=Section(outer, (tl.loop,) + holes), spec=spec,
        worst_deviation_mm=max(worst.values()), worst_conjugate_deviation_mm=worst[CONJUGATE],
        worst_tip_path_deviation_mm=worst[TIP_PATH], n_flank_points=len(tl.flank_points),
        flank_points=tl.flank_points, conjugate_points=tl.conjugate_points,
        right_flank=tl.right_flank, space_items=tl.space_items,
        items_per_space=Loop(tl.space_items).counts(),
        tip_radius_mm=fb.tip_radius_mm, root_radius_mm=fb.root_radius_mm,
        outer_radius_mm=r_out, backlash_rad=tl.backlash_rad, boundary=fb,
        mounting_holes=holes, mounting_radius_mm=blank.mounting_radius_mm)


def swept_flank(design: Design, spec: RigidGearSpec, points: ConjugatePoints | None = None
                ) -> FlankBoundary:
    """The flank boundary the rigid gear's spaces follow: the design's own
    (:func:`hd_cad.sections.rigid_flank.flank_boundary`, ``points`` its conjugate points),
    or, for a coning flexspline with ``coning_compensation = "rigid"``, the envelope of its
    stations' (:func:`hd_cad.sections.rigid_envelope.envelope_boundary`)."""
    from hd_cad.sections.coning import compensates, section_design, stations_mm
    if compensates(design) != "rigid":
        return flank_boundary(design, spec, points)
    from hd_cad.check.deformation import reference_z_mm
    from hd_cad.sections.rigid_envelope import envelope_boundary
    z_ref = reference_z_mm(design)          # that station is the design: reuse its points
    return envelope_boundary([flank_boundary(section_design(design, float(z)), spec,
                                             points if abs(z - z_ref) < 1e-9 else None)
                              for z in stations_mm(design)])


def flank_tangent_defects(rs: RigidSection) -> list[float]:
    """Sine of the tangent turn at each joint of the right flank (0 where G1)."""
    out = []
    for a, b in zip(rs.right_flank, rs.right_flank[1:]):
        ta, tb = end_tangent(a), start_tangent(b)
        out.append(float(abs(ta[0] * tb[1] - ta[1] * tb[0])))
    return out

"""Coning compensation: how a cup or hat flexspline meshes at every axial section (pure
numpy: the stations, the axial method's lowering, the record of a compensation; the axial
method's sizing by the 2D check is :mod:`hd_cad.check.compensation`).

A coning flexspline's section at the axial position z (mm; the ring's near face z = 0,
far face z = b) meets the wave generator with its own deformation coefficient k(z)
(:func:`hd_cad.check.deformation.section_coefficient`). A rigid gear made for the
reference section alone interferes towards both ends. ``[flexspline] coning_compensation``:

* ``"rigid"``: a straight rigid gear whose tooth spaces clear the swept region of every
  station: its flank is the outer envelope of the stations' flanks
  (:func:`hd_cad.sections.rigid_envelope.envelope_boundary`). The flexspline is unchanged.
* ``"axial"``: the rigid gear of the reference section; the flexspline tooth is lowered
  (:func:`radial_shift_mm`) and, where that is not enough, thinned along the face. At
  each station its half thickness on the pitch line x_p (the thickness ratio K) is the
  largest for which that section's least clearance over the cycle reaches the reference
  section's (the designed backlash), found by a bracketed secant on the 2D check. Between
  stations x_p and the lowering vary linearly with z, so every flank arc and line only
  translates: the flanks are ruled surfaces between exact station profiles, and each
  section between is again an exact DCA tooth.
* ``"none"``: the reference section's rigid gear and tooth.

Stations: ``compensation_stations`` evenly from 0 to b (0: 9 for "rigid", 3 for "axial"),
with the reference section added. Lengths in mm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from hd_cad.design import Design, ToothVariables

#: Default station counts per method when ``compensation_stations`` is 0.
DEFAULT_STATIONS = {"rigid": 9, "axial": 3}


def compensates(design: Design) -> str:
    """The compensation the design's sections get: "rigid", "axial" or "none" (a ring, a
    pancake, or ``check.coning = "none"``: nothing cones, nothing to compensate)."""
    from hd_cad.check.deformation import cones
    return design.flexspline.coning_compensation if cones(design) else "none"


def stations_mm(design: Design) -> np.ndarray:
    """The axial stations (mm, ascending) the compensation is designed at."""
    from hd_cad.check.deformation import reference_z_mm
    method = compensates(design)
    n = design.flexspline.compensation_stations or DEFAULT_STATIONS.get(method, 3)
    z = np.linspace(0.0, design.gear.face_width_mm, n)
    return np.unique(np.round(np.r_[z, reference_z_mm(design)], 12))


def K_from_half_thickness(module_mm: float, x_p_mm: float, K_definition: str) -> float:
    """The thickness ratio K whose half tooth thickness on the pitch line is ``x_p_mm``
    (inverse of :func:`hd_cad.model.profile.half_thickness_mm`)."""
    pitch = math.pi * module_mm
    if K_definition == "slot/tooth":
        return pitch / (2.0 * x_p_mm) - 1.0
    return 2.0 * x_p_mm / (pitch - 2.0 * x_p_mm)


def radial_shift_mm(design: Design, z_mm: float) -> float:
    """The axial method's radial shift of the tooth at ``z_mm`` (mm, + outwards):
    -|k(z) - k| m, the tooth lowered towards both ends of the face (the bore stays a
    cylinder). Beyond the reference section (k(z) > k) it takes back the section's extra
    radial deformation, so that on the major axis the tooth stands where the reference
    section's does; before it (k(z) < k) the section is pulled in less at the minor axis
    and its tip meets the rigid teeth where the tooth leaves the mesh, which lowering the
    tooth clears (thinning alone would take about a quarter of the tooth)."""
    from hd_cad.check.deformation import section_coefficient
    k = design.wave_generator.deformation_coefficient
    return -abs(section_coefficient(design, z_mm) - k) * design.gear.module_mm


def section_design(design: Design, z_mm: float, tooth: ToothVariables | None = None
                   ) -> Design:
    """The design as the axial section at ``z_mm`` alone sees it: a ring flexspline (no
    coning) with that section's deformation coefficient and ``tooth`` (default: the
    design's; the axial compensation's tooth there is
    :func:`hd_cad.check.compensation.tooth_at`)."""
    from hd_cad.check.deformation import section_coefficient
    k = section_coefficient(design, z_mm)
    return replace(design, tooth=tooth or design.tooth,
                   wave_generator=replace(design.wave_generator, deformation_coefficient=k),
                   flexspline=replace(design.flexspline, kind="ring"))


@dataclass(frozen=True)
class ConingCompensation:
    """The compensation of one design: ``method``; the stations ``z_mm`` with their
    deformation coefficients ``k`` and (axial) the tooth's half thickness on the pitch line
    ``x_p_mm``, thickness ratio ``K`` and lowering ``radial_shift_mm`` (mm, + outwards);
    ``target_clearance_mm``: the reference section's least clearance, which every axial
    station is sized to (None for the other methods); ``station_clearance_mm``: each
    station's least clearance as sized (axial)."""

    method: str
    z_mm: tuple[float, ...]
    k: tuple[float, ...]
    x_p_mm: tuple[float, ...]
    K: tuple[float, ...]
    reference_z_mm: float
    target_clearance_mm: float | None = None
    station_clearance_mm: tuple[float, ...] = ()
    radial_shift_mm: tuple[float, ...] = ()

    def half_thickness_at(self, z_mm: float) -> float:
        """x_p (mm) at ``z_mm``: linear between stations."""
        return float(np.interp(z_mm, self.z_mm, self.x_p_mm))

    def to_dict(self) -> dict:
        return {"method": self.method, "reference_z_mm": self.reference_z_mm,
                "target_clearance_mm": self.target_clearance_mm,
                "stations": [{"z_mm": z, "k": k, "half_thickness_mm": x, "K": K,
                              "radial_shift_mm": dy,
                              **({"least_clearance_mm": c} if c is not None else {})}
                             for z, k, x, K, dy, c in zip(
                                 self.z_mm, self.k, self.x_p_mm, self.K,
                                 self.radial_shift_mm or (0.0,) * len(self.z_mm),
                                 self.station_clearance_mm or (None,) * len(self.z_mm))]}


def max_lowering_mm(design: Design) -> float:
    """The most the axial compensation lowers the tooth on the face (mm, >= 0): at one of
    the faces z = 0 and b (no solve, so a cup's or hat's proportions can be checked at
    load). 0 without the axial compensation."""
    if compensates(design) != "axial":
        return 0.0
    return max(-radial_shift_mm(design, z) for z in (0.0, design.gear.face_width_mm))


__all__ = ["ConingCompensation", "DEFAULT_STATIONS", "K_from_half_thickness", "compensates",
           "max_lowering_mm", "radial_shift_mm", "section_design", "stations_mm"]

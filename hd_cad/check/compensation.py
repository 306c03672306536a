"""The axial coning compensation sized by the 2D check (numpy; :mod:`hd_cad.sections.coning`
holds the method's pure parts): at each station the tooth lowered by
:func:`~hd_cad.sections.coning.radial_shift_mm` and thinned until the section's least
clearance over the cycle reaches the reference section's.

    comp = compensation(design)          # ConingCompensation (cached per design)
    tooth = tooth_at(design, z_mm)       # the flexspline tooth of the section at z
    d2 = check_sections(design, rs)      # check_2d with each section's own tooth
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

from hd_cad.design import Design, ToothVariables
from hd_cad.errors import DesignError
from hd_cad.model.profile import half_thickness_mm, tooth_geometry
from hd_cad.sections.coning import (
    ConingCompensation,
    K_from_half_thickness,
    compensates,
    radial_shift_mm,
    section_design,
    stations_mm,
)

#: The axial method's tolerance on each station's least clearance (mm).
CLEARANCE_TOLERANCE_MM = 1e-5
MAX_SECANT_STEPS = 30


def tooth_at(design: Design, z_mm: float) -> ToothVariables:
    """The flexspline tooth at ``z_mm``: the design's, or (axial compensation) the design's
    with K giving the station-interpolated half thickness."""
    if compensates(design) != "axial":
        return design.tooth
    comp = compensation(design)
    K = K_from_half_thickness(design.gear.module_mm, comp.half_thickness_at(z_mm),
                              design.tooth.K_definition)
    return replace(design.tooth, K=K, radial_shift_mm=design.tooth.radial_shift_mm
                   + radial_shift_mm(design, z_mm))


def least_clearance_mm(design: Design, rigid_section, z_mm: float,
                       tooth: ToothVariables) -> float:
    """The least clearance (mm) over the check's angles of the section at ``z_mm`` with
    ``tooth`` against ``rigid_section`` (2D engine, one section)."""
    from hd_cad.check.engine2d import check_2d
    d = section_design(design, z_mm, tooth)
    return float(check_2d(d, rigid_section, n_sections=1, areas=False).clearance_mm.min())


def _size_station(design, rs, z, target, x_ref) -> tuple[float, float]:
    """(x_p, clearance) of the station at ``z``: the x_p <= x_ref whose least clearance is
    ``target`` within :data:`CLEARANCE_TOLERANCE_MM` (bracketed secant, Illinois)."""
    m, kdef = design.gear.module_mm, design.tooth.K_definition

    shift = radial_shift_mm(design, z)

    def clearance(x_p):
        tooth = replace(design.tooth, K=K_from_half_thickness(m, x_p, kdef),
                        radial_shift_mm=design.tooth.radial_shift_mm + shift)
        try:
            return least_clearance_mm(design, rs, z, tooth) - target
        except DesignError as err:
            raise DesignError(f"coning compensation (axial): the tooth thinned to a half "
                              f"thickness of {x_p:.6g} mm at z = {z:g} mm is no tooth: "
                              f"{err}") from err

    # the lowered tooth may lose its root land (a ring's root pitch shrinks with the
    # radius): then start from the thickest tooth that is one, thinned by doubling steps
    x0, thin = x_ref, 0.0
    while True:
        try:
            tooth_geometry(design.gear, replace(design.tooth, K=K_from_half_thickness(
                m, x0, kdef), radial_shift_mm=design.tooth.radial_shift_mm + shift))
            break
        except DesignError:
            thin = 2.0 * thin if thin else 1e-4
            if thin > 0.5 * x_ref:
                raise DesignError(f"coning compensation (axial): no tooth thickness at z = "
                                  f"{z:g} mm gives a tooth lowered by {-shift:.6g} mm") from None
            x0 = x_ref - thin
    a, fa = x0, clearance(x0)
    if fa >= -CLEARANCE_TOLERANCE_MM:
        return a, fa + target
    # thin until the clearance passes the target: steps extrapolated by the secant (at
    # least the deficit, at most twice the last step), then a bracketed secant
    step = 2.0 * -fa
    b, fb = a - step, clearance(a - step)
    while fb < 0.0:
        slope = (fb - fa) / (b - a)               # clearance per mm of thickness (< 0)
        grow = -fb / -slope * 1.2 if slope < 0.0 else 2.0 * step
        step = min(max(grow, -fb), 2.0 * step)
        a, fa = b, fb
        b, fb = a - step, clearance(a - step)
    side = 0
    for _ in range(MAX_SECANT_STEPS):
        if abs(fb) <= CLEARANCE_TOLERANCE_MM or abs(fa) <= CLEARANCE_TOLERANCE_MM:
            break
        c = b - fb * (b - a) / (fb - fa)
        fc = clearance(c)
        if (fc < 0.0) == (fa < 0.0):
            a, fa = c, fc
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            b, fb = c, fc
            if side == 1:
                fa *= 0.5
            side = 1
    # a point within the tolerance, else the bracket's side that keeps the target
    for x, f in ((b, fb), (a, fa)):
        if abs(f) <= CLEARANCE_TOLERANCE_MM:
            return x, f + target
    return (a, fa + target) if fa >= 0.0 else (b, fb + target)


@lru_cache(maxsize=16)
def compensation(design: Design) -> ConingCompensation:
    """The compensation of ``design`` (cached per design: designs are frozen).

    Raises:
        DesignError: the axial method finds no tooth thickness for a station.
    """
    from hd_cad.check.deformation import reference_z_mm, section_coefficient
    method = compensates(design)
    z = stations_mm(design)
    k = tuple(float(section_coefficient(design, float(v))) for v in z)
    m, kdef = design.gear.module_mm, design.tooth.K_definition
    x_ref = float(half_thickness_mm(m, design.tooth.K, kdef))
    z_ref = reference_z_mm(design)
    if method != "axial":
        return ConingCompensation(method=method, z_mm=tuple(map(float, z)), k=k,
                                  x_p_mm=(x_ref,) * len(z), K=(design.tooth.K,) * len(z),
                                  reference_z_mm=z_ref)
    from hd_cad.sections.rigid import rigid_gear_section
    rs = rigid_gear_section(design)
    target = least_clearance_mm(design, rs, z_ref, design.tooth)
    xs, cs = [], []
    for zi in z:
        if abs(zi - z_ref) < 1e-9:
            x, c = x_ref, target
        else:
            x, c = _size_station(design, rs, float(zi), target, x_ref)
        xs.append(float(x))
        cs.append(float(c))
    return ConingCompensation(
        method=method, z_mm=tuple(map(float, z)), k=k, x_p_mm=tuple(xs),
        K=tuple(K_from_half_thickness(m, x, kdef) for x in xs), reference_z_mm=z_ref,
        target_clearance_mm=target, station_clearance_mm=tuple(cs),
        radial_shift_mm=tuple(radial_shift_mm(design, float(v)) for v in z))


def ring_volume_mm3(design: Design) -> float:
    """The exact volume (mm^3) of the toothed ring from z = 0 to b whose section changes
    along the face (axial compensation): per gap between stations Simpson's rule on the
    exact sections' areas, exact where the flanks translate linearly in z (the area is
    then quadratic in z); the prism's area x b otherwise."""
    from hd_cad.sections.flexspline import ring_section

    def area(z: float) -> float:
        return ring_section(design.gear, tooth_geometry(design.gear, tooth_at(design, z))).area()

    if compensates(design) != "axial":
        return area(0.0) * design.gear.face_width_mm
    z = compensation(design).z_mm
    return float(sum((z1 - z0) / 6.0 * (area(z0) + 4.0 * area(0.5 * (z0 + z1)) + area(z1))
                     for z0, z1 in zip(z[:-1], z[1:])))


def section_teeth(design: Design):
    """What :func:`hd_cad.check.engine2d.check_2d` needs as ``teeth`` for ``design``: None
    (every section has the design's tooth) or :func:`tooth_at` bound to the design."""
    if compensates(design) != "axial":
        return None
    return lambda z_mm: tooth_at(design, z_mm)


def check_sections(design: Design, rigid_section, **options):
    """:func:`hd_cad.check.engine2d.check_2d` of ``design`` with each section's own tooth."""
    from hd_cad.check.engine2d import check_2d
    return check_2d(design, rigid_section, teeth=section_teeth(design), **options)


__all__ = ["CLEARANCE_TOLERANCE_MM", "check_sections", "compensation", "least_clearance_mm",
           "ring_volume_mm3", "section_teeth", "tooth_at"]

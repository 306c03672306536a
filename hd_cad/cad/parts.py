"""The drive's parts as build123d solids, from their geometry2d sections.

One generic builder, :func:`ring_solid`, turns a section (or the sectors of one) into a
prism of the face width; each part is that builder applied to its section:

    solid = flexspline_solid(design)                 # 20 glued sectors, checked, labelled
    solid = wave_generator_cam_solid(design)         # the cam (plug), B-spline outline
    solid = ring_solid(section, 15.0, name="part")   # any geometry2d Section(s)

Sectors (see :func:`hd_cad.flexspline_section.sector_sections`) are glued without merging
their coplanar end faces back into one face bounded by one huge wire: STEP readers import
such a solid several times faster. Lengths in mm.
"""

from __future__ import annotations

from collections.abc import Sequence

from build123d import Solid

from ..cam_section import cam_outline
from ..design import Design
from ..flexspline_section import ring_section, sector_sections
from ..geometry2d import Section
from ..profile import tooth_geometry
from . import kernel

#: Sectors of the flexspline ring by default (200 teeth -> 10 teeth, 80 edges per sector).
DEFAULT_SECTORS = 20


def ring_solid(sections: Section | Sequence[Section], width_mm: float, *,
               name: str = "part", check: bool = True) -> Solid:
    """The prism of a section (or the glued prisms of its sectors) from z = 0 to width_mm.

    Args:
        sections: one :class:`~hd_cad.geometry2d.Section`, or sectors that touch along
            whole edges and together make the part's section.
        width_mm: face width along +Z (mm).
        name: the part's name: the solid's ``label``, the product name in a STEP file,
            and the name in error messages.
        check: run the kernel's shape check (:func:`kernel.check_valid`).

    Returns:
        One build123d ``Solid`` labelled ``name``.

    Raises:
        CadError: a section is open or degenerate, the kernel failed, or the result is not
            one valid solid.
    """
    if isinstance(sections, Section):
        sections = [sections]
    sections = list(sections)
    if not sections:
        raise kernel.CadError(f"{name}: no section to build")
    if len(sections) == 1:
        shape = kernel.prism(kernel.face(sections[0], f"{name} section"), width_mm, name)
    else:
        try:    # the fast path: sectors sharing their cut edges, swept as one
            shape = kernel.glued_prism(kernel.faces(sections, name), width_mm, name)
        except kernel.SectorsDoNotCloseError:
            # sectors that touch but do not share whole edges: a boolean fuse (slow)
            prisms = [kernel.prism(kernel.face(s, f"{name} sector {i}"), width_mm, name)
                      for i, s in enumerate(sections)]
            shape = kernel.glue(prisms, name)
    if check:
        kernel.check_valid(shape, name)
    solid = Solid(shape)
    solid.label = name
    return solid


def flexspline_sections(design: Design, n_sectors: int = DEFAULT_SECTORS) -> list[Section]:
    """The flexspline ring section: the whole ring (``n_sectors=1``) or its sectors.

    Raises:
        NotAToothError: the design's six variables do not describe a tooth.
        CadError: ``n_sectors`` does not divide the tooth count.
    """
    g = tooth_geometry(design.gear, design.tooth)
    if n_sectors == 1:
        return [ring_section(design.gear, g)]
    try:
        return sector_sections(design.gear, g, n_sectors)
    except ValueError as err:
        raise kernel.CadError(f"flexspline: {err}") from err


def flexspline_solid(design: Design, n_sectors: int = DEFAULT_SECTORS, *,
                     check: bool = True) -> Solid:
    """The ring flexspline: the toothed ring and its wall, face width
    ``design.gear.face_width_mm``, axis +Z, from z = 0.

    Every flank is exact (two cylinders and a plane per flank, the top land and root as
    cylinders about the axis). The volume equals
    ``ring_section(...).area() * face_width_mm``.

    Args:
        design: the design (gear data and tooth variables are used).
        n_sectors: glued sectors (must divide ``z_flexspline``); 1 gives one prism.
        check: run the kernel's shape check.

    Raises:
        NotAToothError: the tooth variables do not describe a tooth.
        CadError: the kernel failed or the solid is not valid.
    """
    return ring_solid(flexspline_sections(design, n_sectors), design.gear.face_width_mm,
                      name="flexspline", check=check)


def wave_generator_cam_solid(design: Design, *, width_mm: float | None = None,
                             check: bool = True) -> Solid:
    """The wave generator's cam (plug): the section of
    :func:`hd_cad.cam_section.cam_outline` for the design's
    ``wave_generator.bearing_radial_thickness_mm``, four B-spline quarters, extruded by
    ``width_mm`` (default: the face width) along +Z from z = 0.

    Raises:
        HdCadError: the bearing leaves no cam. CadError: the kernel failed.
    """
    outline = cam_outline(design, design.wave_generator.bearing_radial_thickness_mm)
    width = design.gear.face_width_mm if width_mm is None else width_mm
    return ring_solid(outline.section, width, name="wave_generator_cam", check=check)


def rigid_gear_solid(design: Design, *, n_sectors: int = DEFAULT_SECTORS,
                     check: bool = True, section=None) -> Solid:
    """The internal rigid gear: its tooth spaces are the region the flexspline tooth sweeps
    (:func:`hd_cad.rigid_section.rigid_gear_section`, default ``RigidGearSpec``), glued
    from ``n_sectors`` sectors, face width ``design.gear.face_width_mm``, axis +Z from z = 0.

    ``section``: a :class:`~hd_cad.rigid_section.RigidSection` already computed for the
    design (saves solving the conjugate again).

    Raises:
        HdCadError: no usable conjugate flank. CadError: the kernel failed.
    """
    from ..rigid_section import rigid_gear_section
    from ..rigid_section import sector_sections as rigid_sectors

    rs = section if section is not None else rigid_gear_section(design)
    sections = [rs.section] if n_sectors == 1 else rigid_sectors(rs, n_sectors)
    return ring_solid(sections, design.gear.face_width_mm, name="rigid_gear", check=check)

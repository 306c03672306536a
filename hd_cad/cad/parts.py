"""The drive's parts as build123d solids, from their geometry2d sections.

One generic builder, :func:`ring_solid`, turns a section (or the sectors of one) into a
prism of the face width; each part is that builder applied to its section:

    solid = flexspline_solid(design)                 # 20 glued sectors, checked, labelled
    solid = wave_generator_cam_solid(design)         # the cam (plug), B-spline outline
    solid = ring_solid(section, 15.0, name="part")   # any geometry2d Section(s)

Sectors (see :func:`hd_cad.sections.flexspline.sector_sections`) are glued without merging
their coplanar end faces back into one face bounded by one huge wire: STEP readers import
such a solid several times faster. Lengths in mm.
"""

from __future__ import annotations

from collections.abc import Sequence

from build123d import Solid

from hd_cad.sections.cam import cam_outline
from hd_cad.design import Design
from hd_cad.sections.flexspline import ring_section, sector_sections
from hd_cad.sections.primitives import Section
from hd_cad.model.profile import tooth_geometry
from hd_cad.cad import inspect, kernel


def ring_solid(sections: Section | Sequence[Section], width_mm: float, *,
               name: str = "part", check: bool = True) -> Solid:
    """The prism of a section (or the glued prisms of its sectors) from z = 0 to width_mm.

    Args:
        sections: one :class:`~hd_cad.sections.primitives.Section`, or sectors that touch along
            whole edges and together make the part's section.
        width_mm: face width along +Z (mm).
        name: the part's name: the solid's ``label``, the product name in a STEP file,
            and the name in error messages.
        check: run the kernel's shape check (:func:`inspect.check_valid`).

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
        inspect.check_valid(shape, name)
    solid = Solid(shape)
    solid.label = name
    return solid


def flexspline_sections(design: Design, n_sectors: int | None = None) -> list[Section]:
    """The flexspline ring section: the whole ring (``n_sectors=1``) or its sectors
    (default: the design's count, :meth:`~hd_cad.design.FlexsplineSpec.sector_count`).

    Raises:
        NotAToothError: the design's six variables do not describe a tooth.
        CadError: ``n_sectors`` is not between 1 and the tooth count.
    """
    g = tooth_geometry(design.gear, design.tooth)
    if n_sectors is None:
        n_sectors = design.flexspline.sector_count(design.gear.z_flexspline)
    if n_sectors == 1:
        return [ring_section(design.gear, g)]
    try:
        return sector_sections(design.gear, g, n_sectors)
    except ValueError as err:
        raise kernel.CadError(f"flexspline: {err}") from err


def flexspline_solid(design: Design, n_sectors: int | None = None, *,
                     check: bool = True) -> Solid:
    """The flexspline of ``design.flexspline.kind``, axis +Z, its toothed ring from z = 0
    to z = ``design.gear.face_width_mm``.

    * ``"ring"``: the toothed ring and its wall; the volume equals
      ``ring_section(...).area() * face_width_mm``.
    * ``"cup"``: the same ring at the open end of a thin cylindrical wall closed by a
      diaphragm with a hub, a hub bore and bolt holes, all below z = 0
      (:mod:`hd_cad.cad.cup`, dimensions in :mod:`hd_cad.sections.cup`); the volume equals
      ``ring_section(...).area() * face_width_mm + cup_volume_mm3(design)``.

    Every flank is exact (two cylinders and a plane per flank, the top land and root as
    cylinders about the axis).

    Args:
        design: the design (gear data, tooth variables and the ``[flexspline]`` table).
        n_sectors: glued sectors of the ring (1 to ``z_flexspline``); 1 gives one
            prism; None takes the design's (:meth:`FlexsplineSpec.sector_count`).
        check: run the kernel's shape check.

    Raises:
        NotAToothError: the tooth variables do not describe a tooth.
        HdCadError: a cup proportion is out of range (the message names the key).
        CadError: the kernel failed or the solid is not valid.
    """
    from hd_cad.design import FLEXSPLINE_KINDS
    from hd_cad.errors import HdCadError

    kind = design.flexspline.kind
    if kind == "ring":
        return ring_solid(flexspline_sections(design, n_sectors), design.gear.face_width_mm,
                          name="flexspline", check=check)
    if kind != "cup":
        raise HdCadError(f"flexspline.kind = {kind!r}: must be one of {FLEXSPLINE_KINDS}")
    from hd_cad.sections.cup import cup_dimensions
    from hd_cad.cad.cup import cup_solid

    cup_dimensions(design)                 # bad proportions fail before any kernel work
    ring = ring_solid(flexspline_sections(design, n_sectors), design.gear.face_width_mm,
                      name="flexspline", check=False)
    shape = cup_solid(ring.wrapped, design, "flexspline")
    if check:
        inspect.check_valid(shape, "flexspline")
    solid = Solid(shape)
    solid.label = "flexspline"
    return solid


def wave_generator_cam_solid(design: Design, *, width_mm: float | None = None,
                             check: bool = True, outline=None) -> Solid:
    """The wave generator's cam (plug): the section of
    :func:`hd_cad.sections.cam.cam_outline` for the design's
    ``wave_generator.bearing_radial_thickness_mm``, four B-spline quarters, extruded by
    ``width_mm`` (default: the face width) along +Z from z = 0.

    Raises:
        HdCadError: the bearing leaves no cam. CadError: the kernel failed.
    """
    if outline is None:     # a CamOutline already computed for the design may be passed
        outline = cam_outline(design, design.wave_generator.bearing_radial_thickness_mm)
    width = design.gear.face_width_mm if width_mm is None else width_mm
    return ring_solid(outline.section, width, name="wave_generator_cam", check=check)


def rigid_gear_solid(design: Design, *, n_sectors: int | None = None,
                     check: bool = True, section=None) -> Solid:
    """The internal rigid gear: its tooth spaces are the region the flexspline tooth sweeps
    (:func:`hd_cad.sections.rigid.rigid_gear_section`, default ``RigidGearSpec``), glued
    from ``n_sectors`` sectors (default: about one per 10 spaces), face width
    ``design.gear.face_width_mm``, axis +Z from z = 0.

    ``section``: a :class:`~hd_cad.sections.rigid.RigidSection` already computed for the
    design (saves solving the conjugate again).

    The section's mounting holes go through; each sector holds its holes whole. Both outer
    circular edges (radius ``rs.outer_radius_mm`` at z = 0 and z = b) are then chamfered at
    45 degrees by ``rs.spec.chamfer_mm`` (``BRepFilletAPI_MakeChamfer``: one conical face
    per sector and end, the sectors' end faces stay separate;
    :func:`kernel.chamfer_circular_edges`), which removes exactly
    ``rs.chamfer_volume_mm3``: the volume is ``rs.section.area() * b - rs.chamfer_volume_mm3``.

    Raises:
        HdCadError: no usable conjugate flank, holes or chamfer that do not fit.
        CadError: the kernel failed.
    """
    from hd_cad.sections.primitives import Arc
    from hd_cad.sections.rigid import rigid_gear_section
    from hd_cad.sections.rigid_sectors import sector_sections as rigid_sectors

    from hd_cad.design import sectors_for

    rs = section if section is not None else rigid_gear_section(design)
    if n_sectors is None:
        n_sectors = sectors_for(design.gear.z_rigid)
    sections = [rs.section] if n_sectors == 1 else rigid_sectors(rs, n_sectors)
    c = rs.spec.chamfer_mm
    width = design.gear.face_width_mm
    solid = ring_solid(sections, width, name="rigid_gear", check=check and c == 0.0)
    if c == 0.0:
        return solid

    r_out = rs.outer_radius_mm
    # the outer circle's arcs (one per sector, two for the whole ring), at both ends
    expected = 2 * sum(isinstance(p, Arc) and p.radius == r_out and p.center == (0.0, 0.0)
                       for sec in sections for p in sec.outer.items)
    chamfered = kernel.chamfer_circular_edges(solid.wrapped, r_out, c, z_mm=(0.0, width),
                                              expected_edges=expected, what="rigid_gear")
    if check:
        inspect.check_valid(chamfered, "rigid_gear")
    out = Solid(chamfered)
    out.label = "rigid_gear"
    return out

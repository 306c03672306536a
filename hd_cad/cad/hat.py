"""The hat flexspline as one OpenCascade solid: the toothed ring glued onto the hat body.

Construction (see :mod:`hd_cad.sections.hat` for the dimensions), the cup's
(:mod:`hd_cad.cad.cup`) with another profile:

1. the toothed ring exactly as the ring kind (:func:`hd_cad.cad.parts.ring_solid`), from
   z = 0 to z = b;
2. the hat body (the wall and the outward flange): the (r, z) polygon of
   :func:`hd_cad.sections.hat.hat_profile` revolved a full turn about Z
   (:func:`hd_cad.cad.cup.revolved_profile`), minus the flange's bolt holes in one boolean
   cut (:func:`hd_cad.cad.cup.cut_axial_holes`);
3. one glue fuse of the two (:func:`hd_cad.cad.kernel.glue`: they touch only on the annulus
   r_b..r_b + w of the plane z = 0).

Kernel failures become :class:`~hd_cad.cad.kernel.CadError`. Lengths in mm.
"""

from __future__ import annotations

from OCP.TopoDS import TopoDS_Shape, TopoDS_Solid

from hd_cad.cad.cup import cut_axial_holes, revolved_profile
from hd_cad.cad.kernel import glue
from hd_cad.design import Design
from hd_cad.sections.hat import hat_dimensions, hat_profile


def hat_body_solid(design: Design, what: str = "flexspline hat") -> TopoDS_Solid:
    """The hat body without the teeth: the revolved profile minus the flange's bolt holes.

    Raises:
        HdCadError: a hat proportion is out of range (named). CadError: the kernel failed.
    """
    c = hat_dimensions(design)
    body = revolved_profile(hat_profile(design), what)
    return cut_axial_holes(body, c.bolt_hole_centres(), c.r_bolt_hole, c.z_outer, c.z_flange,
                           what)


def hat_solid(ring: TopoDS_Shape, design: Design, what: str = "flexspline") -> TopoDS_Solid:
    """The toothed ring (from z = 0 to the face width) glued onto the hat body: one solid.

    Raises:
        HdCadError: a hat proportion is out of range. CadError: the kernel failed.
    """
    body = hat_body_solid(design, f"{what} hat")
    return glue([ring, body], what)


__all__ = ["hat_body_solid", "hat_solid"]

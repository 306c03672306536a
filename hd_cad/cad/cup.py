"""The cup flexspline as one OpenCascade solid: the toothed ring glued onto the cup body.

Construction (see :mod:`hd_cad.sections.cup` for the dimensions):

1. the toothed ring exactly as the ring kind (:func:`hd_cad.cad.parts.ring_solid`: the
   sectors swept together, every flank exact), from z = 0 to z = b;
2. the cup body (tube, diaphragm, hub with its bore): the (r, z) polygon of
   :func:`hd_cad.sections.cup.cup_profile` as a planar face in the XZ plane, revolved a full
   turn about Z (``BRepPrimAPI_MakeRevol``), minus the bolt-hole cylinders in one boolean
   cut (all holes as tools of one ``BRepAlgoAPI_Cut``);
3. one glue fuse of the two (:func:`hd_cad.cad.kernel.glue`: they touch only on the annulus
   r_b..r_b + w of the plane z = 0, so the face/face intersections are skipped, and the
   sectors' end faces are not merged back into one face bounded by one huge wire).

The revolution (:func:`revolved_profile`) and the hole cut (:func:`cut_axial_holes`) serve
the hat flexspline too (:mod:`hd_cad.cad.hat`). Kernel failures become
:class:`~hd_cad.cad.kernel.CadError`. Lengths in mm.
"""

from __future__ import annotations

import math

from OCP.BRepAlgoAPI import BRepAlgoAPI_Cut
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakePolygon
from OCP.BRepPrimAPI import BRepPrimAPI_MakeCylinder, BRepPrimAPI_MakeRevol
from OCP.gp import gp_Ax1, gp_Ax2, gp_Dir, gp_Pnt
from OCP.TopoDS import TopoDS, TopoDS_Shape, TopoDS_Solid
from OCP.TopTools import TopTools_ListOfShape

from hd_cad.sections.cup import cup_dimensions, cup_profile
from hd_cad.design import Design
from hd_cad.cad.kernel import CadError, _done, glue, kernel_errors, solids

_Z = gp_Dir(0.0, 0.0, 1.0)


def revolved_profile(profile, what: str = "cup body") -> TopoDS_Solid:
    """The solid of revolution about Z of a closed (r, z) polygon, shape (n, 2), r > 0
    (the polygon is laid in the XZ plane, x = r, and turned a full revolution)."""
    with kernel_errors(what):
        poly = BRepBuilderAPI_MakePolygon()
        for r, z in profile:
            poly.Add(gp_Pnt(float(r), 0.0, float(z)))
        poly.Close()
        wire = _done(poly, f"{what} profile").Wire()
        f = _done(BRepBuilderAPI_MakeFace(wire, True), f"{what} profile face").Face()
        revol = BRepPrimAPI_MakeRevol(f, gp_Ax1(gp_Pnt(0.0, 0.0, 0.0), _Z), 2.0 * math.pi,
                                      True)
        revol.Build()
        found = solids(_done(revol, f"{what} revolution").Shape())
    if len(found) != 1:
        raise CadError(f"{what}: the revolution gave {len(found)} solids, not one")
    return found[0]


def _hole_tools(centres, radius: float, z_lo: float, z_hi: float) -> list[TopoDS_Shape]:
    """Axial cylinders of ``radius`` at the centres (x, y), each reaching 1 mm past both
    planes z_lo and z_hi of the plate they go through."""
    margin = 1.0
    height = z_hi - z_lo + 2.0 * margin
    out = []
    for x, y in centres:
        axis = gp_Ax2(gp_Pnt(float(x), float(y), z_lo - margin), _Z)
        out.append(BRepPrimAPI_MakeCylinder(axis, radius, height).Shape())
    return out


def cut_axial_holes(body: TopoDS_Solid, centres, radius: float, z_lo: float, z_hi: float,
                    what: str) -> TopoDS_Solid:
    """``body`` minus axial through holes of ``radius`` at the centres (x, y), shape
    (n, 2), through the plate z_lo..z_hi, in one boolean cut (every hole a tool of one
    ``BRepAlgoAPI_Cut``). No centres: ``body`` itself.

    Raises:
        CadError: the kernel failed or the cut did not leave one solid.
    """
    centres = list(centres)
    if not centres:
        return body
    with kernel_errors(f"{what} bolt holes"):
        args, tools = TopTools_ListOfShape(), TopTools_ListOfShape()
        args.Append(body)
        for t in _hole_tools(centres, radius, z_lo, z_hi):
            tools.Append(t)
        cut = BRepAlgoAPI_Cut()
        cut.SetArguments(args)
        cut.SetTools(tools)
        cut.SetRunParallel(True)
        cut.Build()
        if not cut.IsDone():
            raise CadError(f"{what}: cutting the {len(centres)} bolt holes failed in the "
                           "kernel")
        found = solids(cut.Shape())
    if len(found) != 1:
        raise CadError(f"{what}: the bolt holes left {len(found)} solids, not one")
    return TopoDS.Solid_s(found[0])


def cup_body_solid(design: Design, what: str = "flexspline cup") -> TopoDS_Solid:
    """The cup body without the teeth: the revolved profile minus the bolt holes.

    Raises:
        HdCadError: a cup proportion is out of range (named). CadError: the kernel failed.
    """
    c = cup_dimensions(design)
    body = revolved_profile(cup_profile(design), what)
    return cut_axial_holes(body, c.bolt_hole_centres(), c.r_bolt_hole, c.z_outer, c.z_hub,
                           what)


def cup_solid(ring: TopoDS_Shape, design: Design, what: str = "flexspline") -> TopoDS_Solid:
    """The toothed ring (from z = 0 to the face width) glued onto the cup body: one solid.

    Raises:
        HdCadError: a cup proportion is out of range. CadError: the kernel failed.
    """
    body = cup_body_solid(design, f"{what} cup")
    return glue([ring, body], what)


__all__ = ["cup_body_solid", "cup_solid", "cut_axial_holes", "revolved_profile"]

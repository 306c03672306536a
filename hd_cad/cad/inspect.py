"""Inspecting OpenCascade shapes: the kernel's validity check, volume and surface area
(accurate on B-spline prisms too, where OpenCascade's usual integration is not: see
:func:`volume`) and the kinds of a shape's faces. Building shapes is in
:mod:`hd_cad.cad.kernel`. Lengths in mm.
"""

from __future__ import annotations

from OCP.BRep import BRep_Builder, BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Surface
from OCP.BRepBuilderAPI import BRepBuilderAPI_NurbsConvert
from OCP.BRepCheck import BRepCheck_Analyzer
from OCP.BRepGProp import BRepGProp
from OCP.GeomAbs import GeomAbs_SurfaceType
from OCP.GProp import GProp_GProps
from OCP.TopAbs import (
    TopAbs_EDGE,
    TopAbs_FACE,
    TopAbs_SHELL,
    TopAbs_VERTEX,
    TopAbs_WIRE,
)
from OCP.TopExp import TopExp_Explorer
from OCP.TopoDS import TopoDS, TopoDS_Compound, TopoDS_Shape

from hd_cad.cad.kernel import CadError, kernel_errors, solids

#: Relative accuracy asked of the Gauss-Kronrod integration in :func:`volume`.
VOLUME_EPS = 1.0e-9


def check_valid(shape: TopoDS_Shape, what: str) -> None:
    """Raise :class:`CadError` naming ``what`` unless the kernel's shape check passes and
    the shape is one closed solid."""
    with kernel_errors(f"{what} check"):
        analyzer = BRepCheck_Analyzer(shape, True, True)   # geometry too; in parallel
        ok = analyzer.IsValid()
        n_solids = len(solids(shape))
        if not ok:
            bad = []
            for kind, name in ((TopAbs_FACE, "face"), (TopAbs_WIRE, "wire"),
                               (TopAbs_EDGE, "edge"), (TopAbs_VERTEX, "vertex")):
                n = 0
                exp = TopExp_Explorer(shape, kind)
                while exp.More():
                    n += not analyzer.IsValid(exp.Current())
                    exp.Next()
                if n:
                    bad.append(f"{n} {name}{'s' if n > 1 else ''}")
            detail = ", ".join(bad) or "the shape as a whole"
    if not ok:
        raise CadError(f"{what} is not a valid shape: the kernel's check (BRepCheck_Analyzer) "
                       f"fails on {detail} (a self-intersecting outline, a hole crossing the "
                       "boundary, or pieces that do not fit)")
    if n_solids != 1:
        raise CadError(f"{what} is {n_solids} solids, not one")
    exp = TopExp_Explorer(shape, TopAbs_SHELL)
    while exp.More():
        if not BRep_Tool.IsClosed_s(exp.Current()):
            raise CadError(f"{what} has an open shell")
        exp.Next()


def volume(shape: TopoDS_Shape, eps: float = VOLUME_EPS) -> float:
    """Volume (mm^3) enclosed by the shape's faces, by the kernel's Gauss-Kronrod
    integration (``BRepGProp.VolumePropertiesGK_s``, spans on) to relative error ``eps``.

    Not the usual ``BRepGProp.VolumeProperties_s``: on a prism face over a multi-span
    B-spline edge (a ``Geom_SurfaceOfLinearExtrusion``) its fixed Gauss rule integrates
    across the curve's knots as if the face were one polynomial piece, and its adaptive
    variant (``eps`` given) is fooled the same way: on the 202-tooth rigid gear (808
    B-spline flanks) they come out 0.1 % low (default) and 2 % to 9 % off (eps 1e-9 to
    1e-3), on a 9-span test prism 2.5e-6 to 3e-5 off, while exact arcs are right to
    1e-13. The Gauss-Kronrod integration subdivides where its error estimate asks for it
    and meets ``eps``: within 1e-10 of the exact section area times the width on the
    rigid gear, 1e-13 on the flexspline.

    Raises:
        CadError: the integration failed.
    """
    with kernel_errors("volume"):
        props = GProp_GProps()
        err = BRepGProp.VolumePropertiesGK_s(shape, props, float(eps), False, True)
        if err < 0.0:
            raise CadError("volume: the kernel's integration failed")
        return float(props.Mass())


#: Surfaces whose faces GProp integrates without splitting at their basis curve's knots.
_SWEPT = (GeomAbs_SurfaceType.GeomAbs_SurfaceOfExtrusion,
          GeomAbs_SurfaceType.GeomAbs_SurfaceOfRevolution)


def _span_aware_faces(shape: TopoDS_Shape) -> TopoDS_Compound:
    """The shape's faces, those on swept surfaces (a prism over a B-spline edge) converted
    to B-spline surfaces (``BRepBuilderAPI_NurbsConvert``), whose knots GProp honours."""
    builder = BRep_Builder()
    out = TopoDS_Compound()
    builder.MakeCompound(out)
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():
        f = TopoDS.Face_s(exp.Current())
        if BRepAdaptor_Surface(f).GetType() in _SWEPT:
            f = TopoDS.Face_s(BRepBuilderAPI_NurbsConvert(f, True).Shape())
        builder.Add(out, f)
        exp.Next()
    return out


def area(shape: TopoDS_Shape, eps: float = VOLUME_EPS) -> float:
    """Surface area (mm^2), to relative error ``eps``.

    ``BRepGProp.SurfaceProperties_s`` has no Gauss-Kronrod variant and shares the knot
    blindness described in :func:`volume` (a 9-span B-spline prism's area comes out
    2.4e-6 low by default, 2.8e-5 with eps = 1e-9), so faces on swept surfaces are first
    converted to B-spline surfaces, on which the adaptive integration is exact to rounding.
    """
    with kernel_errors("surface area"):
        props = GProp_GProps()
        BRepGProp.SurfaceProperties_s(_span_aware_faces(shape), props, float(eps))
        return float(props.Mass())


_SURFACE_NAMES = {
    GeomAbs_SurfaceType.GeomAbs_Plane: "plane",
    GeomAbs_SurfaceType.GeomAbs_Cylinder: "cylinder",
    GeomAbs_SurfaceType.GeomAbs_BSplineSurface: "bspline",
    GeomAbs_SurfaceType.GeomAbs_SurfaceOfExtrusion: "extrusion",
}


def face_kinds(shape: TopoDS_Shape) -> list[tuple[str, float | None, float | None]]:
    """Each face as ``(kind, radius_mm, normal_z)``.

    ``kind`` is ``plane``, ``cylinder``, ``bspline``, ``extrusion`` (a prism over a
    B-spline edge) or ``other``; ``radius_mm`` is a cylinder's radius; ``normal_z`` the z
    component of a plane's normal (0 for a tangent-line flank, +-1 for an end face).
    """
    out = []
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():
        s = BRepAdaptor_Surface(TopoDS.Face_s(exp.Current()))
        t = s.GetType()
        kind = _SURFACE_NAMES.get(t, "other")
        radius = s.Cylinder().Radius() if kind == "cylinder" else None
        nz = s.Plane().Axis().Direction().Z() if kind == "plane" else None
        out.append((kind, radius, nz))
        exp.Next()
    return out

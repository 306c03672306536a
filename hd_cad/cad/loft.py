"""A toothed ring whose section changes along the axis, as one OpenCascade solid: each sector
ruled between its exact sections at the axial stations (``BRepOffsetAPI_ThruSections``,
ruled), the sectors glued (:func:`hd_cad.cad.kernel.glue`; they share whole faces).

The sections at all stations must have the same primitives in the same order (an axial
coning compensation moves the tooth's arcs and lines without changing them:
:mod:`hd_cad.sections.coning`); edge i of one station is then ruled to edge i of the next.
Where edge i only translates between stations (the flanks), the ruled face is exactly the
swept arc or line; the top and root lands (arcs about the axis whose radius and angles
change) become ruled faces between exact arcs. Lengths in mm.
"""

from __future__ import annotations

from collections.abc import Sequence

from OCP.BRepBuilderAPI import BRepBuilderAPI_Transform
from OCP.BRepOffsetAPI import BRepOffsetAPI_ThruSections
from OCP.gp import gp_Trsf, gp_Vec
from OCP.TopoDS import TopoDS, TopoDS_Solid

from hd_cad.cad.kernel import CadError, _done, glue, kernel_errors, solids, wire
from hd_cad.sections.primitives import Section


def _wire_at(section: Section, z_mm: float, what: str):
    w = wire(section.outer, what)
    t = gp_Trsf()
    t.SetTranslation(gp_Vec(0.0, 0.0, float(z_mm)))
    return TopoDS.Wire_s(BRepBuilderAPI_Transform(w, t, True).Shape())


def ruled_sector(stations: Sequence[Section], z_mm: Sequence[float],
                 what: str = "sector") -> TopoDS_Solid:
    """One solid ruled through the outer loops of ``stations`` (one Section per z, holes
    not supported) placed at ``z_mm`` (ascending)."""
    if len(stations) != len(z_mm) or len(stations) < 2:
        raise CadError(f"{what}: needs one section per station and at least two stations")
    counts = {len(s.outer.items) for s in stations}
    if len(counts) != 1:
        raise CadError(f"{what}: the stations' sections have different edge counts {counts}")
    with kernel_errors(f"{what} loft"):
        ts = BRepOffsetAPI_ThruSections(True, True, 1.0e-7)
        ts.CheckCompatibility(False)
        for sec, z in zip(stations, z_mm):
            ts.AddWire(_wire_at(sec, z, what))
        ts.Build()
        shape = _done(ts, f"{what} loft").Shape()
    (one,) = solids(shape) or [None]
    if one is None:
        raise CadError(f"{what}: the loft is not one solid")
    return one


def ruled_ring(stations: Sequence[Sequence[Section]], z_mm: Sequence[float],
               name: str = "part") -> TopoDS_Solid:
    """The ring glued from sectors, each ruled through its sections: ``stations[i][k]`` is
    sector k's section at ``z_mm[i]``."""
    n = {len(s) for s in stations}
    if len(n) != 1:
        raise CadError(f"{name}: the stations have different sector counts {n}")
    parts = [ruled_sector([st[k] for st in stations], z_mm, f"{name} sector {k}")
             for k in range(n.pop())]
    # neighbouring sectors share whole faces (the radial cuts, ruled between the same lines)
    return glue(parts, name, whole_faces=True)


__all__ = ["ruled_ring", "ruled_sector"]

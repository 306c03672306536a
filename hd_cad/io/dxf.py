"""DXF drawings of the parts' transverse sections, from geometry2d (ezdxf, no CAD kernel).

Each primitive becomes one entity, exactly: a :class:`~hd_cad.sections.primitives.Line` a LINE, an
:class:`~hd_cad.sections.primitives.Arc` an ARC, a :class:`~hd_cad.sections.primitives.BSpline` a SPLINE
with the same control points, knots and degree, a :class:`~hd_cad.sections.primitives.Circle` a
CIRCLE, so wire-cutting and shaping controllers can take arcs and lines as G02/G03 and G01
moves. One layer per part; units millimetres ($INSUNITS = 4). The file is written to a
temporary file in the target folder and renamed at the end: whole or not at all.
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path

from hd_cad.errors import OutputError
from hd_cad.sections.primitives import (
    Arc,
    BSpline,
    Circle,
    Line,
    Loop,
    Primitive,
    Section,
)

#: DXF $INSUNITS code for millimetres.
INSUNITS_MM = 4
#: The entity types written, in the order of the counts returned.
ENTITY_TYPES: tuple[str, ...] = ("LINE", "ARC", "SPLINE", "CIRCLE")

_ACI = (1, 5, 3, 6, 4, 2)   # red, blue, green, magenta, cyan, yellow: one colour a layer


def arc_angles_deg(arc: Arc) -> tuple[float, float]:
    """DXF ARC start and end angles (degrees, in [0, 360)) of a geometry2d arc.

    A DXF arc always runs counter-clockwise from start to end, so a clockwise arc (negative
    sweep) is written from its end angle to its start angle: the same point set.
    """
    a, b = arc.theta0, arc.theta0 + arc.sweep
    if arc.sweep < 0.0:
        a, b = b, a
    return math.degrees(a) % 360.0, math.degrees(b) % 360.0


def _add(msp, p: Primitive | Circle, attribs: dict) -> str:
    if isinstance(p, Line):
        msp.add_line(p.start, p.end, dxfattribs=attribs)
        return "LINE"
    if isinstance(p, Arc):
        start, end = arc_angles_deg(p)
        msp.add_arc(p.center, p.radius, start, end, dxfattribs=attribs)
        return "ARC"
    if isinstance(p, BSpline):
        msp.add_open_spline([(float(x), float(y), 0.0) for x, y in p.control],
                            degree=int(p.degree), knots=[float(k) for k in p.knots],
                            dxfattribs=attribs)
        return "SPLINE"
    if isinstance(p, Circle):
        msp.add_circle(p.center, p.radius, dxfattribs=attribs)
        return "CIRCLE"
    raise TypeError(f"not a geometry2d primitive: {type(p).__name__}")


def _boundaries(section: Section) -> list[Primitive | Circle]:
    out: list[Primitive | Circle] = list(section.outer.items)
    for hole in section.holes:
        out.extend(hole.items if isinstance(hole, Loop) else (hole,))
    return out


def section_to_dxf(sections: Mapping[str, Section], path: str | os.PathLike[str]
                   ) -> dict[str, int]:
    """Write sections as a DXF (R2010), one layer per entry, and return the entity counts.

    Args:
        sections: layer name -> section, e.g. ``{"flexspline": ring_section(...)}``.
        path: the .dxf file to write.

    Returns:
        How many entities of each type were written: ``{"LINE": .., "ARC": .., "SPLINE": ..,
        "CIRCLE": ..}``.

    Raises:
        OutputError: the folder does not exist or the file cannot be written.
    """
    import ezdxf
    from ezdxf import units

    target = Path(path)
    if not target.parent.is_dir():
        raise OutputError(f"cannot write {target}: folder {target.parent} does not exist")
    doc = ezdxf.new("R2010", setup=False)
    doc.units = units.MM
    doc.header["$INSUNITS"] = INSUNITS_MM
    doc.header["$MEASUREMENT"] = 1          # metric
    msp = doc.modelspace()
    counts = dict.fromkeys(ENTITY_TYPES, 0)
    for i, (layer, section) in enumerate(sections.items()):
        doc.layers.add(layer, color=_ACI[i % len(_ACI)])
        attribs = {"layer": layer}
        for p in _boundaries(section):
            counts[_add(msp, p, attribs)] += 1
    try:
        fd, tmp_name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.",
                                        suffix=".part.dxf")
        os.close(fd)
    except OSError as err:
        raise OutputError(f"cannot write in {target.parent}: {err}") from err
    tmp = Path(tmp_name)
    try:
        doc.saveas(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except OSError as err:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise OutputError(f"cannot write {target}: {err}") from err
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    return counts

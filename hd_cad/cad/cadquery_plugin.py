"""The drive's parts for CadQuery: functions returning ``cq.Workplane``, and an opt-in plugin.

Importing this module changes nothing in CadQuery. The functions::

    import cadquery as cq
    from hd_cad.cad.cadquery_plugin import flexspline, register

    ring = flexspline(design).faces(">Z").workplane().hole(20)

and, after ``register()`` (CadQuery's plugin convention: a function taking ``self`` set
as a ``Workplane`` attribute), the same part as a method that places one part at each
point on the stack::

    register()
    drive = cq.Workplane("XY").hd_flexspline(design)

Both come from the one builder of :mod:`hd_cad.cad.parts` (build123d and CadQuery share
the OpenCascade kernel, so the solid is handed over as is).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import cadquery as cq

from hd_cad.design import Design
from hd_cad.cad.export import topods
from hd_cad.cad.parts import flexspline_solid, rigid_gear_solid, wave_generator_cam_solid

#: ``Workplane`` method name -> solid builder ``f(design, **options)``; :func:`register`
#: adds one method per entry.
PARTS: dict[str, Callable[..., Any]] = {
    "hd_flexspline": flexspline_solid,
    "hd_rigid_gear": rigid_gear_solid,
    "hd_wave_generator_cam": wave_generator_cam_solid,
}


def cq_solid(solid: Any) -> cq.Solid:
    """A CadQuery ``Solid`` around the same kernel shape as a build123d solid."""
    return cq.Solid(topods(solid))


def part_workplane(solid: Any, plane: str | cq.Plane = "XY") -> cq.Workplane:
    """A ``cq.Workplane`` on ``plane`` holding the solid (build123d, CadQuery or TopoDS)."""
    return cq.Workplane(plane).add(cq_solid(solid))


def flexspline(design: Design, **options: Any) -> cq.Workplane:
    """The flexspline (ring or cup, as the design says) as a workplane (``options`` as for
    :func:`~hd_cad.cad.parts.flexspline_solid`)."""
    return part_workplane(flexspline_solid(design, **options))


def rigid_gear(design: Design, **options: Any) -> cq.Workplane:
    """The rigid gear as a workplane (``options`` as for
    :func:`~hd_cad.cad.parts.rigid_gear_solid`)."""
    return part_workplane(rigid_gear_solid(design, **options))


def wave_generator_cam(design: Design, **options: Any) -> cq.Workplane:
    """The wave generator's cam as a workplane (``options`` as for
    :func:`~hd_cad.cad.parts.wave_generator_cam_solid`)."""
    return part_workplane(wave_generator_cam_solid(design, **options))


def _method(build: Callable[..., Any], method_name: str) -> Callable[..., cq.Workplane]:
    def method(self: cq.Workplane, design: Design, combine: bool | str = False,
               **options: Any) -> cq.Workplane:
        part = cq_solid(build(design, **options))
        # clean=False: CadQuery's clean() would merge the sectors' end faces back
        return self.eachpoint(lambda loc: part.moved(loc), True, combine, clean=False)

    method.__name__ = method_name
    method.__doc__ = (f"Place the part built by ``{build.__name__}(design, **options)`` at "
                      "each point on the stack (the workplane's origin if it is empty). "
                      "``combine``: as in ``Workplane.eachpoint`` (False keeps it separate, "
                      "True/'a' unions it with the context solid, 'cut'/'s' subtracts it).")
    return method


def register() -> list[str]:
    """Add the ``Workplane`` methods of :data:`PARTS` (e.g. ``hd_flexspline``) to CadQuery.

    Returns the method names added. Calling it again is harmless.
    """
    for name, build in PARTS.items():
        setattr(cq.Workplane, name, _method(build, name))
    return list(PARTS)


def unregister() -> None:
    """Remove the methods :func:`register` added."""
    for name in PARTS:
        if name in vars(cq.Workplane):
            delattr(cq.Workplane, name)


__all__ = ["PARTS", "cq_solid", "flexspline", "part_workplane", "register", "rigid_gear",
           "unregister",
           "wave_generator_cam"]

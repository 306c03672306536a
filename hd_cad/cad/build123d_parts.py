"""The drive's parts as build123d objects: ``BasePartObject`` subclasses.

They work inside a ``BuildPart`` context and in algebra mode, with build123d's usual
``rotation``, ``align`` and ``mode`` arguments::

    from build123d import BuildPart, Box, Mode
    from hd_cad.cad.build123d_parts import Flexspline

    with BuildPart() as drive:
        Flexspline(design)
        Box(10, 10, 40, mode=Mode.SUBTRACT)      # a keyway, say

    ring = Flexspline(design, rotation=(0, 0, 0.9)) - Box(10, 10, 40)   # algebra mode

Each part is :class:`DrivePart` with a solid builder ``build_solid(design, **options) ->
Solid`` (from :mod:`hd_cad.cad.parts`); adding the rigid gear or the cam is one class::

    class RigidGear(DrivePart):
        \"\"\"The internal 202-tooth rigid gear of ``design``.\"\"\"
        build_solid = staticmethod(rigid_gear_solid)

or ``RigidGear = drive_part("RigidGear", rigid_gear_solid, "The rigid gear.")``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

from build123d import Align, BasePartObject, BuildPart, Mode, RotationLike, Solid

from hd_cad.design import Design
from hd_cad.cad.parts import (
    dynamic_spline_solid,
    flexspline_solid,
    rigid_gear_solid,
    wave_generator_cam_solid,
)

SolidBuilder = Callable[..., Solid]


class DrivePart(BasePartObject):
    """A part of the drive built from a :class:`~hd_cad.design.Design`.

    Args:
        design: the design.
        rotation: angles (deg) to rotate about the X, Y and Z axes. Defaults to (0, 0, 0).
        align: align the MIN, CENTER or MAX of the part's bounding box to the origin, per
            axis. Defaults to None: the part as built (axis +Z, from z = 0).
        mode: how to combine with the ``BuildPart`` context. Defaults to ``Mode.ADD``.
        **options: passed to the solid builder (e.g. ``n_sectors`` for the flexspline).

    Raises:
        NotAToothError, CadError: the design does not give a valid solid.
    """

    _applies_to: ClassVar[list[str]] = [BuildPart._tag]
    #: ``build_solid(design, **options) -> Solid``: the part's builder.
    build_solid: ClassVar[SolidBuilder]

    def __init__(self, design: Design, rotation: RotationLike = (0, 0, 0),
                 align: Align | tuple[Align, Align, Align] | None = None,
                 mode: Mode = Mode.ADD, **options: Any):
        self.design = design
        solid = type(self).build_solid(design, **options)
        super().__init__(part=solid, rotation=rotation, align=align, mode=mode)


def drive_part(name: str, build_solid: SolidBuilder, doc: str) -> type[DrivePart]:
    """A :class:`DrivePart` subclass called ``name`` that builds with ``build_solid``."""
    return type(name, (DrivePart,), {"build_solid": staticmethod(build_solid),
                                     "__doc__": doc, "__module__": __name__,
                                     "__qualname__": name})


class Flexspline(DrivePart):
    """The flexspline of ``design``, ring or cup as its ``[flexspline]`` table says (200 exact
    DCA teeth, face width from the design, axis +Z from z = 0); ``n_sectors=...`` is passed to
    :func:`~hd_cad.cad.parts.flexspline_solid`. See :class:`DrivePart` for the arguments."""

    build_solid = staticmethod(flexspline_solid)


class WaveGeneratorCam(DrivePart):
    """The wave generator's cam (plug) of ``design``, outline from
    :func:`hd_cad.sections.cam.cam_outline`, major axis along +Y, axis +Z from z = 0;
    ``width_mm=...`` overrides the face width. See :class:`DrivePart` for the arguments."""

    build_solid = staticmethod(wave_generator_cam_solid)


class RigidGear(DrivePart):
    """The internal rigid gear of ``design`` (z2 tooth spaces swept by the flexspline tooth,
    B-spline flanks within 1 micron of the real conjugate points, axis +Z from z = 0);
    ``n_sectors=...`` is passed to :func:`~hd_cad.cad.parts.rigid_gear_solid`."""

    build_solid = staticmethod(rigid_gear_solid)


class DynamicSpline(DrivePart):
    """A pancake drive's dynamic spline (``[flexspline] kind = "pancake"``): the internal
    gear of z1 tooth spaces beside the rigid gear, on its axial range
    (:func:`hd_cad.drive.drive_meshes`); ``n_sectors=...`` is passed to
    :func:`~hd_cad.cad.parts.dynamic_spline_solid`."""

    build_solid = staticmethod(dynamic_spline_solid)


__all__ = ["DrivePart", "DynamicSpline", "Flexspline", "RigidGear", "WaveGeneratorCam",
           "drive_part"]

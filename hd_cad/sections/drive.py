"""The internal gears' transverse sections of a drive's meshes (:mod:`hd_cad.drive`): the
circular spline's and, for a pancake drive, the dynamic spline's (pure numpy/scipy)."""

from __future__ import annotations

from hd_cad.drive import GearMesh
from hd_cad.errors import DesignError
from hd_cad.sections.rigid import RigidSection, rigid_gear_section


def gear_section(mesh: GearMesh, points=None) -> RigidSection:
    """The internal gear's transverse section: :func:`hd_cad.sections.rigid.rigid_gear_section`
    of :attr:`GearMesh.part_design` (the mesh's design, ``z_rigid`` its tooth count, with
    the gear's own width), the same envelope method for both gears; ``points``: the mesh
    design's conjugate points if already solved. Errors name the gear's own table
    (``dynamic_spline.chamfer_mm = ...``)."""
    try:
        return rigid_gear_section(mesh.part_design, points=points)
    except DesignError as err:
        if mesh.table == "rigid_gear" or "rigid_gear." not in str(err):
            raise
        raise type(err)(str(err).replace("rigid_gear.", f"{mesh.table}.")) from err


__all__ = ["gear_section"]

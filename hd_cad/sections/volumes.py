"""The volume each part must have, computed without the kernel (pure: exact areas)."""

from __future__ import annotations

from hd_cad.design import Design


def expected_volume_mm3(design: Design, name: str, solid_section_area: float) -> float:
    """The volume (mm^3) of part ``name``: the transverse section's exact area (mm^2) times
    the face width, plus a cup's body or less the rigid gear's chamfers.

    The cup flexspline adds its body (tube, diaphragm and hub, less the hub bore and the
    bolt holes): :func:`hd_cad.sections.cup.cup_volume_mm3`. The rigid gear loses its two
    45-degree outer chamfers, exact by Pappus: :func:`chamfer_volume_mm3`."""
    volume = solid_section_area * design.gear.face_width_mm
    if name == "flexspline" and design.flexspline.kind == "cup":
        from hd_cad.sections.cup import cup_volume_mm3
        volume += cup_volume_mm3(design)
    if name == "rigid_gear":
        from hd_cad.sections.rigid_blank import chamfer_volume_mm3
        volume -= chamfer_volume_mm3(design)
    return volume

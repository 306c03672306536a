"""Build one design's parts in a fresh process (used by test_build_sweep.py).

    python tests/build_one.py DESIGN.toml

Prints one JSON line: {"status": "ok", volumes...} or {"status": "error", "stage": ...,
"message": ...} for an hd_cad error. Anything else (a traceback, a crash) is a bug.
"""

from __future__ import annotations

import json
import sys

from hd_cad.io.design_file import load_design
from hd_cad.errors import HdCadError


def main(path: str) -> None:
    stage = "loading"
    try:
        design = load_design(path)
        from hd_cad.cad import inspect
        from hd_cad.cad.parts import flexspline_solid, rigid_gear_solid, wave_generator_cam_solid
        from hd_cad.sections.volumes import expected_volume_mm3
        from hd_cad.sections.flexspline import ring_section
        from hd_cad.model.profile import tooth_geometry
        from hd_cad.sections.rigid import rigid_gear_section

        out = {"status": "ok"}
        stage = "flexspline"
        fs = flexspline_solid(design)
        area = ring_section(design.gear, tooth_geometry(design.gear, design.tooth)).area()
        out["flexspline"] = [inspect.volume(fs.wrapped),
                             expected_volume_mm3(design, "flexspline", area)]
        stage = "rigid gear"
        rs = rigid_gear_section(design)
        rg = rigid_gear_solid(design, section=rs)
        out["rigid_gear"] = [inspect.volume(rg.wrapped),
                             expected_volume_mm3(design, "rigid_gear", rs.section.area())]
        stage = "cam"
        cam = wave_generator_cam_solid(design)
        out["cam_valid"] = True
        inspect.check_valid(cam.wrapped, "cam")
    except HdCadError as err:
        out = {"status": "error", "stage": stage, "message": str(err)}
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1])

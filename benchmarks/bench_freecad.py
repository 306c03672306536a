"""Speed of the FreeCAD macro, headless: three STEP imports, the spreadsheet and the save.

    python benchmarks/bench_freecad.py [--design FILE] [--repeat N] [--out DIR]

Builds the parts once (``hd-cad build --formats step``, which writes the macro beside the STEP
files), then runs ``freecadcmd import_drive.FCMacro`` ``--repeat`` times and prints the wall
time of the whole FreeCAD process (start-up included) and what the macro reports per part.
The issue's target: the whole macro in <= 10 s.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hd_cad.cli.main import main as hd_cad
from hd_cad.io.design_file import default_design_path
from hd_cad.io.freecad_macro import FCSTD_NAME, MACRO_NAME

TARGET_S = 10.0
_PART = re.compile(r"hd_cad macro: (\w+) <- (\S+): .*\(([\d.]+) s\)")


def _env() -> dict[str, str]:
    """This environment without what would point FreeCAD's Python at ours."""
    return {k: v for k, v in os.environ.items()
            if k not in {"PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "HD_CAD_STEP_DIR"}}


def run_macro(exe: str, folder: Path) -> tuple[float, dict[str, float]]:
    """One headless run: (wall seconds, {object: read seconds as the macro reports})."""
    (folder / FCSTD_NAME).unlink(missing_ok=True)
    t0 = time.perf_counter()
    res = subprocess.run([exe, str(folder / MACRO_NAME)], cwd=folder.parent, env=_env(),
                         capture_output=True, text=True, timeout=300, check=False)
    wall = time.perf_counter() - t0
    if res.returncode != 0 or not (folder / FCSTD_NAME).is_file():
        sys.exit(f"the macro failed (exit {res.returncode}):\n{res.stdout[-2000:]}{res.stderr}")
    return wall, {m.group(1): float(m.group(3)) for m in _PART.finditer(res.stdout)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--design", default=str(default_design_path()))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", help="keep the parts and the document here (default: a temp dir)")
    args = ap.parse_args()
    exe = shutil.which("freecadcmd")
    if exe is None:
        sys.exit("freecadcmd not found: apt-get install -y --no-install-recommends freecad")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.out) if args.out else Path(tmp) / "drive"
        t0 = time.perf_counter()
        if hd_cad(["build", args.design, "--out", str(folder), "--formats", "step"]) != 0:
            sys.exit("hd-cad build failed")
        print(f"parts built and written as STEP with the macro in {time.perf_counter() - t0:.1f} s")
        sizes = {p.name: p.stat().st_size / 1e6 for p in sorted(folder.glob("*.step"))
                 if p.name != "assembly.step"}
        print("STEP files: " + ", ".join(f"{n} {s:.1f} MB" for n, s in sizes.items()))
        runs = [run_macro(exe, folder) for _ in range(max(1, args.repeat))]
        walls = [w for w, _ in runs]
        for name in runs[0][1]:
            reads = [r[name] for _, r in runs]
            print(f"  {name:14s} import {min(reads):.2f} s (STEP read and volume, "
                  f"min of {len(runs)} runs)")
        best, median = min(walls), statistics.median(walls)
        verdict = "within" if median <= TARGET_S else "OVER"
        print(f"freecadcmd {MACRO_NAME} (three imports, spreadsheet, save; start-up included): "
              f"min {best:.2f} s, median {median:.2f} s over {len(walls)} runs "
              f"-> {verdict} the {TARGET_S:.0f} s target")
        print(f"document: {(folder / FCSTD_NAME).stat().st_size / 1e6:.1f} MB")


if __name__ == "__main__":
    main()

"""Running FreeCAD's ``freecadcmd`` from the tests (tests/test_freecad_macro.py,
tests/test_pancake.py): skipped without it, a failure with HD_CAD_REQUIRE_FREECAD=1."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest


def freecadcmd() -> str:
    """The path of ``freecadcmd``; skips the test (fails it under HD_CAD_REQUIRE_FREECAD=1)
    when FreeCAD is not installed."""
    exe = shutil.which("freecadcmd")
    if exe is None:
        reason = ("freecadcmd not found: install FreeCAD, e.g. "
                  "`apt-get install -y --no-install-recommends freecad`")
        if os.environ.get("HD_CAD_REQUIRE_FREECAD") == "1":
            pytest.fail(reason + " (HD_CAD_REQUIRE_FREECAD=1 requires it)")
        pytest.skip(reason)
    return exe


def freecad_env(**extra: str) -> dict[str, str]:
    """This environment without what would point FreeCAD's own Python at ours."""
    env = {k: v for k, v in os.environ.items()
           if k not in {"PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "HD_CAD_STEP_DIR"}}
    env.update(extra)
    return env


def run_freecad(args: list[str], cwd: Path, timeout: float = 180.0,
                **env: str) -> subprocess.CompletedProcess:
    """``freecadcmd ARGS`` in ``cwd`` with :func:`freecad_env` plus ``env``."""
    return subprocess.run([freecadcmd(), *args], cwd=cwd, env=freecad_env(**env),
                          capture_output=True, text=True, timeout=timeout, check=False)

"""A seeded random sweep over the design bounds, each build in its own process with a
timeout (as cq_gears' stability tests do): every design builds valid solids of the right
volume or fails with an hd_cad error naming the cause; never a traceback or a hang."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hd_cad.io.design_file import design_to_toml
from hd_cad.design import VARIABLES, Design

pytest.importorskip("build123d")

N_DESIGNS = 50
TIMEOUT_S = 120
SCRIPT = Path(__file__).with_name("build_one.py")


def _designs():
    d = Design()
    bounds = np.array(d.optimizer.bounds.resolved(d.gear.module_mm))
    rng = np.random.default_rng(2026)
    X = bounds[:, 0] + (bounds[:, 1] - bounds[:, 0]) * rng.random((N_DESIGNS, len(VARIABLES)))
    return [d.with_tooth(d.tooth.with_vector(x)) for x in X]


@pytest.mark.parametrize("index", range(N_DESIGNS))
def test_random_design_builds_or_fails_cleanly(tmp_path, index):
    design = _designs()[index]
    path = tmp_path / "design.toml"
    path.write_text(design_to_toml(design))
    try:
        res = subprocess.run([sys.executable, str(SCRIPT), str(path)], capture_output=True,
                             text=True, timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        pytest.fail(f"timeout after {TIMEOUT_S} s for {design.tooth}")
    assert res.returncode == 0, f"crashed:\n{res.stderr[-3000:]}"
    out = json.loads(res.stdout.strip().splitlines()[-1])
    if out["status"] == "error":
        # a clear, one-line hd_cad error naming where it failed
        assert out["message"] and "\n" not in out["message"]
        return
    for part in ("flexspline", "rigid_gear"):
        volume, expected = out[part]
        assert volume == pytest.approx(expected, rel=1e-6), part
    assert out["cam_valid"]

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

pytestmark = pytest.mark.slow      # 50 builds in fresh processes: minutes

N_DESIGNS = 50
#: At least this many of the N_DESIGNS must build (the rest fail cleanly). The designs are
#: seeded, so the count is fixed: 29 of the 50 built when this was set; the other 21 are
#: teeth the bounds allow but the model refuses ("not a tooth", at the flexspline stage).
#: The margin of 2 leaves room for a deliberate tightening of a validity condition, while
#: a change that makes the builder refuse good designs, or refuse every design cleanly,
#: fails here instead of passing unnoticed.
MIN_BUILT = 27
TIMEOUT_S = 120
SCRIPT = Path(__file__).with_name("build_one.py")
#: index -> the subprocess's outcome, so the count test reuses the per-design builds
_OUTCOMES: dict[int, dict] = {}


def _designs():
    d = Design()
    bounds = np.array(d.optimizer.bounds.resolved(d.gear.module_mm))
    rng = np.random.default_rng(2026)
    X = bounds[:, 0] + (bounds[:, 1] - bounds[:, 0]) * rng.random((N_DESIGNS, len(VARIABLES)))
    return [d.with_tooth(d.tooth.with_vector(x)) for x in X]


def _outcome(index: int, folder: Path) -> dict:
    """Build design ``index`` in its own process (once per session): {"timeout": bool,
    "returncode", "stderr", "out": the JSON line or None}."""
    if index not in _OUTCOMES:
        path = folder / f"design_{index}.toml"
        path.write_text(design_to_toml(_designs()[index]))
        try:
            res = subprocess.run([sys.executable, str(SCRIPT), str(path)], capture_output=True,
                                 text=True, timeout=TIMEOUT_S, check=False)
        except subprocess.TimeoutExpired:
            _OUTCOMES[index] = {"timeout": True, "returncode": None, "stderr": "", "out": None}
        else:
            out = (json.loads(res.stdout.strip().splitlines()[-1])
                   if res.returncode == 0 else None)
            _OUTCOMES[index] = {"timeout": False, "returncode": res.returncode,
                                "stderr": res.stderr, "out": out}
    return _OUTCOMES[index]


@pytest.mark.parametrize("index", range(N_DESIGNS))
def test_random_design_builds_or_fails_cleanly(tmp_path, index):
    design = _designs()[index]
    res = _outcome(index, tmp_path)
    if res["timeout"]:
        pytest.fail(f"timeout after {TIMEOUT_S} s for {design.tooth}")
    assert res["returncode"] == 0, f"crashed:\n{res['stderr'][-3000:]}"
    out = res["out"]
    if out["status"] == "error":
        # a clear, one-line hd_cad error naming where it failed
        assert out["message"] and "\n" not in out["message"]
        return
    for part in ("flexspline", "rigid_gear"):
        volume, expected = out[part]
        assert volume == pytest.approx(expected, rel=1e-6), part
    assert out["cam_valid"]


def test_most_random_designs_build(tmp_path):
    """The sweep above passes when a design fails cleanly; this keeps it from passing when
    (nearly) every design does. Reuses the builds of the tests above when they ran."""
    outcomes = [_outcome(i, tmp_path) for i in range(N_DESIGNS)]
    built = [i for i, o in enumerate(outcomes) if o["out"] and o["out"]["status"] == "ok"]
    assert len(built) >= MIN_BUILT, \
        f"only {len(built)} of {N_DESIGNS} designs built (at least {MIN_BUILT} expected)"

"""Golden regression data (paper.json) of tests/test_golden.py; see regenerate.py for what
it holds and when to regenerate it. ``from golden import GOLDEN`` in a test reads it."""

from __future__ import annotations

import json
from pathlib import Path

#: paper.json's content.
GOLDEN: dict = json.loads(Path(__file__).with_name("paper.json").read_text())

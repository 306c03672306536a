"""Regenerate the report of the paper's case: the same as ``hd-cad run --out DIR``.

    python examples/paper_case.py [DIR]        # default DIR: paper_case_out

Evaluates the paper's point with this model, optimises with the paper's GA settings (seed 1),
runs the sensitivity study at the optimum and writes DIR/report.md with the plots.
"""

from __future__ import annotations

import sys

from hd_cad.cli.main import main

if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else "paper_case_out"
    sys.exit(main(["run", "--out", out, "--seed", "1"]))

"""``hd-cad shop``: the shop pack (cutters, re-cut comparison, inspection points, pins,
drawings): the design, one call of :func:`hd_cad.api.shop`, its writer
:func:`hd_cad.shop.write.write_shop` and the summary line.

Exit codes (through :func:`hd_cad.cli.main.main`): 0 written, 2 bad input (a cutter that
would interfere names ``shop.cutter_teeth``; nothing is written)."""

from __future__ import annotations

import sys
from pathlib import Path


def cmd_shop(args) -> int:
    from hd_cad import api
    from hd_cad.io.design_file import load_design
    from hd_cad.io.staging import staged_output
    from hd_cad.shop.write import summary_line, write_shop

    design = load_design(args.design)
    api.profile(design)
    say = lambda t: print(t, file=sys.stderr, flush=True)        # noqa: E731
    with staged_output(args.out) as stage:
        result = api.shop(design, log=say)
        # the file's name only: the files leave the machine, its folders stay
        write_shop(stage, result, design_label=Path(args.design).name)
    print(f"{summary_line(result)}; wrote {args.out}/shop.json, pins.csv and a folder per "
          "gear")
    return 0

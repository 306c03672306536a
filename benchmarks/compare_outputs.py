"""Compare two output folders of hd-cad (before and after a change) file by file.

    python benchmarks/compare_outputs.py BEFORE AFTER [--rel 1e-9]

Lists the files only one folder has; compares JSON numbers (to ``--rel``, keys that hold
timings, paths or versions ignored), CSV and TOML text exactly, STEP files without their
header (its timestamp and names), JUnit XML without its times, STL and FCMacro files with lines that carry paths or
times dropped, DXF files by their ENTITIES section, and PNG files by their pixels. Prints one line per file and exits 1 if any
differs.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path

#: JSON keys whose values are timings, machine facts or paths, not results.
VOLATILE = re.compile(r"(_s$|^wall_s$|seconds|^t_|_time|timestamp|version|per_angle|sha256|"
                      r"^bytes$)")
#: Keys whose text values name paths (a dict or number under them is still compared).
PATHS = re.compile(r"^(parts|source|design|out)$")


def _json_diff(a, b, rel: float, path: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            if VOLATILE.search(k) or (PATHS.match(k) and isinstance(a.get(k), str)):
                continue
            if k not in a or k not in b:
                out.append(f"{path}/{k}: only in {'after' if k in b else 'before'}")
            else:
                out += _json_diff(a[k], b[k], rel, f"{path}/{k}")
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} vs {len(b)} items"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in _json_diff(x, y, rel,
                                                                          f"{path}[{i}]")]
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) \
            and not isinstance(a, bool) and not isinstance(b, bool):
        if a == b or math.isclose(a, b, rel_tol=rel, abs_tol=1e-15):
            return []
        return [f"{path}: {a!r} vs {b!r}"]
    return [] if a == b else [f"{path}: {a!r} vs {b!r}"]


def _lines(path: Path, drop: re.Pattern | None = None) -> list[str]:
    text = path.read_text(encoding="utf-8", errors="replace").splitlines()
    return [line for line in text if drop is None or not drop.search(line)]


def _step_body(path: Path) -> list[str]:
    lines = _lines(path)
    start = next((i for i, line in enumerate(lines) if line.startswith("DATA;")), 0)
    return lines[start:]


def _dxf_entities(path: Path) -> list[str]:
    """The ENTITIES section's lines (the header holds creation times and GUIDs)."""
    lines = [x.strip() for x in _lines(path)]
    start = lines.index("ENTITIES") if "ENTITIES" in lines else 0
    end = lines.index("ENDSEC", start) if "ENDSEC" in lines[start:] else len(lines)
    return lines[start:end]


def _png_same(a: Path, b: Path) -> bool:
    import matplotlib.image as mpimg
    import numpy as np
    x, y = mpimg.imread(a), mpimg.imread(b)
    return x.shape == y.shape and bool(np.array_equal(x, y))


def compare(before: Path, after: Path, rel: float) -> list[tuple[str, str]]:
    """(file, verdict) for every file of either folder."""
    names = sorted({str(p.relative_to(before)) for p in before.rglob("*") if p.is_file()} |
                   {str(p.relative_to(after)) for p in after.rglob("*") if p.is_file()})
    out = []
    paths = re.compile(r"(/tmp/|/work/|\d{4}-\d\d-\d\dT|\bon \d{4}-|hd_cad \d+\.\d+)")
    for name in names:
        a, b = before / name, after / name
        if not a.exists() or not b.exists():
            out.append((name, f"only {'after' if b.exists() else 'before'}"))
            continue
        suffix = a.suffix.lower()
        if suffix == ".json":
            diffs = _json_diff(json.loads(a.read_text()), json.loads(b.read_text()), rel)
            out.append((name, "same" if not diffs else "differs: " + "; ".join(diffs[:4])))
        elif suffix == ".png":
            out.append((name, "same pixels" if _png_same(a, b) else "differs (pixels)"))
        elif suffix == ".dxf":
            same = _dxf_entities(a) == _dxf_entities(b)
            out.append((name, "same entities" if same else "differs (entities)"))
        elif suffix in (".step", ".stp"):
            out.append((name, "same body" if _step_body(a) == _step_body(b) else "differs"))
        elif suffix == ".xml":         # JUnit: the times differ from run to run
            strip = re.compile(r'\s(time|timestamp)="[^"]*"')
            same = [strip.sub("", x) for x in _lines(a)] == [strip.sub("", x) for x in _lines(b)]
            out.append((name, "same but times" if same else "differs"))
        else:
            same = _lines(a, paths) == _lines(b, paths)
            out.append((name, "same" if same else "differs"))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path)
    ap.add_argument("--rel", type=float, default=1e-9,
                    help="relative tolerance of JSON numbers (default 1e-9)")
    a = ap.parse_args()
    rows = compare(a.before, a.after, a.rel)
    for name, verdict in rows:
        print(f"{verdict:<14.200} {name}" if len(verdict) < 14 else f"{name}: {verdict}")
    bad = [r for r in rows if not r[1].startswith("same")]
    print(f"{len(rows) - len(bad)} of {len(rows)} files the same")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

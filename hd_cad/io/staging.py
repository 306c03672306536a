"""Writing a command's outputs whole or not at all.

Files are written into a hidden staging folder inside the output folder and moved out of
it only when the command has succeeded; on any error the staging folder is removed and the
output folder is left as it was, except that on bad input found late (a
:class:`~hd_cad.errors.HdCadError`) the files a command marked as complete with
:meth:`Staging.keep` land (``hd-cad run`` keeps the steps that finished before a later one
failed); an interruption or a crash leaves nothing.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from hd_cad.errors import HdCadError, OutputError


def json_safe(value):
    """JSON-safe: NaN and infinities become None, tuples lists, numpy scalars Python ones."""
    import numpy as np
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


class Staging:
    """A staging folder: write files by name, they land in the output folder on success."""

    def __init__(self, root: Path):
        self.root = root
        self.names: list[str] = []
        self.kept = 0

    def keep(self) -> None:
        """Mark every file written so far as complete: it lands even if the command fails
        later."""
        self.kept = len(self.names)

    def path(self, name: str) -> Path:
        """Where to write ``name`` (a relative path; subfolders are created)."""
        p = self.root / name
        p.parent.mkdir(parents=True, exist_ok=True)
        if name not in self.names:
            self.names.append(name)
        return p

    def write_text(self, name: str, text: str) -> None:
        self.path(name).write_text(text, encoding="utf-8")

    def write_json(self, name: str, data) -> None:
        self.write_text(name, json.dumps(data, indent=2, allow_nan=False) + "\n")

    def write_csv(self, name: str, header: list[str], rows) -> None:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(header)
        w.writerows(rows)
        self.write_text(name, buf.getvalue())

    def save_figure(self, name: str, fig, dpi: int = 150) -> None:
        fig.savefig(self.path(name), dpi=dpi)

    def sub(self, prefix: str) -> "Prefixed":
        """This staging folder seen through a subfolder ``prefix`` (e.g. ``"parts/"``)."""
        return Prefixed(self, prefix)


class Prefixed:
    """A staging folder seen through a subfolder prefix (``run``'s ``parts/``, ``check/``)."""

    def __init__(self, stage: Staging, prefix: str):
        self.stage, self.prefix = stage, prefix

    @property
    def root(self) -> Path:
        return self.stage.root / self.prefix

    def path(self, name: str) -> Path:
        return self.stage.path(self.prefix + name)

    def write_text(self, name: str, text: str) -> None:
        self.stage.write_text(self.prefix + name, text)

    def write_json(self, name: str, data) -> None:
        self.stage.write_json(self.prefix + name, data)

    def write_csv(self, name: str, header: list[str], rows) -> None:
        self.stage.write_csv(self.prefix + name, header, rows)

    def save_figure(self, name: str, fig, dpi: int = 150) -> None:
        self.stage.save_figure(self.prefix + name, fig, dpi=dpi)


def _check_out_dir(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {str(out)!r} exists and is not a folder")
    parent = out if out.exists() else next((p for p in out.parents if p.exists()), Path("."))
    if not parent.is_dir():
        raise OutputError(f"--out {str(out)!r}: {str(parent)!r} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"--out {str(out)!r}: cannot write in {str(parent)!r}")


@contextmanager
def staged_output(out_dir) -> Iterator[Staging]:
    """Stage the outputs of one command for ``out_dir``; commit them only on success."""
    out = Path(out_dir)
    _check_out_dir(out)
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".hd-cad-staging-", dir=out))
    except OSError as err:
        raise OutputError(f"--out {str(out)!r}: {err.strerror or err}") from err
    stage = Staging(tmp)
    try:
        try:
            yield stage
        except HdCadError:          # a late step's bad input: the finished steps land
            _commit(tmp, out, stage.names[:stage.kept])
            raise
        _commit(tmp, out, stage.names)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        if created and out.is_dir() and not any(out.iterdir()):
            out.rmdir()


def _commit(tmp: Path, out: Path, names: list[str]) -> None:
    for name in names:
        target = out / name
        target.parent.mkdir(parents=True, exist_ok=True)
        os.replace(tmp / name, target)

"""STEP and STL files of the parts, written whole or not at all; STEP read-back.

Every writer writes to a temporary file in the target folder and renames it onto the
target at the end, so a failed or interrupted export leaves no partial file (and an old
file of the same name untouched). Shapes may be build123d shapes, CadQuery shapes or
workplanes, or raw ``TopoDS_Shape``. Lengths in mm.
"""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

# kernel first: it imports build123d with its unused extras deferred (a faster start)
from hd_cad.cad.kernel import CadError, kernel_errors, solids  # isort: skip

from build123d import Compound, Shape, Solid, Unit
from build123d import export_step as _b3d_export_step
from OCP.BRepMesh import BRepMesh_IncrementalMesh
from OCP.BRepTools import BRepTools
from OCP.IFSelect import IFSelect_ReturnStatus
from OCP.STEPControl import STEPControl_Reader
from OCP.StlAPI import StlAPI_Writer
from OCP.TopoDS import TopoDS_Shape

from hd_cad.errors import OutputError

#: Default chord tolerance of the STL meshes (mm).
STL_TOLERANCE_MM = 0.01
#: Default angular deflection of the STL meshes (rad). Loose on purpose: on the flanks'
#: sub-millimetre arcs a tight angular limit, not the chord tolerance, would set the mesh.
STL_ANGULAR_TOLERANCE_RAD = 0.5


def topods(shape: Any) -> TopoDS_Shape:
    """The ``TopoDS_Shape`` behind a build123d/CadQuery shape or a CadQuery workplane."""
    if isinstance(shape, TopoDS_Shape):
        return shape
    vals = getattr(shape, "vals", None)
    if callable(vals):                                   # cq.Workplane
        items = [v for v in vals() if hasattr(v, "wrapped")]
        if len(items) != 1:
            raise CadError(f"a workplane to export must hold one shape, it holds {len(items)}")
        return items[0].wrapped
    wrapped = getattr(shape, "wrapped", None)
    if isinstance(wrapped, TopoDS_Shape):
        return wrapped
    raise CadError(f"not a CAD shape: {type(shape).__name__}")


def _b3d(shape: Any, name: str) -> Shape:
    """A build123d shape labelled ``name`` around the same TopoDS shape."""
    raw = topods(shape)
    found = solids(raw)
    out = Solid(found[0]) if len(found) == 1 and raw.ShapeType() == found[0].ShapeType() \
        else Compound(raw)
    out.label = name
    return out


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A temporary path in ``path``'s folder, renamed onto ``path`` if the block succeeds
    and removed otherwise.

    Raises:
        OutputError: the folder does not exist or the file cannot be written.
    """
    target = Path(path)
    folder = target.parent
    if not folder.is_dir():
        raise OutputError(f"cannot write {target}: folder {folder} does not exist")
    try:
        fd, tmp_name = tempfile.mkstemp(dir=folder, prefix=f".{target.name}.",
                                        suffix=".part" + target.suffix)
    except OSError as err:
        raise OutputError(f"cannot write in {folder}: {err}") from err
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        if not tmp.is_file() or tmp.stat().st_size == 0:
            raise OutputError(f"writing {target} produced no data")
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


#: The header entity OpenCascade writes, replaced by :func:`_stamp_description`.
_FILE_DESCRIPTION = re.compile(rb"FILE_DESCRIPTION\s*\((?:[^;']|'(?:[^']|'')*')*\)\s*;")


def _step_string(text: str) -> str:
    """``text`` as a STEP (ISO 10303-21) string literal: printable ASCII, quotes doubled."""
    clean = "".join(c if " " <= c <= "~" else "?" for c in text)
    return "'" + clean.replace("\\", "\\\\").replace("'", "''") + "'"


def _stamp_description(path: Path, description: Sequence[str]) -> None:
    """Replace the header's FILE_DESCRIPTION with ``description`` (one string per line);
    nothing happens if the header has no FILE_DESCRIPTION."""
    data = path.read_bytes()
    end = data.find(b"ENDSEC;")
    match = _FILE_DESCRIPTION.search(data, 0, end if end > 0 else 4096)
    if match is None:
        return
    entity = ("FILE_DESCRIPTION((" + ",\n  ".join(map(_step_string, description))
              + "),'2;1');").encode("ascii")
    path.write_bytes(data[:match.start()] + entity + data[match.end():])


def _write_step(shape: Shape, path: str | os.PathLike[str], what: str,
                write_pcurves: bool, description: Sequence[str] | None = None) -> Path:
    with atomic_path(path) as tmp, kernel_errors(f"STEP export of {what}"):
        _b3d_export_step(shape, tmp, unit=Unit.MM, write_pcurves=write_pcurves)
        if description:
            _stamp_description(tmp, description)
    return Path(path)


def export_step(shape: Any, path: str | os.PathLike[str], name: str, *,
                write_pcurves: bool = False, description: Sequence[str] | None = None
                ) -> Path:
    """Write one part as STEP (AP214, millimetres) with ``name`` as its product name.

    Args:
        write_pcurves: also write each edge's parameter-space curves on its faces. Off by
            default: readers rebuild them (for these planes, cylinders and extrusions
            they are exact lines), and the files are then smaller and faster to write
            and read (``benchmarks/bench_cad.py`` measures it).
        description: lines for the header's FILE_DESCRIPTION instead of OpenCascade's
            ``'Open CASCADE Model'`` (``hd-cad build`` writes what the part was built
            from: the design's SHA-256, see :mod:`hd_cad.io.provenance`).

    Raises:
        OutputError: the file cannot be written. CadError: the kernel failed.
    """
    return _write_step(_b3d(shape, name), path, name, write_pcurves, description)


def export_assembly_step(parts: Mapping[str, Any], path: str | os.PathLike[str],
                         name: str = "harmonic_drive", *, write_pcurves: bool = False,
                         description: Sequence[str] | None = None) -> Path:
    """Write several parts as one STEP assembly, each a named component.

    The parts are placed as built: every part of the drive is built about the Z axis from
    z = 0, so they sit coaxially. ``description``: as for :func:`export_step`.
    """
    if not parts:
        raise CadError("an assembly needs at least one part")
    children = [_b3d(shape, part_name) for part_name, shape in parts.items()]
    assembly = Compound(children=children, label=name)
    return _write_step(assembly, path, name, write_pcurves, description)


def step_description(path: str | os.PathLike[str]) -> list[str]:
    """The strings of a STEP file's FILE_DESCRIPTION (read from the header's text)."""
    with open(path, "rb") as handle:
        head = handle.read(16384)
    match = _FILE_DESCRIPTION.search(head)
    if match is None:
        return []
    inner = match.group(0).decode("ascii", "replace")
    inner = inner[inner.index("((") + 2:inner.rindex("),")]
    return [m.replace("''", "'") for m in re.findall(r"'((?:[^']|'')*)'", inner)]


def export_stl(shape: Any, path: str | os.PathLike[str],
               tolerance_mm: float = STL_TOLERANCE_MM,
               angular_tolerance_rad: float = STL_ANGULAR_TOLERANCE_RAD, *,
               ascii_format: bool = False) -> Path:
    """Write the shape's mesh as STL, at an ABSOLUTE chord tolerance in mm.

    The mesh is made fresh: any mesh cached on the shape (from an earlier export at
    another tolerance) is removed first, since OpenCascade would otherwise reuse it.

    Args:
        tolerance_mm: largest distance (mm) between the surface and its mesh
            (absolute, not relative to the edge sizes).
        angular_tolerance_rad: largest angle between the normals of neighbouring mesh
            elements (rad); the default is loose so that the chord tolerance governs.

    Raises:
        ValueError: a tolerance is not positive. OutputError / CadError: writing failed.
    """
    if not tolerance_mm > 0.0 or not angular_tolerance_rad > 0.0:
        raise ValueError(f"STL tolerances must be > 0, got {tolerance_mm!r} mm, "
                         f"{angular_tolerance_rad!r} rad")
    raw = topods(shape)
    with atomic_path(path) as tmp, kernel_errors(f"STL export to {Path(path).name}"):
        BRepTools.Clean_s(raw)
        # the constructor meshes (a second Perform() would only walk the faces again)
        mesh = BRepMesh_IncrementalMesh(raw, float(tolerance_mm), False,
                                        float(angular_tolerance_rad), True)
        if not mesh.IsDone():
            raise CadError(f"meshing for {Path(path).name} failed")
        writer = StlAPI_Writer()
        writer.ASCIIMode = bool(ascii_format)
        if not writer.Write(raw, os.fspath(tmp)):
            raise OutputError(f"cannot write {path}")
    return Path(path)


def import_step(path: str | os.PathLike[str]) -> Shape:
    """Read a STEP file: a build123d ``Solid`` if it holds one solid, else a ``Compound``.

    Raises:
        CadError: the file is missing or unreadable, or holds no shape.
    """
    p = Path(path)
    if not p.is_file():
        raise CadError(f"no STEP file at {p}")
    with kernel_errors(f"STEP import of {p.name}"):
        reader = STEPControl_Reader()
        if reader.ReadFile(os.fspath(p)) != IFSelect_ReturnStatus.IFSelect_RetDone:
            raise CadError(f"{p} is not a readable STEP file")
        if reader.TransferRoots() == 0:
            raise CadError(f"{p} holds no shape")
        shape = reader.OneShape()
    found = solids(shape)
    if len(found) == 1:
        return Solid(found[0])
    return Compound(shape)


_PRODUCT = re.compile(r"PRODUCT\s*\(\s*'((?:[^']|'')*)'")


def step_product_names(path: str | os.PathLike[str]) -> list[str]:
    """The PRODUCT names in a STEP file, in file order (read from the text)."""
    text = Path(path).read_text(errors="replace")
    return [m.group(1).replace("''", "'") for m in _PRODUCT.finditer(text)]

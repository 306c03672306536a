"""Where the packaged templates (design files, the FreeCAD macro) are."""

from __future__ import annotations

from importlib.resources import files
from importlib.resources.abc import Traversable
from pathlib import Path


def templates_dir() -> Traversable:
    """The templates: the package ``hd_cad.templates`` of an installed wheel (the
    repository's top-level ``templates/``, mapped by ``package-dir``); when hd_cad is
    imported from a source checkout, that top-level folder itself."""
    try:
        return files("hd_cad.templates")
    except ModuleNotFoundError:
        source = Path(__file__).resolve().parents[2] / "templates"
        if source.is_dir():
            return source
        raise

"""Error classes. The CLI maps every :class:`HdCadError` to exit code 2."""

from __future__ import annotations


class HdCadError(Exception):
    """Base of hd_cad's own errors: bad input a user can act on."""


class DesignFileError(HdCadError):
    """A design file is unreadable, or a key is missing, unknown, mistyped or out of range."""


class NotAToothError(HdCadError):
    """The six variables do not describe a tooth (model.md section 2)."""


class ConjugateError(HdCadError):
    """The meshing equation gave no usable conjugate branches for the objective."""


class OutputError(HdCadError):
    """An output folder or file cannot be written."""

"""Error classes and the CLI's exit codes.

Every :class:`HdCadError` is bad input a user can act on: the CLI prints it on one line and
exits with :data:`EXIT_BAD_INPUT`. Anything else is a fault of hd_cad's or of the machine.
"""

from __future__ import annotations

#: Exit codes of ``hd-cad`` (the README's table lists them).
EXIT_OK = 0
#: The interference check found interference (``check``, ``run``): the only verdict code.
EXIT_INTERFERENCE = 1
#: Bad input: a design file, a value or an option (one line naming the file and key).
EXIT_BAD_INPUT = 2
#: An unexpected internal error: a bug; the traceback goes to a log file (or ``--debug``).
EXIT_INTERNAL = 3
#: The machine ran out of memory (or another resource) during the run.
EXIT_RESOURCES = 4
#: Interrupted by Ctrl-C (SIGINT) and by SIGTERM: 128 + the signal number, as shells report.
EXIT_SIGINT = 130
EXIT_SIGTERM = 143


class HdCadError(Exception):
    """Base of hd_cad's own errors: bad input a user can act on."""


class DesignFileError(HdCadError):
    """A design file is unreadable, or a key is missing, unknown, mistyped or out of range."""


class DesignError(HdCadError):
    """The design's values, each valid on its own, make no usable drive (the message names
    the design table or key; the CLI adds the file)."""


class NotAToothError(DesignError):
    """The six variables do not describe a tooth (a validity condition of the profile fails)."""


class ConjugateError(DesignError):
    """The meshing equation gave no usable conjugate branches for the objective."""


class OptionError(HdCadError):
    """A command-line option's value is unusable (the message names the option)."""


class OutputError(OptionError):
    """An output folder or file cannot be written."""


class ResourceLimitError(DesignError):
    """A run would need more memory than the machine has (estimated before it starts)."""

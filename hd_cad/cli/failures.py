"""How a command ends: its exit code and one line on stderr for every kind of failure.

A CI gate reads exit code 1 as "interference found", so nothing else may end with 1: bad
input is 2, an internal error 3 (the traceback is written to a log file, or printed with
``--debug``), running out of memory 4, Ctrl-C 130 and SIGTERM 143. Each failure unwinds the
command, so its staging folder is removed and ``--out`` is left as it was.
"""

from __future__ import annotations

import datetime
import os
import signal
import sys
import tempfile
import traceback
from contextlib import contextmanager
from typing import Callable, Iterator

from hd_cad.errors import (EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_RESOURCES, EXIT_SIGINT,
                      EXIT_SIGTERM, DesignError, HdCadError)


class Terminated(BaseException):
    """Raised in the main thread when the process receives SIGTERM."""


def _raise_terminated(signum, frame) -> None:
    raise Terminated()


@contextmanager
def sigterm_unwinds() -> Iterator[None]:
    """Turn SIGTERM into :class:`Terminated` while the block runs (main thread only)."""
    try:
        previous = signal.signal(signal.SIGTERM, _raise_terminated)
    except ValueError:                 # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def located(err: HdCadError, design_source: str) -> str:
    """The error's message, led by the design file when the design is at fault and the
    message does not name the file yet."""
    text = " ".join(str(err).split())          # one line
    if isinstance(err, DesignError) and design_source and design_source not in text:
        return f"{design_source}: {text}"
    return text


def write_traceback_log(command: str) -> str:
    """Write the current exception's traceback to a new log file; returns its path."""
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    fd, path = tempfile.mkstemp(prefix=f"hd-cad-{command}-{stamp}-", suffix=".log")
    with os.fdopen(fd, "w", encoding="utf-8") as handle:
        handle.write(f"hd-cad {command}: {' '.join(sys.argv)}\n")
        traceback.print_exc(file=handle)
    return path


def run_guarded(command: str, body: Callable[[], int], *, design_source: str = "",
                debug: bool = False) -> int:
    """Run one command's ``body`` and map every way it can end to an exit code."""
    say = lambda text: print(f"hd-cad {command}: {text}", file=sys.stderr, flush=True)  # noqa: E731
    try:
        with sigterm_unwinds():
            return body()
    except HdCadError as err:
        say(f"error: {located(err, design_source)}")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        say("interrupted; no output written")
        return EXIT_SIGINT
    except Terminated:
        say("terminated (SIGTERM); no output written")
        return EXIT_SIGTERM
    except MemoryError:
        where = _report_traceback(command, debug)
        say(f"out of memory; no output written; use fewer angles, sections or samples "
            f"({where})")
        return EXIT_RESOURCES
    except Exception as err:                                  # a bug, not a verdict
        where = _report_traceback(command, debug)
        name = type(err).__name__
        message = " ".join(str(err).split())[:200]
        say(f"internal error: {name}: {message}; no output written ({where}; please report "
            "it)")
        return EXIT_INTERNAL


def _report_traceback(command: str, debug: bool) -> str:
    if debug:
        traceback.print_exc(file=sys.stderr)
        return "traceback above"
    try:
        return f"traceback in {write_traceback_log(command)}"
    except OSError:
        return "rerun with --debug for the traceback"

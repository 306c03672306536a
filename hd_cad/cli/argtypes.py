"""argparse types that name the problem: integers and numbers with a lower limit."""

from __future__ import annotations

import argparse
import os


def int_at_least(low: int, high: int | None = None):
    """An integer >= ``low`` (and <= ``high`` when given)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be >= {low}, got {value}")
        if high is not None and value > high:
            raise argparse.ArgumentTypeError(f"must be <= {high}, got {value}")
        return value
    return parse


def number_above(low: float, inclusive: bool):
    """A finite number > ``low`` (or >= when ``inclusive``)."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not (value >= low if inclusive else value > low) or value == float("inf"):
            raise argparse.ArgumentTypeError(f"must be {'>=' if inclusive else '>'} {low:g}, "
                                             f"got {text}")
        return value
    return parse


def workers_count(text: str) -> int:
    """A process count from 1 to the machine's cores (more only slows the run down)."""
    value = int_at_least(1)(text)
    cores = os.cpu_count() or 1
    if value > cores:
        raise argparse.ArgumentTypeError(f"must be at most this machine's {cores} cores, "
                                         f"got {value}")
    return value

"""Argument types shared by the commands' parsers."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable


def positive_int(text: str) -> int:
    """An integer >= 1 (``--jobs``); argparse reports anything else."""
    n = int(text)
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {n}")
    return n


def finite_number(kind: type, low: float | None = None,
                  strict: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite number of ``kind`` (float or int), at least ``low`` (or
    above it, ``strict``). argparse turns the ValueError into ``argument --X: invalid
    value`` and exit 2 before anything runs."""
    bound = "" if low is None else f" {'>' if strict else '>='} {low:g}"

    def parse(text: str) -> float:
        value = kind(text)
        if not math.isfinite(value) or (low is not None and (value <= low if strict
                                                             else value < low)):
            raise argparse.ArgumentTypeError(f"{text!r} is not a finite number{bound}")
        return value

    parse.__name__ = kind.__name__  # argparse names the type in its message
    return parse

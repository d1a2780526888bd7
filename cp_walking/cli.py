"""Command line entry point ``cp-walking`` (placeholder wiring, filled by later modules)."""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    print("cp-walking: not wired yet", file=sys.stderr)
    return 1

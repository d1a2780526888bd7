"""The error of a command's input, :class:`CommandError`, and :func:`blame`, which names the
culprit in it; ``cp_walking.app.cli.main`` turns either (any :class:`CpWalkingError`) into one
line ``cp-walking COMMAND: message`` and exit code 2. A module of its own so that the command
modules (which ``cli`` imports) raise it without importing ``cli``."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from cp_walking.core.errors import CpWalkingError


class CommandError(CpWalkingError, ValueError):
    """An input of a command is unusable; the message names it (exit code 2,
    ``cp_walking.app.cli.main``)."""


@contextmanager
def blame(culprit: str, *kinds: type[Exception]) -> Iterator[None]:
    """Re-raise an error of ``kinds`` as a :class:`CommandError` ``culprit: message``
    (``bad plan P: ...``); other exceptions pass unchanged."""
    try:
        yield
    except kinds as exc:
        raise CommandError(f"{culprit}: {exc}") from exc

"""Progress lines on stderr (one per NLP solve, one per bisection step), and the switch that
silences them (``designer --quiet``; :func:`quiet` in Python). They are also off when the
``designer`` logger is set above INFO (what ``--quiet`` does to every other message)."""

from __future__ import annotations

import contextvars
import logging
import sys
from contextlib import contextmanager

_QUIET: contextvars.ContextVar[bool] = contextvars.ContextVar("designer_quiet", default=False)


@contextmanager
def quiet(on: bool = True):
    """Silence (or, with ``on=False``, restore) the progress lines within the block."""
    token = _QUIET.set(on)
    try:
        yield
    finally:
        _QUIET.reset(token)


def say(line: str) -> None:
    """One progress line on stderr, unless silenced."""
    if not _QUIET.get() and logging.getLogger("designer").isEnabledFor(logging.INFO):
        print(line, file=sys.stderr, flush=True)

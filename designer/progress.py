"""Progress lines on stderr (one per NLP solve, one per bisection step), and the switch that
silences them (``designer --quiet``; :func:`quiet` in Python). They are also off when the
``designer`` logger is set above INFO (what ``--quiet`` does to every other message)."""

from __future__ import annotations

import contextvars
import logging
import math
import sys
import time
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


class Meter:
    """Progress of a long piece of work with the time left: a line at most every ``every`` s,
    from the rate so far (``"  simulation: 41% (1640000/4000000 steps), about 2 min left"``).

    Work estimated (designer.mission.limits.check_work) to take less than ``after`` s shows
    nothing: most commands are short and need no meter.

    what : str, the work's name; total : its amount; unit : what is counted
    estimate : float, s, the estimate made before the work started
    """

    def __init__(self, what: str, total: float, unit: str, estimate: float, *, after: float = 10.0,
                 every: float = 2.0, clock=time.monotonic):
        self.what, self.total, self.unit, self.every, self.clock = what, total, unit, every, clock
        self.on = estimate > after
        self.start = self.last = clock()
        if self.on:
            say(f"  {what}: {total:.4g} {unit}, about {duration(estimate)} (estimated)")

    def update(self, done: float) -> None:
        """Say how far the work is, with the time left, unless said less than ``every`` s ago."""
        now = self.clock()
        if not self.on or now - self.last < self.every or not done:
            return
        self.last = now
        left = (now - self.start) * (self.total - done) / done
        say(f"  {self.what}: {100 * done / self.total:.0f}% ({done:.6g}/{self.total:.6g} {self.unit}), "
            f"about {duration(left)} left")


def duration(seconds: float) -> str:
    """A duration for a message: ``"40 s"``, ``"12 min"``, ``"3.2 h"``, ``"41 days"``."""
    if not math.isfinite(seconds):
        return "without end"
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    if seconds < 2 * 86400:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.3g} days"

"""Progress lines on stderr (one per NLP solve, one per bisection step), and the switch that
silences them (``designer --quiet``; :func:`quiet` in Python). They are also off when the
``designer`` logger is set above INFO (what ``--quiet`` does to every other message).

Nothing long is silent for more than :data:`HEARTBEAT` s: a :class:`Meter` says how far a counted
piece of work is, with the time left; a :func:`stage` (a simulation, a map, the figures) says when
it starts and, from a background thread, how long it has run whenever no line was said for
:data:`HEARTBEAT` s; a long IPOPT solve says its iterations (designer.planning.optimise.stall).
"""

from __future__ import annotations

import contextvars
import logging
import math
import sys
import threading
import time
from contextlib import contextmanager

_QUIET: contextvars.ContextVar[bool] = contextvars.ContextVar("designer_quiet", default=False)

#: Seconds without a progress line after which a :func:`stage` says it is still at work (the
#: promise is 5 s of silence at most; the thread looks four times per period).
HEARTBEAT = 4.0

#: When the last progress line was said (time.monotonic, s): the heartbeats' reference. One per
#: process, as stderr is.
_LAST_SAID = [time.monotonic()]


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
        _LAST_SAID[0] = time.monotonic()


def since_said() -> float:
    """Seconds since the last progress line (or since the module was loaded)."""
    return time.monotonic() - _LAST_SAID[0]


@contextmanager
def stage(what: str, every: float = HEARTBEAT):
    """Say that ``what`` starts, then, while the block runs, ``"  what: still at work, 12 s so
    far"`` whenever no progress line was said for ``every`` s (from a daemon thread that runs in
    the caller's context, so :func:`quiet` holds in it too). Not for blocks that fork processes.
    """
    say(f"{what} …")
    done, start = threading.Event(), time.monotonic()

    def beat():
        while not done.wait(every / 4):
            if since_said() >= every:
                say(f"  {what}: still at work, {duration(time.monotonic() - start)} so far")

    thread = threading.Thread(target=contextvars.copy_context().run, args=(beat,), daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()


class Meter:
    """Progress of a long piece of work with the time left: a line at most every ``every`` s,
    from the rate so far (``"  simulation: 41% (1640000/4000000 steps), about 2 min left"``).

    Work estimated (designer.mission.limits.check_work) to take less than ``after`` s shows
    nothing: most commands are short and need no meter.

    what : str, the work's name; total : its amount; unit : what is counted
    estimate : float, s, the estimate made before the work started
    """

    def __init__(self, what: str, total: float, unit: str, estimate: float, *, after: float = HEARTBEAT,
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

"""Ctrl-C that native code cannot swallow.

CasADi/IPOPT runs Python's signal handlers during a solve and may discard the ``KeyboardInterrupt``
they raise, so the solve ends as if nothing had happened. :func:`install` puts in a handler that
also records the interrupt; :func:`check`, called after each native solve, raises it again.
"""

from __future__ import annotations

import signal
import threading

_received = False


def _handler(signum, frame) -> None:
    global _received
    _received = True
    raise KeyboardInterrupt


def install() -> None:
    """Record every Ctrl-C from now on (main thread only; elsewhere Python's default stays)."""
    global _received
    _received = False
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _handler)


def check() -> None:
    """Raise ``KeyboardInterrupt`` if a Ctrl-C arrived since :func:`install`, even one swallowed."""
    if _received:
        raise KeyboardInterrupt

"""Ctrl-C and SIGTERM during a solve: seen even where a C library swallows them.

Python runs a signal's handler between bytecodes, so a Ctrl-C during an Ipopt or CVODES call
is handled when CasADi next checks for signals (or calls back into Python), and its
``KeyboardInterrupt`` is caught there: Ipopt returns ``NonIpopt_Exception_Thrown`` and an
integrator raises a ``RuntimeError``, and the solve would go on with its next attempt.

:func:`watch_interrupts` wraps the handlers of SIGINT and SIGTERM (those that raise
``KeyboardInterrupt``: Python's default for SIGINT, the command line's for SIGTERM) so that the
:class:`Interrupt` it yields remembers the signal. The solve checks it after every Ipopt call
(:meth:`Interrupt.check`), the solvers' iteration callback stops Ipopt when it is set, and
the command line turns an error raised after it into exit 130.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

WATCHED = (signal.SIGINT, signal.SIGTERM)
"""The signals whose ``KeyboardInterrupt`` is remembered."""


@dataclass
class Interrupt:
    """Whether an interrupt was asked for; set by a signal or by a caller (another thread).

    Attributes
    ----------
    requested : True once a watched signal raised ``KeyboardInterrupt`` (or a caller set it).
    """

    requested: bool = False

    def check(self) -> None:
        """Raise ``KeyboardInterrupt`` if an interrupt was asked for."""
        if self.requested:
            raise KeyboardInterrupt


class _Handler:
    """A signal handler that calls the one it replaced and remembers its KeyboardInterrupt."""

    def __init__(self, interrupt: Interrupt, previous: Callable[[int, Any], Any]) -> None:
        self.interrupt, self.previous = interrupt, previous

    def __call__(self, signum: int, frame: Any) -> None:
        try:
            self.previous(signum, frame)
        except KeyboardInterrupt:
            self.interrupt.requested = True
            raise


@contextmanager
def watch_interrupts(interrupt: Interrupt | None = None) -> Iterator[Interrupt]:
    """Remember, for the duration, a SIGINT or SIGTERM that raises ``KeyboardInterrupt``.

    Yields ``interrupt``, or without one the :class:`Interrupt` of an outer watch (so that
    a command and the solves it runs share one), or a new one. Outside the main thread (where
    Python runs no signal handlers) nothing is installed: the interrupt is set only by a caller.
    """
    if interrupt is None:
        interrupt = _watching()
        if interrupt is not None:
            yield interrupt
            return
        interrupt = Interrupt()
    if threading.current_thread() is not threading.main_thread():
        yield interrupt
        return
    replaced = {}
    for signum in WATCHED:
        previous = signal.getsignal(signum)
        if callable(previous):
            replaced[signum] = previous
            signal.signal(signum, _Handler(interrupt, previous))
    try:
        yield interrupt
    finally:
        for signum, previous in replaced.items():
            signal.signal(signum, previous)


def _watching() -> Interrupt | None:
    """The interrupt of the watch installed now, if any."""
    for signum in WATCHED:
        handler = signal.getsignal(signum)
        if isinstance(handler, _Handler):
            return handler.interrupt
    return None

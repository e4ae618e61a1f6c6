"""SIGTERM handled like Ctrl-C: a run (or a sweep) that is told to stop keeps what it computed.

``timeout``, a batch scheduler's time limit, ``docker stop`` and ``kill`` send SIGTERM, whose
default action ends the process at once (exit status 143), losing everything not yet written.
Inside :func:`sigterm_as_interrupt` SIGTERM raises :class:`Terminated`, a
:class:`KeyboardInterrupt`, so it takes the path of Ctrl-C: the run ends as ``interrupted`` and
its results are written. Signal handlers can only be installed from the main thread; elsewhere
(a worker thread) the context manager changes nothing.

::

    with sigterm_as_interrupt():
        result = run_model(scenario)      # SIGTERM -> status "interrupted"
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["Terminated", "sigterm_as_interrupt"]


class Terminated(KeyboardInterrupt):
    """SIGTERM received inside :func:`sigterm_as_interrupt` (taken as a Ctrl-C)."""


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated(f"received {signal.Signals(signum).name}")


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """While inside, SIGTERM raises :class:`Terminated`; the previous handler is restored on
    leaving. Nested uses and calls from other threads than the main one are no-ops."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGTERM)
    if previous is _raise_terminated:
        yield
        return
    signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)

"""Ctrl-C during an IDAS call: stop at once, never retry it as a solver failure.

CasADi evaluates Python signal handlers while IDAS runs, and reports an exception raised
there as a failure of the residual ("res failed: KeyboardInterrupt"); Python's default
handler is not reached at all. `interruptible` installs a handler that records the
interrupt and raises, and `reraise_interrupt` turns such a solver error back into
KeyboardInterrupt, so the command stops within a second and keeps what is complete.
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager

_interrupted = threading.Event()


def _handler(signum, frame):
    _interrupted.set()
    raise KeyboardInterrupt


@contextmanager
def interruptible():
    """Within the block, Ctrl-C (SIGINT) and SIGTERM stop IDAS calls (main thread only; nests).

    A process that ignores SIGINT is left as it is: a sweep's pool worker, whose parent
    handles Ctrl-C and ends the workers with SIGTERM (which must kill them quietly, not
    raise a KeyboardInterrupt in them), or a background job started with Ctrl-C ignored.
    """
    main = threading.current_thread() is threading.main_thread()
    if not main or signal.getsignal(signal.SIGINT) in (_handler, signal.SIG_IGN):
        yield
        return
    _interrupted.clear()
    previous = {s: signal.signal(s, _handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def reraise_interrupt(err: BaseException) -> None:
    """Raise KeyboardInterrupt if the solver error ``err`` is an interrupt in disguise."""
    if _interrupted.is_set() or "KeyboardInterrupt" in str(err):
        raise KeyboardInterrupt from err

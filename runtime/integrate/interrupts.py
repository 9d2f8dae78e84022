"""Ctrl-C during an IDAS call: stop at once, never retry it as a solver failure.

CasADi evaluates Python signal handlers while IDAS runs, and reports an exception raised
there as a failure of the residual ("res failed: KeyboardInterrupt"); Python's default
handler is not reached at all. `interruptible` installs the handler of runtime/signals.py,
which records the interrupt and raises (the command line installs the same one for the
whole command), and `reraise_interrupt` turns such a solver error back into
KeyboardInterrupt, so the command stops within a second and keeps what is complete.
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager

from vehicle_eom.runtime.signals import handler as _handler
from vehicle_eom.runtime.signals import interrupted as _interrupted


@contextmanager
def interruptible():
    """Within the block, Ctrl-C (SIGINT) and SIGTERM stop IDAS calls (main thread only; nests).

    An ignored signal stays ignored, and a process that ignores SIGINT keeps its SIGTERM
    as it is: a sweep's pool worker, whose parent handles Ctrl-C and ends the workers with
    SIGTERM (which must kill them quietly, not raise a KeyboardInterrupt in them), or a
    background job started with Ctrl-C ignored (the command line's own handler is already
    on its SIGTERM; a library user's default SIGTERM ends the process at once).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    sigint = signal.getsignal(signal.SIGINT)
    take = [] if sigint is signal.SIG_IGN else [s for s in (signal.SIGINT, signal.SIGTERM)
                                                if signal.getsignal(s) not in (_handler, signal.SIG_IGN)]  # fmt: skip
    if not take:
        yield
        return
    _interrupted.clear()
    previous = {s: signal.signal(s, _handler) for s in take}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def reraise_interrupt(err: BaseException) -> None:
    """Raise KeyboardInterrupt if the solver error ``err`` is an interrupt in disguise."""
    if _interrupted.is_set() or "KeyboardInterrupt" in str(err):
        raise KeyboardInterrupt from err

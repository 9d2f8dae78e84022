"""How vehicle-eom stops on Ctrl-C (SIGINT) and SIGTERM: one flag, one handler, a last resort.

`handler` records the signal in `interrupted` and raises KeyboardInterrupt in the main
thread. CasADi runs Python's signal handlers while IDAS works and reports the exception
as a failure of its own ("res failed"), which could be retried as a solver failure; the
flag tells the two apart (integrate/interrupts.py, `reraise_interrupt`).

The command line puts `handler` on both signals (`install`), leaving an ignored one
ignored (a background job of a shell ignores SIGINT; SIGTERM still stops it), and arms
the last resort (`arm`): a second signal, or a command still running `GRACE` seconds
after the first (a clean-up that hangs, an interrupt lost inside a C library), prints the
one line and ends the process at once with status 130. Every file is written whole or
not at all, so nothing half-written is left by that exit.

Only the standard library is imported: the console command installs `at_once` before
anything else (runtime/app/console.py), and the command line replaces it with `handler`.
``import vehicle_eom`` changes no signal handler.
"""

from __future__ import annotations

import os
import signal
import sys
import threading

#: The one line on stderr of an interrupted command, and its exit status.
MESSAGE = "interrupted; files on disk are unchanged or complete"
STATUS = 130
#: Seconds from the first signal to the last resort.
GRACE = 0.8

SIGNALS = (signal.SIGINT, signal.SIGTERM)

#: Set by `handler`: a signal came (cleared by `install` and by `interruptible`).
interrupted = threading.Event()

_state = {"armed": False, "reported": False}
_lock = threading.Lock()


def handler(signum, frame):
    """Record the signal and raise KeyboardInterrupt; armed, a second signal ends the process at once."""
    if _state["armed"]:
        if interrupted.is_set():
            exit_now()
        threading.Thread(target=_last_resort, name="vehicle-eom last resort", daemon=True).start()
    interrupted.set()
    raise KeyboardInterrupt


def at_once(signum, frame):
    """A signal before the command runs (nothing written yet): the line, and the end at once."""
    exit_now()


def install(first: bool = False) -> dict:
    """Put `handler` (``first``: `at_once`) on SIGINT and SIGTERM where they are not ignored (main
    thread only). Returns the handlers it replaced (to restore); clears `interrupted` (a new command).
    """
    if threading.current_thread() is not threading.main_thread():
        return {}
    interrupted.clear()
    _state["reported"] = False
    previous = {s: signal.getsignal(s) for s in SIGNALS}
    for s, h in previous.items():
        if h is not signal.SIG_IGN:  # an ignored signal (a background job's SIGINT, nohup) stays so
            signal.signal(s, at_once if first else handler)
    return previous


def arm(on: bool = True) -> None:
    """Arm (or disarm) the last resort: the console command's, never a library user's process."""
    _state["armed"] = on


def report(stream=None) -> None:
    """Write `MESSAGE` on ``stream`` (else straight to file descriptor 2), once per command
    whoever asks: the command as it stops, or the last resort."""
    with _lock:
        if _state["reported"]:
            return
        _state["reported"] = True
    try:
        if stream is not None:
            print(MESSAGE, file=stream, flush=True)
        else:  # the last resort's thread: no lock of a Python stream the main thread may hold
            os.write(2, (MESSAGE + "\n").encode())
    except (OSError, ValueError):
        pass


def exit_now() -> None:
    """The line, then the end of the process with `STATUS`, without the interpreter's finalisation."""
    report()
    os._exit(STATUS)


def _last_resort() -> None:
    threading.Event().wait(GRACE)
    if _state["armed"]:
        exit_now()


def flush_and_exit() -> None:
    """After the command has stopped and said so: flush what it printed, then end at once (`exit_now`)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError, AttributeError):
            pass
    exit_now()

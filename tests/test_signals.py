"""Ctrl-C and SIGTERM (runtime/signals.py): SIGTERM stops every command within a second whatever
SIGINT's disposition (a background job of a shell starts with SIGINT ignored, which stays
ignored), with status 130 and one line; the last resort ends a command that does not stop."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
import pytest

from vehicle_eom.runtime import signals
from vehicle_eom.runtime.integrate.interrupts import interruptible, reraise_interrupt

LINE = signals.MESSAGE
PROC = Path("/proc/self/status").exists()
LONG = ('[scenario]\nname = "long"\nduration = 50000.0\noutput_step = 10.0\n[inputs]\nphi_p = 0.05\n'
        '[inputs.delta_sw]\nkind = "sine"\namplitude = 0.3\nfrequency = 1.0\n')  # fmt: skip


def _ignore_sigint():  # as a POSIX shell starts a background job
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _console() -> list[str]:
    script = Path(sys.executable).with_name("vehicle-eom")
    return [str(script)] if script.exists() else [sys.executable, "-c", "from vehicle_eom.runtime.app.console "
                                                                       "import entry; entry()"]  # fmt: skip


def caught(pid: int) -> set[int]:
    """The signals process ``pid`` has a handler for (Linux: SigCgt of /proc/PID/status)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigCgt:"):
            mask = int(line.split()[1], 16)
            return {n for n in range(1, 65) if mask >> (n - 1) & 1}
    return set()


def wait_for_handler(proc: subprocess.Popen, timeout: float = 60.0) -> None:
    """Until the command has put its handler on SIGTERM: the sign that it runs its own code."""
    deadline = time.monotonic() + timeout
    while signal.SIGTERM not in caught(proc.pid):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the handler was never installed"
        time.sleep(0.005)


def stop(proc: subprocess.Popen, sig=signal.SIGTERM) -> tuple[float, str]:
    """Send ``sig``; (seconds until the process ended, its stderr)."""
    assert proc.poll() is None, proc.communicate()
    t0 = time.monotonic()
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    return time.monotonic() - t0, err


# --------------------------------------------------------------------------- in-process units
@pytest.fixture
def restored():
    saved = {s: signal.getsignal(s) for s in signals.SIGNALS}
    yield
    for s, h in saved.items():
        signal.signal(s, h)
    signals.interrupted.clear()
    signals.arm(False)


def test_install_leaves_an_ignored_sigint_ignored_and_takes_sigterm(restored):
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    previous = signals.install()
    assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    assert signal.getsignal(signal.SIGTERM) is signals.handler
    assert previous == {signal.SIGINT: signal.SIG_IGN, signal.SIGTERM: signal.SIG_DFL}
    with interruptible():  # nothing to add: the command's handler is in place, SIGINT stays ignored
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGTERM) is signals.handler


def test_interruptible_keeps_a_pool_workers_default_sigterm(restored):
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    with interruptible():
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # SIGTERM still kills it quietly


class _SignalsItself(ca.Callback):
    """A CasADi callback that sends the process SIGTERM while CasADi evaluates it, as `kill` would."""

    def __init__(self):
        ca.Callback.__init__(self)
        self.construct("signals_itself", {})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def eval(self, arg):
        os.kill(os.getpid(), signal.SIGTERM)
        return [arg[0]]


def test_sigterm_inside_casadi_with_sigint_ignored_is_an_interrupt_not_a_solver_failure(restored):
    """The class of the lost SIGTERM: CasADi turns the handler's KeyboardInterrupt into its own error,
    which a retry loop catches; the flag makes every such error an interrupt again."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signals.install()
    cb = _SignalsItself()
    with pytest.raises(Exception) as err:
        cb(1.0)
    assert signals.interrupted.is_set()
    with pytest.raises(KeyboardInterrupt):
        reraise_interrupt(err.value if not isinstance(err.value, KeyboardInterrupt) else RuntimeError("res failed"))


def test_import_vehicle_eom_changes_no_signal_handler():
    code = ("import signal, vehicle_eom, vehicle_eom.runtime.app.cli\n"
            "print(signal.getsignal(signal.SIGINT) is signal.default_int_handler, "
            "signal.getsignal(signal.SIGTERM) is signal.SIG_DFL)")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["True", "True"]


def test_the_console_module_installs_the_handler_before_the_command_line_loads():
    code = ("import signal, sys\nimport vehicle_eom.runtime.app.console\n"
            "from vehicle_eom.runtime import signals\n"
            "print(signal.getsignal(signal.SIGTERM) is signals.at_once, signal.getsignal(signal.SIGINT) is "
            "signal.SIG_IGN, 'vehicle_eom.runtime.app.cli' in sys.modules, 'argparse' in sys.modules)")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         preexec_fn=_ignore_sigint).stdout  # fmt: skip
    assert out.split() == ["True", "True", "False", "False"]


# --------------------------------------------------------------------------- the last resort
_SWALLOWS = """
import sys, time
from vehicle_eom.runtime import signals
signals.GRACE = float(sys.argv[1])
signals.install()
signals.arm()
ready = False
while True:  # a loop that loses every interrupt, as a C library may
    try:
        if not ready:
            ready = print("ready", flush=True) or True
        time.sleep(0.01)
    except KeyboardInterrupt:
        pass
"""


@pytest.mark.parametrize("grace, signals_sent", [(0.3, 1), (60.0, 2)])
def test_the_last_resort_ends_a_command_that_loses_the_interrupt(grace, signals_sent):
    """Within GRACE of the first signal, or at once on a second one: status 130 and the one line."""
    proc = subprocess.Popen([sys.executable, "-c", _SWALLOWS, str(grace)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_ignore_sigint)  # fmt: skip
    assert proc.stdout.readline().strip() == "ready"
    t0 = time.monotonic()
    for _ in range(signals_sent):
        proc.send_signal(signal.SIGTERM)
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)  # ignored: it stays so
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130 and err.splitlines() == [LINE], err
    assert time.monotonic() - t0 < 10.0  # long before a grace of 60 s


# --------------------------------------------------------------------------- whole commands
@pytest.mark.slow
@pytest.mark.skipif(not PROC, reason="waits for the handler through /proc (Linux)")
@pytest.mark.parametrize(
    "argv, after",
    [
        (["simulate", "--scenario", "{long}", "--out", "{out}"], 4.0),  # inside IDAS
        (["procedure", "steady-state-circular", "--gradient", "--out", "{out}"], 6.0),  # the runs, the adjoints
        (["procedure", "steady-state-circular", "--gradient", "--out", "{out}"], 12.0),
        (["export-fmu", "--out", "{out}/a.fmu"], 4.0),
    ],
)
def test_sigterm_stops_a_background_job_within_a_second(argv, after, tmp_path):
    """Started with SIGINT ignored, as a shell starts `vehicle-eom ... &`: SIGTERM still stops it."""
    (tmp_path / "long.toml").write_text(LONG)
    argv = [a.format(long=tmp_path / "long.toml", out=tmp_path / "o") for a in argv]
    proc = subprocess.Popen([*_console(), *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_ignore_sigint)  # fmt: skip
    try:
        wait_for_handler(proc)
        assert signal.SIGINT not in caught(proc.pid)  # an ignored SIGINT stays ignored
        time.sleep(after)
        seconds, err = stop(proc)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and err.strip().splitlines()[-1:] == [LINE], err
    assert [line for line in err.splitlines() if line == LINE] == [LINE]
    assert seconds < 1.5, seconds

"""Unit tests of runtime/integrate/interrupts.py: Ctrl-C inside CasADi comes back as KeyboardInterrupt."""

from __future__ import annotations

import os
import signal
import threading

import casadi as ca
import pytest

from vehicle_eom.runtime.integrate import interrupts
from vehicle_eom.runtime.integrate.interrupts import interruptible, reraise_interrupt


@pytest.fixture(autouse=True)
def _clear():
    interrupts._interrupted.clear()
    yield
    interrupts._interrupted.clear()


class _Raises(ca.Callback):
    """A CasADi callback whose evaluation raises KeyboardInterrupt, as Python's handler would inside IDAS."""

    def __init__(self):
        ca.Callback.__init__(self)
        self.construct("interrupted", {})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def eval(self, arg):
        raise KeyboardInterrupt


def test_a_keyboard_interrupt_inside_a_casadi_callback_is_reraised_as_an_interrupt():
    cb = _Raises()
    with pytest.raises(Exception) as err:  # CasADi reports it as its own failure of the call
        cb(1.0)
    assert not isinstance(err.value, KeyboardInterrupt)
    assert "KeyboardInterrupt" in str(err.value)
    with pytest.raises(KeyboardInterrupt) as again:
        reraise_interrupt(err.value)
    assert again.value.__cause__ is err.value


def test_an_ordinary_solver_error_is_left_alone():
    reraise_interrupt(RuntimeError("IDA_CONV_FAIL at t = 1.2"))  # returns: not an interrupt


def test_a_signal_recorded_by_the_handler_reraises_any_error():
    with interruptible():
        assert signal.getsignal(signal.SIGINT) is interrupts._handler
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
    assert interrupts._interrupted.is_set()
    with pytest.raises(KeyboardInterrupt):
        reraise_interrupt(RuntimeError("res failed"))  # the message hides it; the flag does not


def test_interruptible_restores_the_handlers_and_nests():
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    with interruptible():
        with interruptible():  # nested: leaves the outer handler in place
            assert signal.getsignal(signal.SIGTERM) is interrupts._handler
        assert signal.getsignal(signal.SIGINT) is interrupts._handler
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before


def test_interruptible_does_nothing_off_the_main_thread():
    seen = []

    def work():
        with interruptible():
            seen.append(signal.getsignal(signal.SIGINT))

    th = threading.Thread(target=work)
    th.start()
    th.join()
    assert seen and seen[0] is not interrupts._handler

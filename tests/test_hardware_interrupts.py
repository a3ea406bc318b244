"""Ctrl-C during a hardware run: held while Drake runs the diagram, raised after."""

import os
import signal

import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from drake_push.hardware.interrupts import held_interrupts


class _Interrupter(LeafSystem):
    """An output whose fifth calculation sends this process SIGINT (a Ctrl-C arriving
    while a Python callback runs) and then goes on writing its output."""

    def __init__(self):
        super().__init__()
        self.calls = 0
        self.DeclareVectorOutputPort("y", 2, self._calc)
        self.DeclarePeriodicPublishEvent(0.01, 0.0, self._publish)

    def _publish(self, context):
        self.get_output_port().Eval(context)

    def _calc(self, context, output):
        self.calls += 1
        if self.calls == 5:
            os.kill(os.getpid(), signal.SIGINT)
        output.SetFromVector([self.calls, 0])


@pytest.fixture(autouse=True)
def python_sigint():
    """Python's own SIGINT handler, as in a terminal (a shell's ``&`` would ignore it)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def _simulator():
    builder = DiagramBuilder()
    system = builder.AddSystem(_Interrupter())
    return Simulator(builder.Build()), system


def test_a_ctrl_c_inside_a_callback_is_raised_after_the_step():
    simulator, system = _simulator()
    with pytest.raises(KeyboardInterrupt):
        with held_interrupts():
            simulator.AdvanceTo(1.0)
    # the step ran to its end: every tick's callback, none cut short
    assert simulator.get_context().get_time() == pytest.approx(1.0)
    assert system.calls == 101
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_without_the_hold_the_ctrl_c_cuts_the_step():
    # the instrument: this is what the hold prevents (the interrupt escapes a callback)
    simulator, system = _simulator()
    with pytest.raises(KeyboardInterrupt):
        simulator.AdvanceTo(1.0)
    assert simulator.get_context().get_time() < 1.0
    assert system.calls == 5


def test_no_interrupt_no_raise_and_an_error_inside_wins():
    with held_interrupts():
        pass
    with pytest.raises(ValueError), held_interrupts():
        os.kill(os.getpid(), signal.SIGINT)
        raise ValueError("inside")
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_an_ignored_sigint_stays_ignored():
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with held_interrupts():
            os.kill(os.getpid(), signal.SIGINT)
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, previous)

"""The laptop's OS model (chips/eeepc_os.py): who gets the core when, by hand-worked timelines."""

import pytest

from robocon.chips.core import FirmwareFault
from robocon.chips.eeepc import EeePc
from robocon.chips.eeepc_os import Os, Spin, priority_of
from robocon.units import MS, US

Q = 20 * MS


def _os(switch_ns=0, quantum_ns=Q):
    chip = EeePc("t")
    return chip, Os(chip.mcu, quantum_ns, switch_ns)


def _run(chip, os_, t_end):
    chip.mcu.start(os_.run())
    chip.mcu.run_until(t_end)


def _compute(os_, log, name, ns):
    yield ns
    log[name] = os_.mcu.now


def _event_at(chip, os_, t_ns) -> list:
    """A device event at ``t_ns`` (a frame arriving) that sets a flag and tells the OS: the flag."""
    flag = []
    chip.mcu.at(t_ns, lambda _a: (flag.append(1), os_.notify()))
    return flag


def test_win32_priorities_from_the_values_setthreadpriority_takes():
    assert [priority_of(v) for v in (2, 1, 0, -1, -2)] == [10, 9, 8, 7, 6]  # NORMAL_PRIORITY_CLASS base 8
    assert priority_of(15) == 15 and priority_of(-15) == 1
    with pytest.raises(ValueError):
        priority_of(3)


def test_equal_priorities_take_turns_of_one_quantum():
    # A and B, 50 ms each, 20 ms quanta: A 0-20, B 20-40, A 40-60, B 60-80, A 80-90, B 90-100
    chip, os_ = _os()
    log = {}
    os_.CreateThread("A", _compute(os_, log, "A", 50 * MS))
    os_.CreateThread("B", _compute(os_, log, "B", 50 * MS))
    _run(chip, os_, 200 * MS)
    assert log == {"A": 90 * MS, "B": 100 * MS}
    assert os_.switches == 5


def test_each_switch_costs_the_core_its_time():
    chip, os_ = _os(switch_ns=100 * US)
    log = {}
    os_.CreateThread("A", _compute(os_, log, "A", 50 * MS))
    os_.CreateThread("B", _compute(os_, log, "B", 50 * MS))
    _run(chip, os_, 200 * MS)
    # the same five switches as above, 0.1 ms each, before the thread they switch to
    assert log == {"A": 90 * MS + 4 * 100 * US, "B": 100 * MS + 5 * 100 * US}


def test_a_thread_woken_at_a_higher_priority_takes_the_core_at_once():
    chip, os_ = _os()
    log = {}
    flag = _event_at(chip, os_, 30 * MS)  # a device event (a frame arriving) at 30 ms tells the OS

    def high():
        yield lambda: bool(flag)
        log["woken"] = os_.mcu.now
        yield 10 * MS
        log["high"] = os_.mcu.now

    os_.CreateThread("low", _compute(os_, log, "low", 100 * MS), 0)
    os_.CreateThread("high", high(), 2)
    _run(chip, os_, 300 * MS)
    # high waits from 0; at 30 ms it preempts low, runs 10 ms; low ends 10 ms later than alone
    assert log == {"woken": 30 * MS, "high": 40 * MS, "low": 110 * MS}


def test_a_lower_priority_thread_runs_only_while_the_higher_waits():
    chip, os_ = _os()
    log = {}
    flag = _event_at(chip, os_, 50 * MS)

    def high():
        yield 5 * MS
        yield lambda: bool(flag)  # waits 5 .. 50 ms
        yield 5 * MS
        log["high"] = os_.mcu.now

    os_.CreateThread("high", high(), 2)
    os_.CreateThread("low", _compute(os_, log, "low", 60 * MS), -1)
    _run(chip, os_, 300 * MS)
    # low: 45 ms in 5 .. 50, preempted for 50 .. 55, its last 15 ms to 70 ms
    assert log == {"high": 55 * MS, "low": 70 * MS}


def test_a_busy_poller_below_the_workers_costs_them_nothing_and_at_their_level_a_turn_each():
    for prio, done in ((-1, 50 * MS), (0, 90 * MS)):
        chip, os_ = _os()
        log = {}
        os_.CreateThread("work", _compute(os_, log, "work", 50 * MS), 0)

        def poller():
            yield Spin(lambda: False)

        os_.CreateThread("poll", poller(), prio)
        _run(chip, os_, 300 * MS)
        # at its level the poller spins whole quanta in turn: work 0-20, 40-60, 80-90
        assert log == {"work": done}, prio
        assert os_.cpu_ns(os_.threads[-1]) == 300 * MS - 50 * MS  # it had the core whenever work had not


def test_a_thread_alone_at_its_priority_still_takes_turns_once_another_is_woken_there():
    # A computes 100 ms alone; B (same priority) is woken at 30 ms: A's quantum (0-20, 20-40)
    # ends at 40 ms, B runs 40-60 (its 20 ms), A 60-80, A's remaining 20 ms to 100... B done at 60
    chip, os_ = _os()
    log = {}
    flag = _event_at(chip, os_, 30 * MS)

    def b():
        yield lambda: bool(flag)
        yield 20 * MS
        log["B"] = os_.mcu.now

    os_.CreateThread("A", _compute(os_, log, "A", 100 * MS))
    os_.CreateThread("B", b())
    _run(chip, os_, 300 * MS)
    assert log == {"B": 60 * MS, "A": 120 * MS}


def test_a_thread_back_from_a_wait_has_a_new_quantum():
    # A computes 20 ms (its step and its quantum end together, B ready), waits; B computes
    # alone from 20 ms; A is woken at 50 ms: B's quantum (20-40, 40-60) ends at 60, then A
    # runs its 1 ms on a new quantum, not a spent one: done at 61 ms
    chip, os_ = _os()
    log = {}
    flag = _event_at(chip, os_, 50 * MS)

    def a():
        yield 20 * MS
        yield lambda: bool(flag)
        yield 1 * MS
        log["A"] = os_.mcu.now

    os_.CreateThread("A", a())
    os_.CreateThread("B", _compute(os_, log, "B", 100 * MS))
    _run(chip, os_, 300 * MS)
    assert log == {"A": 61 * MS, "B": 121 * MS}


def test_a_poller_sees_its_condition_when_it_next_has_the_core():
    chip, os_ = _os()
    log = {}
    state = {"result": 0}

    def worker():
        yield 30 * MS
        state["result"] = 1
        yield lambda: False  # waits for ever

    def com():
        yield Spin(lambda: state["result"] > 0)
        log["sent"] = os_.mcu.now

    os_.CreateThread("worker", worker(), 0)
    os_.CreateThread("com", com(), -1)
    _run(chip, os_, 100 * MS)
    assert log == {"sent": 30 * MS}


def test_a_thread_that_yields_nonsense_is_a_firmware_fault():
    chip, os_ = _os()

    def bad():
        yield "soon"

    os_.CreateThread("bad", bad())
    chip.mcu.start(os_.run())
    with pytest.raises(FirmwareFault, match="thread bad yielded 'soon'"):
        chip.mcu.run_until(MS)


def test_the_serial_driver_sends_a_long_write_whole_and_back_to_back():
    chip, os_ = _os()
    r = chip.regs
    r.LCR = 0x83
    r.DLL = 1
    r.DLM = 0
    r.LCR = 0x03
    r.FCR = 0x07
    os_.attach_serial(chip)
    data = bytes(range(40))  # more than the 16-byte FIFO twice over

    def writer():
        os_.WriteFile(data)
        yield lambda: False

    os_.CreateThread("w", writer())
    _run(chip, os_, 10 * MS)
    tx = [(t, p) for t, port, p in chip.mcu.take_outputs() if port == "COM1" and p[0] == "tx"]
    assert bytes(p[1] for _, p in tx) == data
    char_ns = round(10 / 115200 * 1e9)  # 8N1: ten bits
    gaps = {tx[i + 1][0] - tx[i][0] for i in range(len(tx) - 1)}
    assert all(abs(g - char_ns) <= 1 for g in gaps)  # the driver refilled the FIFO before it ran dry

"""The wiring's [lockstep] table: the largest quantum the boards' protocols survive."""

import copy

import pytest

from robocon.sim import wiring
from robocon.sim.match import ConfigError, Match, MatchConfig
from robocon.sim.playback import NullSink


def test_the_default_wiring_names_its_limit_and_why():
    lock = wiring.load()["lockstep"]
    assert lock["max_quantum_us"] == 1400 and "gyro" in lock["why"]


def test_the_limit_keeps_the_gyro_request_and_reply_inside_the_nav_boards_wait():
    """Two quanta (request out, load and ready edge back) plus the exchange on the
    board (~40 us) must fit in GYRO_TIMEOUT_S; the limit leaves 0.2 ms to spare."""
    from robocon.mcu_nav import nav

    limit_s = wiring.load()["lockstep"]["max_quantum_us"] * 1e-6
    assert 2 * limit_s + 40e-6 < nav.GYRO_TIMEOUT_S < 2 * limit_s + 0.25e-3


@pytest.mark.parametrize("table, words", [
    ({"max_quantum_us": "1400", "why": "x"}, "expected an integer"),
    ({"max_quantum_us": 0, "why": "x"}, "must be positive"),
    ({"max_quantum_us": 1400}, "missing 'why'"),
    ("fast", "expected a table"),
])
def test_a_bad_lockstep_table_is_a_wiring_error(table, words):
    w = copy.deepcopy(wiring.load())
    w["lockstep"] = table
    with pytest.raises(wiring.WiringError, match=words):
        wiring.check(w)


def test_a_wiring_without_the_table_has_no_limit_beyond_the_kernels(tmp_path):
    w = copy.deepcopy(wiring.load())
    del w["lockstep"]
    Match(MatchConfig(quantum_us=2000, mode="inprocess", wiring=w), None, sink=NullSink()).close()
    w["lockstep"] = {"max_quantum_us": 1000, "why": "a test"}
    with pytest.raises(ConfigError, match="max_quantum_us = 1000 us: a test"):
        Match(MatchConfig(quantum_us=2000, mode="inprocess", wiring=w), None, sink=NullSink())

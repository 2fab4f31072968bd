"""When a cross-board delivery lands (sim/hub.py, ``wiring.lockstep.delivery``; issue 12's timing
that does not depend on the quantum).

A stand-in board sends through the real link models of a hub; a stand-in receiver keeps the
time each delivery reached it. The expected times are hand figures from the line's rate: a
9600-baud 8N1 character's stop bit is sampled at 9.5 bit times after its start bit begins.
"""

from types import SimpleNamespace

import pytest

from robocon.bus.link import make_link
from robocon.bus.records import CFG, UART, WIRE, Record
from robocon.sim.hub import Hub
from robocon.sim.nodes import LocalNode
from robocon.sim.playback import NullSink, PlaybackWorld
from robocon.units import NEVER, US

LCR_8N1 = 0x03
BAUD = 9600
SENT_AT = 300 * US  # a character and an edge sent 300 us after power-on
STOP_SAMPLE = round(9.5 * 1e9 / BAUD)  # 989 583 ns: the 16C550 takes the byte at mid stop bit


class _Sender:
    """Sends one character and one wire edge at SENT_AT."""

    def __init__(self):
        self.sent = False

    def run(self, t1, _deliveries):
        if self.sent or t1 <= SENT_AT:
            return [], SENT_AT
        self.sent = True
        return [Record(SENT_AT, UART, "line", "tx", 0, (0x55, BAUD, LCR_8N1)),
                Record(SENT_AT, WIRE, "edge", "tx", 0, (1, ""))], NEVER

    def take_trace(self):
        return None


class _Receiver:
    """Announces its 9600 8N1 format at 0 and keeps the time each delivery was due."""

    def __init__(self):
        self.got = {}  # port -> the time its delivery was due
        self.announced = False

    def run(self, _t1, deliveries):
        for t, port, _payload in deliveries:
            self.got.setdefault(port, t)
        if self.announced:
            return [], NEVER
        self.announced = True
        return [Record(0, UART, "line", "rx", CFG, (0, BAUD, LCR_8N1))], NEVER

    def take_trace(self):
        return None


def _arrivals(quantum_us: int, delivery: str) -> dict:
    links = [make_link({"name": "line", "kind": "uart", "ends": ["tx:COM", "rx:COM"]}, None, 0),
             make_link({"name": "edge", "kind": "wire", "from": "tx:P0", "to": ["rx:P0"]}, None, 0)]
    rx = _Receiver()
    hub = Hub([LocalNode("tx", _Sender()), LocalNode("rx", rx)], [], links, PlaybackWorld(), NullSink(),
              quantum_us * US, delivery)
    hub.run(20_000 * US)
    return rx.got


@pytest.mark.parametrize("quantum_us", [1000, 500, 100, 50])
def test_a_character_longer_than_the_quantum_lands_at_its_physical_time_at_any_quantum(quantum_us):
    got = _arrivals(quantum_us, "physical")
    assert got["COM"] == SENT_AT + STOP_SAMPLE


@pytest.mark.parametrize("quantum_us, boundary_us", [(1000, 1000), (500, 500), (100, 400), (50, 350)])
def test_a_hop_shorter_than_the_quantum_lands_at_the_next_boundary(quantum_us, boundary_us):
    """A wire edge has no length: it reaches the other board when the quantum it was sent in
    ends, at most one quantum late, never early."""
    got = _arrivals(quantum_us, "physical")
    assert got["P0"] == boundary_us * US
    assert SENT_AT < got["P0"] <= SENT_AT + quantum_us * US


@pytest.mark.parametrize("quantum_us", [1000, 100])
def test_the_quantum_rule_puts_every_delivery_one_whole_quantum_late(quantum_us):
    """The rule of every capture made before the setting: physical time plus the quantum."""
    q = quantum_us * US
    got = _arrivals(quantum_us, "quantum")
    assert got["COM"] == SENT_AT + STOP_SAMPLE + q
    assert got["P0"] == SENT_AT + q


class _TwoEdges:
    """An edge on link ``b`` at 100 us, then one on link ``a`` at 200 us (``a`` first in the wiring)."""

    def __init__(self):
        self.sent = False

    def run(self, _t1, _deliveries):
        if self.sent:
            return [], NEVER
        self.sent = True
        return [Record(100 * US, WIRE, "b", "tx", 0, (1, "")), Record(200 * US, WIRE, "a", "tx", 0, (1, ""))], NEVER

    def take_trace(self):
        return None


class _Order(_Receiver):
    """Keeps every delivery, in the order the hub handed them over."""

    def __init__(self):
        super().__init__()
        self.order = []  # (time due, port), as handed over

    def run(self, _t1, deliveries):
        self.order.extend((t, port) for t, port, _payload in deliveries)
        return [], NEVER


@pytest.mark.parametrize("delivery, expected", [
    ("physical", [(1000 * US, "Pb"), (1000 * US, "Pa")]),  # both at the boundary, in the order sent
    ("quantum", [(1100 * US, "Pb"), (1200 * US, "Pa")]),
])
def test_deliveries_that_land_together_keep_the_order_they_were_sent_in(delivery, expected):
    links = [make_link({"name": "a", "kind": "wire", "from": "tx:P0", "to": ["rx:Pa"]}, None, 0),
             make_link({"name": "b", "kind": "wire", "from": "tx:P1", "to": ["rx:Pb"]}, None, 0)]
    rx = _Order()
    hub = Hub([LocalNode("tx", _TwoEdges()), LocalNode("rx", rx)], [], links, PlaybackWorld(), NullSink(), 1000 * US, delivery)
    hub.run(3000 * US)
    assert rx.order == expected


def test_an_unknown_rule_is_refused():
    with pytest.raises(ValueError, match="not one of physical, quantum"):
        Hub([], [], [], PlaybackWorld(), NullSink(), 1000 * US, "eventually")


# -- the rule in a whole match -----------------------------------------------------------------

PHYSICAL = {"wiring.lockstep.delivery": "physical"}


def _match(tmp_path, name, mode, settings):
    from robocon.sim.match import MatchConfig, run_match
    from tests.quick import QUICK_START

    out = tmp_path / name
    summary = run_match(MatchConfig(duration_s=0.6, mode=mode, out=str(out), settings={**QUICK_START, **settings}))
    return out / "capture.rbcap", summary


def test_under_the_physical_rule_both_modes_give_the_same_capture_and_it_replays(tmp_path):
    from robocon.bus.capture import CaptureReader
    from robocon.sim.replay import replay

    inproc, s_in = _match(tmp_path, "in", "inprocess", PHYSICAL)
    multi, s_multi = _match(tmp_path, "multi", "multiprocess", PHYSICAL)
    assert s_in["capture_sha256"] == s_multi["capture_sha256"]
    assert CaptureReader(inproc).header["settings"]["wiring.lockstep.delivery"] == "physical"
    _, s_quantum = _match(tmp_path, "quantum", "inprocess", {})
    assert s_quantum["capture_sha256"] != s_in["capture_sha256"]  # the rule changes what happens
    for board in (None, "nav"):
        result = replay(inproc, board=board)
        assert result.divergence is None and result.compared > 1000 and not result.settings_changed


def test_a_capture_made_before_the_setting_is_replayed_under_the_rule_it_ran():
    """A header that does not record ``wiring.lockstep.delivery`` (every capture before it)
    rebuilds a match that runs ``quantum``, whatever today's default, and does not call the
    setting changed; a header that records it keeps what it recorded."""
    from robocon.sim import replay as replay_mod
    from robocon.sim.match import MatchConfig

    config = {k: getattr(MatchConfig(), k) for k in MatchConfig().simulated()}
    config["settings"] = {"main.localisation": "none"}
    old = {"config": config, "wiring": {}, "settings": {"main.localisation": "none"}}
    from robocon.sim.settings import INTRODUCED

    cfg = replay_mod._config(old)
    assert cfg.settings == {**INTRODUCED, "wiring.lockstep.delivery": "quantum", "main.localisation": "none"}
    new = {**old, "settings": {"main.localisation": "none", "wiring.lockstep.delivery": "physical"},
           "config": {**config, "settings": {"wiring.lockstep.delivery": "physical"}}}
    assert replay_mod._config(new).settings == {**INTRODUCED, "wiring.lockstep.delivery": "physical"}
    # what a replay calls changed: not the settings the old header never had, if it runs their old values
    today = SimpleNamespace(settings=SimpleNamespace(values={**INTRODUCED, "main.localisation": "none",
                                                             "wiring.lockstep.delivery": "quantum"}))
    assert replay_mod._settings_changed(old, today) == ()
    today.settings.values["wiring.lockstep.delivery"] = "physical"
    assert replay_mod._settings_changed(old, today) == ("wiring.lockstep.delivery",)

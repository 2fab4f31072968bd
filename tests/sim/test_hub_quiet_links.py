"""The hub flushes only the links fed in a quantum and those still busy (sim/hub.py ``_route``,
``Link.busy``): a match's records are the same as with every link flushed every quantum, and
most flushes are skipped."""

from robocon.bus.capture import CaptureReader
from robocon.bus.faults import parse_fault_spec
from robocon.bus.link import Link, make_link
from robocon.bus.radio import RadioLink
from robocon.bus.rs485 import Rs485Link
from robocon.bus.uart import UartLink
from robocon.sim.hub import Hub
from robocon.sim.match import MatchConfig, run_match
from robocon.sim.nodes import LocalNode
from robocon.sim.playback import NullSink, PlaybackWorld
from robocon.units import MS, NEVER
from tests.quick import QUICK_START

# the robot drives (the demonstration route) with faults on the buses, so the links' slow paths
# (characters garbled, dropped, held across a quantum's end) and the radio all carry traffic
FAULTS = ["rs485:ber=1e-3", "motor_serial:drop=0.05", "vision:ber=1e-3", "nav_ssp:ber=1e-4"]


def _match(tmp_path, name: str) -> list:
    out = tmp_path / name
    run_match(MatchConfig(duration_s=1.5, mode="inprocess", quantum_us=250, faults=FAULTS, out=str(out),
                          settings={**QUICK_START, "main.vision_mode": "on"}, scenario="demo"))
    return list(CaptureReader(out / "capture.rbcap"))


def test_skipping_quiet_links_leaves_every_record_as_flushing_all_of_them(tmp_path, monkeypatch):
    flushes = {"count": 0}
    real_flush = Link.flush

    def counted(self, horizon_ns):
        flushes["count"] += 1
        return real_flush(self, horizon_ns)

    monkeypatch.setattr(Link, "flush", counted)  # reached by every kind's flush (super().flush)
    skipping = _match(tmp_path, "skipping")
    skipped_count = flushes["count"]

    for cls in (Link, UartLink, Rs485Link, RadioLink):
        monkeypatch.setattr(cls, "busy", lambda self: True)  # every link flushed every quantum
    flushes["count"] = 0
    every = _match(tmp_path, "every")

    assert len(skipping) > 1000  # a match's worth of traffic, faults annotated among it
    assert skipping == every
    assert skipped_count < flushes["count"] / 2  # most links are quiet most quanta


class _Listener:
    """A stand-in board that never sends and keeps what it is handed."""

    def __init__(self):
        self.got = []

    def run(self, _t1, deliveries):
        self.got.extend(deliveries)
        return [], NEVER

    def take_trace(self):
        return None


def test_a_stuck_line_is_heard_though_nothing_ever_feeds_its_link():
    """A wire or PWM line stuck by a fault holds its level from time 0, which its link has ready
    before any record (bus/wire.py): the hub flushes every link at its first quantum, so the
    listener gets it one quantum later, with nothing ever fed to the link."""
    for spec, held in (({"name": "edge", "kind": "wire", "from": "tx:P0", "to": ["rx:P0"]}, 1),
                       ({"name": "pwm", "kind": "pwm", "from": "tx:PWM4", "to": ["rx:PWM"]}, (1.0, 0))):
        faults = dict([parse_fault_spec(f"{spec['name']}:stuck=1")])
        rx = _Listener()
        hub = Hub([LocalNode("rx", rx)], [], [make_link(spec, faults, 0)], PlaybackWorld(), NullSink(), MS)
        hub.run(3 * MS)
        assert rx.got == [(MS, spec["to"][0].split(":")[1], held)]

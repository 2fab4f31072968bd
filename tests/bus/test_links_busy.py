"""The hub flushes a link only in a quantum it was fed in, and after that while it says it is
busy (``Link.busy``, sim/hub.py ``_route``). These tests hold that rule to what it must keep:
every link kind, fed random traffic and flushed the hub's way, returns in every quantum what
the same link flushed at every quantum returns."""

from hypothesis import given, settings
from hypothesis import strategies as st

from robocon.bus.faults import parse_fault_spec
from robocon.bus.link import make_link
from robocon.bus.records import CFG, PWM, RADIO, RS485, UART, WIRE, Record
from robocon.bus.serial_line import LCR_8N1
from robocon.units import MS, US

UART_SPEC = {"name": "vision", "kind": "uart", "ends": ["main:UART0", "vision:COM1"]}
RS485_SPEC = {"name": "rs485", "kind": "rs485",
              "nodes": [{"end": "main:UART1", "de": "main:P0.10"}, {"end": "mech:USART0", "de": "mech:PD4"}]}
RADIO_SPEC = {"name": "partner_radio", "kind": "radio", "nodes": ["main:RF", "partner:RF"]}
WIRE_SPEC = {"name": "data_ready", "kind": "wire", "from": "nav:P0.16", "to": ["main:EINT0"]}
PWM_SPEC = {"name": "pwm_left", "kind": "pwm", "from": "nav:PWM4", "to": ["motor_left:PWM"]}

_baud = st.sampled_from([9600, 19200, 115200])


def _uart(t, node, what):
    if isinstance(what, int):  # the node's UART set to another baud: characters then heard garbled
        return Record(t, UART, "vision", node, CFG, (0, what, LCR_8N1))
    return Record(t, UART, "vision", node, 0, (what[0], what[1], LCR_8N1))


def _rs485(t, node, what):
    if isinstance(what, bool):
        return Record(t, WIRE, "rs485", node, 0, (int(what), "de"))
    if isinstance(what, int):
        return Record(t, RS485, "rs485", node, CFG, (0, what, LCR_8N1))
    return Record(t, RS485, "rs485", node, 0, (what[0], what[1], LCR_8N1))


def _radio(t, node, what):
    channel, width = what
    return Record(t, RADIO, "partner_radio", node, 0, (channel, 1_000_000, b"\xe7" * 5, bytes(width), 2, 9))


CASES = {
    # kind: (spec, the record of one event, the events' strategy, the records at time 0)
    "uart": (UART_SPEC, _uart, st.one_of(_baud, st.tuples(st.integers(0, 255), _baud)),
             [Record(0, UART, "vision", n, CFG, (0, 115200, LCR_8N1)) for n in ("main", "vision")]),
    "rs485": (RS485_SPEC, _rs485, st.one_of(st.booleans(), _baud, st.tuples(st.integers(0, 255), _baud)),
              [Record(0, RS485, "rs485", n, CFG, (0, 115200, LCR_8N1)) for n in ("main", "mech")]),
    "radio": (RADIO_SPEC, _radio, st.tuples(st.sampled_from([40, 41]), st.integers(1, 32)), []),
}
_NODES = {"uart": ["main", "vision"], "rs485": ["main", "mech"], "radio": ["main", "partner"]}


def _both_ways(spec, recs, quantum, faults=None, quanta=None):
    """Flush one copy of the link every quantum and another the hub's way; return the quanta
    in which they differed (none, when the rule holds) and how many flushes the second made."""
    every, hubs = (make_link(spec, faults, seed=5) for _ in range(2))
    live = True  # as the hub: every link is flushed at its first quantum
    i = flushes = 0
    differ = []
    quanta = quanta or (max((r.t_ns for r in recs), default=0) + 3 * MS) // quantum + 1
    for q in range(1, quanta + 1):
        horizon = q * quantum
        while i < len(recs) and recs[i].t_ns < horizon:
            every.feed(recs[i])
            hubs.feed(recs[i])
            live = True
            i += 1
        a = every.flush(horizon)
        b = ((), ())
        if live:
            b = hubs.flush(horizon)
            flushes += 1
            live = hubs.busy()
        if tuple(map(list, a)) != tuple(map(list, b)):
            differ.append(q)
    return differ, flushes


@settings(max_examples=120, deadline=None)
@given(kind=st.sampled_from(sorted(CASES)), data=st.data(),
       quantum=st.sampled_from([50 * US, 250 * US, MS]), drop=st.booleans())
def test_flushing_only_fed_or_busy_links_returns_what_flushing_every_quantum_does(kind, data, quantum, drop):
    """Random traffic on a UART, an RS-485 bus and a radio channel (characters at other bauds
    and cut by DE on the slow paths, packets that collide, and with a drop fault): the link
    flushed only when fed or busy gives, quantum by quantum, what it gives flushed every time."""
    spec, make, what, first = CASES[kind]
    events = data.draw(st.lists(st.tuples(st.integers(0, 6 * MS), st.sampled_from(_NODES[kind]), what),
                                max_size=25))
    recs = first + [make(t, n, w) for t, n, w in sorted(events, key=lambda e: e[0])]
    faults = {spec["name"]: parse_fault_spec(f"{spec['name']}:drop=0.3")[1]} if drop else None
    differ, _ = _both_ways(spec, recs, quantum, faults)
    assert differ == []


def test_a_character_on_the_wire_at_the_horizon_keeps_its_bus_busy_until_it_is_heard():
    """An RS-485 character (87 us at 115200) still on the wire at a quantum's end is resolved at a
    later flush: the bus stays busy until then, so it is flushed again with nothing new fed, and
    the character reaches the mechanism board as it does flushed every quantum. The check of the
    rule itself: a bus that never says busy is not flushed again, and the character is lost."""
    recs = CASES["rs485"][3] + [_rs485(140 * US, "main", True), _rs485(150 * US, "main", (0x5A, 115200))]
    differ, flushes = _both_ways(RS485_SPEC, recs, 200 * US, quanta=5)
    assert differ == []
    assert flushes == 2  # the quantum it was fed in, and the next (busy), which hears it

    bus = make_link(RS485_SPEC, None, seed=5)

    class NeverBusy(type(bus)):
        def busy(self):
            return False

    lazy = NeverBusy(RS485_SPEC, bus.injector)
    for rec in recs:
        lazy.feed(rec)
    assert lazy.flush(200 * US) == ((), ())  # the character ends at 237 us: not heard yet
    assert not lazy.busy()  # ... so the hub would never flush it again


def test_a_quiet_link_is_not_flushed():
    """Wires and PWM lines resolve what they are fed at once: after the flush of the quantum a
    change came in, they are not flushed again until the next change."""
    for spec, rec in ((WIRE_SPEC, Record(300 * US, WIRE, "data_ready", "nav", 0, (1, "P0.16"))),
                      (PWM_SPEC, Record(300 * US, PWM, "pwm_left", "nav", 0, (0.25, 20 * US)))):
        differ, flushes = _both_ways(spec, [rec], MS, quanta=10)
        assert differ == []
        assert flushes == 1  # the first quantum's, which holds the change: the other nine skipped

"""RS-485 bus: drivers, echo, collisions, cut characters, undriven characters."""

from hypothesis import given, settings
from hypothesis import strategies as st

from robocon.bus.link import make_link
from robocon.bus.records import (
    CFG,
    COLLISION,
    NOTE,
    RS485,
    TRUNCATED,
    UNDRIVEN,
    WIRE,
    Record,
)
from robocon.bus.rs485 import Rs485Link
from robocon.bus.serial_line import LCR_8N1, LSR_FE, frame_time_ns
from robocon.units import MS
from tests.bus.linkrun import run_quanta

SPEC = {
    "name": "rs485",
    "kind": "rs485",
    "nodes": [
        {"end": "main:UART1", "de": "main:P0.10", "re": "not_de"},
        {"end": "mech:USART0", "de": "mech:PD4", "re": "not_de"},
        {"end": "motor_left:UART0", "de": "motor_left:P0.0", "re": "always"},
    ],
}
BAUD = 115200
BIT = 1e9 / BAUD
STOP = round(9.5 * BIT)  # start bit to stop-bit sample, 8N1
CHAR = frame_time_ns(BAUD, LCR_8N1)


def bus(baud_of=None):
    lnk = make_link(SPEC, {}, seed=3)
    for node in ("main", "mech", "motor_left"):
        baud = (baud_of or {}).get(node, BAUD)
        lnk.feed(Record(0, RS485, "rs485", node, CFG, (0, baud, LCR_8N1)))
    return lnk


def de(lnk, t, node, level):
    lnk.feed(Record(t, WIRE, "rs485", node, 0, (level, "de")))


def tx(lnk, t, node, value):
    lnk.feed(Record(t, RS485, "rs485", node, 0, (value, BAUD, LCR_8N1)))


def run(lnk, quanta=5):
    return run_quanta(lnk, quanta)


def heard(out):
    return sorted((d.node, d.payload[1], d.payload[2]) for d in out)


def test_driven_character_reaches_every_enabled_receiver_but_not_a_not_de_sender():
    lnk = bus()
    de(lnk, 500, "main", 1)
    tx(lnk, 1000, "main", 0x5A)
    de(lnk, 1000 + CHAR + 100, "main", 0)
    out, notes = run(lnk)
    assert heard(out) == [("mech", 0x5A, 0), ("motor_left", 0x5A, 0)]
    assert all(d.t_ns == 1000 + STOP for d in out)
    assert {d.port for d in out} == {"USART0", "UART0"}
    assert notes == []


def test_echo_heard_only_with_re_always():
    lnk = bus()
    de(lnk, 0, "motor_left", 1)
    tx(lnk, 1000, "motor_left", 0x77)
    de(lnk, 1000 + CHAR, "motor_left", 0)
    de(lnk, 200_000, "main", 1)
    tx(lnk, 201_000, "main", 0x66)
    de(lnk, 201_000 + CHAR, "main", 0)
    out, _ = run(lnk)
    assert ("motor_left", 0x77, 0) in heard(out)  # its own echo
    assert ("main", 0x66, 0) not in heard(out)  # DE and /RE tied: deaf while driving
    assert heard(out).count(("mech", 0x77, 0)) == 1


def test_two_drivers_corrupt_both_characters_and_flag_collision():
    lnk = bus()
    de(lnk, 0, "main", 1)
    de(lnk, 0, "mech", 1)
    tx(lnk, 1000, "main", 0x0F)
    tx(lnk, 1000, "mech", 0xF0)
    de(lnk, 1000 + CHAR, "main", 0)
    de(lnk, 1000 + CHAR, "mech", 0)
    out, notes = run(lnk)
    # dominant 0: the receivers get the AND of both characters
    assert heard(out) == [("motor_left", 0x00, 0)]
    bus_notes = sorted(n.payload[0] for n in notes if n.src == "bus")
    assert bus_notes == [0x0F, 0xF0]
    assert all(n.flags & COLLISION for n in notes)
    assert any(n.src == "motor_left" and n.payload[0] == 0 for n in notes)


def test_dropping_de_before_the_end_truncates_the_character():
    lnk = bus()
    de(lnk, 0, "main", 1)
    tx(lnk, 1000, "main", 0x00)
    de(lnk, 1000 + round(4.2 * BIT), "main", 0)  # cut after data bit 2
    out, notes = run(lnk)
    # start + d0..d2 low, then the fail-safe idle 1: 0b11111000
    assert heard(out) == [("mech", 0xF8, 0), ("motor_left", 0xF8, 0)]
    assert any(n.src == "bus" and n.flags & TRUNCATED and n.payload[0] == 0 for n in notes)
    assert {n.src for n in notes if n.flags & TRUNCATED} == {"bus", "mech", "motor_left"}


def test_de_dropped_at_thre_cuts_the_last_byte_to_its_start_bit():
    lnk = bus()
    de(lnk, 0, "main", 1)
    tx(lnk, 1000, "main", 0x00)
    tx(lnk, 1000 + CHAR, "main", 0x00)
    # firmware drops DE when THRE says the last byte left the holding register:
    # the second byte is cut 0.7 bit into its start bit
    de(lnk, 1000 + CHAR + round(0.7 * BIT), "main", 0)
    out, notes = run(lnk)
    mech = [d.payload for d in out if d.node == "mech"]
    assert mech == [("rx", 0x00, 0), ("rx", 0xFF, 0)]  # only its start bit survived
    assert [n.payload[0] for n in notes if n.src == "mech" and n.flags & TRUNCATED] == [0xFF]


def test_character_sent_with_de_low_is_undriven_and_unheard():
    lnk = bus()
    tx(lnk, 1000, "mech", 0x42)
    out, notes = run(lnk)
    assert out == []
    assert [(n.src, n.flags, n.payload[0]) for n in notes] == [("bus", UNDRIVEN | NOTE, 0x42)]


def test_character_on_the_wire_at_the_horizon_is_held_then_delivered_at_its_time():
    lnk = bus()
    de(lnk, 0, "main", 1)
    t0 = MS - 20_000  # ends 66.8 us after the horizon
    tx(lnk, t0, "main", 0x31)
    assert [list(part) for part in lnk.flush(MS)] == [[], []]
    de(lnk, MS + 70_000, "main", 0)
    out, _ = lnk.flush(2 * MS)
    assert [(d.node, d.t_ns) for d in sorted(out)] == [
        ("mech", t0 + STOP), ("motor_left", t0 + STOP)
    ]


def test_receiver_at_another_baud_gets_framing_errors():
    lnk = bus({"mech": 57600})
    de(lnk, 0, "main", 1)
    for i in range(6):
        tx(lnk, 1000 + i * CHAR, "main", 0x00)
    de(lnk, 1000 + 6 * CHAR, "main", 0)
    out, _ = run(lnk)
    mech = [d.payload for d in out if d.node == "mech"]
    left = [d.payload for d in out if d.node == "motor_left"]
    assert mech and any(p[2] & LSR_FE for p in mech)
    assert len(left) == 6


def test_long_clean_traffic_prunes_history():
    lnk = bus()
    de(lnk, 0, "main", 1)
    for i in range(2000):
        tx(lnk, 1000 + i * CHAR, "main", i & 0xFF)
    out, _ = run(lnk, quanta=200)
    assert len(out) == 4000
    assert len(lnk._chars) < 5 and len(lnk._de_t) < 3


def test_a_cut_character_that_starts_at_a_quantum_cut_is_still_heard_from_its_start_bit():
    # The mechanism board's reply (117 647 baud) as a match produced it: the last
    # character starts in one quantum, is still on the wire at its end, and its
    # driver drops DE exactly as its stop bit ends. The receivers at 115 200 must
    # decode it from its own start bit, not from a falling edge inside it.
    lnk = make_link(SPEC, {}, seed=3)
    for node, baud in (("main", BAUD), ("mech", 117647), ("motor_left", BAUD)):
        lnk.feed(Record(0, RS485, "rs485", node, CFG, (0, baud, LCR_8N1)))
    recs = [Record(1_527_974, WIRE, "rs485", "mech", 0, (1, "de"))]
    recs += [Record(1_867_974 + i * 85_000, RS485, "rs485", "mech", 0, (v, 117647, LCR_8N1))
             for i, v in enumerate((0x00, 0x84))]
    recs.append(Record(2_037_974, WIRE, "rs485", "mech", 0, (0, "de")))
    out, _notes = run_quanta(lnk, 4, recs)
    assert [d.payload[1] for d in out if d.node == "main"] == [0x00, 0x84]


def test_de_dropped_at_txc_of_the_mechanism_boards_last_reply_byte_leaves_it_whole():
    # the AVR's 117 647 baud: 10 bits are 85 000.13 ns at the rounded rate, but the
    # chip ends the byte (TXC) at its integer frame time, 85 000 ns, and drops DE then
    avr = 117_647
    char = frame_time_ns(avr, LCR_8N1)
    lnk = bus({"main": avr, "motor_left": avr})
    de(lnk, 0, "mech", 1)
    lnk.feed(Record(1000, RS485, "rs485", "mech", 0, (0x5A, avr, LCR_8N1)))
    lnk.feed(Record(1000 + char, RS485, "rs485", "mech", 0, (0xA5, avr, LCR_8N1)))
    de(lnk, 1000 + 2 * char, "mech", 0)  # TXC of the last byte
    out, notes = run(lnk)
    assert notes == []  # neither byte cut nor garbled
    assert [d.payload for d in out if d.node == "main"] == [("rx", 0x5A, 0), ("rx", 0xA5, 0)]
    stop = (2 * 9 + 1) * 10**9 // (2 * avr)  # the stop-bit sample, 9.5 bit times, in whole ns
    assert [d.t_ns for d in out if d.node == "main"] == [1000 + stop, 1000 + char + stop]


class _PrunesEveryFlush(Rs485Link):
    """The link as it was before the prune could be skipped: a flush that does not take the idle
    bus's early return always prunes."""

    def flush(self, horizon_ns):
        self._fed += 1
        return super().flush(horizon_ns)


def _state(lnk) -> tuple:
    """Everything a prune reads or changes: the characters and DE timeline kept, and each node's
    characters and receiver."""
    def named(chars):  # a character ends with its sender's node object: compared by name
        return [c[:-1] + (c[-1].name,) for c in chars]

    nodes = tuple((named(n.chars), n.starts[:], n.rx.idle_from, n.rx.slow, tuple(n.rx.cfgs)) for n in lnk._order)
    return named(lnk._chars), lnk._next, lnk._de_t[:], lnk._de_m[:], nodes


_node = st.sampled_from(["main", "mech", "motor_left"])
_baud = st.sampled_from([9600, 57600, BAUD])
# a DE edge, a character (value, the sender's baud), or the node's receiver set to another baud
_what = st.one_of(st.booleans(), st.tuples(st.integers(0, 255), _baud), _baud.map(str))
_event = st.tuples(st.integers(0, 3 * MS), _node, _what)


@settings(max_examples=150, deadline=None)
@given(events=st.lists(_event, max_size=30), quantum=st.sampled_from([20_000, 50_000, 100_000, 250_000]))
def test_a_skipped_prune_is_one_that_would_have_found_nothing(events, quantum):
    """A flush with nothing fed since the last prune, nothing resolved and no receiver on the slow
    path skips its prune. Random traffic (DE edges at any instant, characters overlapping or cut,
    sent and heard at other bauds: the slow path), flushed every 20-250 us beside the same link pruning at
    every flush: after every flush the two hold the same characters, DE timeline and receivers'
    state, and return the same deliveries and annotations."""
    links = [cls(SPEC, make_link(SPEC, {}, seed=3).injector) for cls in (Rs485Link, _PrunesEveryFlush)]
    recs = [Record(0, RS485, "rs485", node, CFG, (0, BAUD, LCR_8N1)) for node in ("main", "mech", "motor_left")]
    for t, node, what in sorted(events, key=lambda e: e[0]):
        if isinstance(what, bool):
            recs.append(Record(t, WIRE, "rs485", node, 0, (int(what), "de")))
        elif isinstance(what, str):
            recs.append(Record(t, RS485, "rs485", node, CFG, (0, int(what), LCR_8N1)))
        else:
            recs.append(Record(t, RS485, "rs485", node, 0, (what[0], what[1], LCR_8N1)))
    i = 0
    for q in range(1, 4 * MS // quantum + 2):
        horizon = q * quantum
        while i < len(recs) and recs[i].t_ns < horizon:
            for lnk in links:
                lnk.feed(recs[i])
            i += 1
        skipping, pruning = (lnk.flush(horizon) for lnk in links)
        assert skipping == pruning
        assert _state(links[0]) == _state(links[1])


def test_a_character_on_the_wire_is_not_pruned_for_again_at_every_flush():
    """A 9600-baud character is on the wire for 1.04 ms: flushed every 100 us, the link prunes
    at the flush it is fed in (0.1 ms) and at the one it is resolved in (1.1 ms, its end being
    at 1.062 ms), not at the nine between, which have nothing new (the link pruned at every one
    of them before; the motor boxes' bus has a character on the wire most of a match), and at
    none after, the bus being idle."""
    slow_spec = {**SPEC, "nodes": SPEC["nodes"][:2]}
    lnk = make_link(slow_spec, {}, seed=3)
    for node in ("main", "mech"):
        lnk.feed(Record(0, RS485, "rs485", node, CFG, (0, 9600, LCR_8N1)))
    calls = []
    prune = lnk._prune
    lnk._prune = lambda h: (calls.append(h), prune(h))
    recs = [Record(10_000, WIRE, "rs485", "main", 0, (1, "de")),
            Record(20_000, RS485, "rs485", "main", 0, (0x55, 9600, LCR_8N1))]
    out, notes = run_quanta(lnk, 14, recs, quantum=100_000)
    assert [(d.node, d.payload[1]) for d in out] == [("mech", 0x55)] and not notes
    assert calls == [100_000, 1_100_000]

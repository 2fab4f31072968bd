"""UART link: byte timing, fast path, baud/format mismatch, full duplex."""

from robocon.bus.faults import FaultInjector
from robocon.bus.link import make_link
from robocon.bus.records import CFG, FRAMING, PARITY, UART, Record
from robocon.bus.serial_line import LCR_8N1, LSR_FE, LSR_PE, frame_time_ns
from robocon.bus.uart import UartLink
from robocon.units import MS, US
from tests.bus.linkrun import run_quanta

SPEC = {"name": "vision", "kind": "uart", "ends": ["main:UART0", "vision:COM1"]}
LCR_8E1 = 0x1B  # 8 data bits, even parity, 1 stop


def link():
    return make_link(SPEC, {}, seed=1)


def cfg(t, node, baud, lcr=LCR_8N1):
    return Record(t, UART, "vision", node, CFG, (0, baud, lcr))


def tx(t, node, value, baud=115200, lcr=LCR_8N1):
    return Record(t, UART, "vision", node, 0, (value, baud, lcr))


def send(lnk, data, t0=10_000, node="main", baud=115200, lcr=LCR_8N1, quanta=20):
    step = frame_time_ns(baud, lcr)
    for i, v in enumerate(data):
        lnk.feed(tx(t0 + i * step, node, v, baud, lcr))
    return run_quanta(lnk, quanta)


def test_byte_time_and_stop_bit_sample_at_115200():
    lnk = link()
    lnk.feed(cfg(0, "vision", 115200))
    out, notes = send(lnk, b"\x12\x34\x56")
    assert [d.payload for d in out] == [("rx", 0x12, 0), ("rx", 0x34, 0), ("rx", 0x56, 0)]
    assert all(d.node == "vision" and d.port == "COM1" for d in out)
    # stop bit sampled 9.5 bit times after the start bit; one byte every 10 bit times (86.8 us)
    assert out[0].t_ns == 10_000 + round(9.5 * 1e9 / 115200)
    assert out[1].t_ns - out[0].t_ns in (86_805, 86_806, 86_807)
    assert notes == []


def test_fast_path_delivers_in_feed_without_storing_levels():
    lnk = link()
    lnk.feed(cfg(0, "vision", 115200))
    lnk.feed(tx(1000, "main", 0xA5))
    rx = lnk._rx_of["main"]
    assert not rx.slow and rx.chars == []
    out, _ = lnk.flush(MS)
    assert out[0].payload == ("rx", 0xA5, 0)


def test_receiver_without_cfg_hears_nothing():
    out, notes = send(link(), b"abc")
    assert out == [] and notes == []


def test_baud_mismatch_57600_gives_framing_errors_and_wrong_bytes():
    lnk = link()
    lnk.feed(cfg(0, "vision", 57600))
    data = bytes([0x55, 0x00, 0xF0, 0x0F] * 4)
    out, notes = send(lnk, data)
    got = [d.payload for d in out]
    assert got, "a mismatch is never silence"
    assert any(p[2] & LSR_FE for p in got)
    assert [p[1] for p in got] != list(data)[: len(got)]
    assert any(n.flags & FRAMING for n in notes)
    assert all(n.src == "vision" and n.payload[1] == 57600 for n in notes)


def test_baud_mismatch_9600_receiver_spans_several_sent_characters():
    lnk = link()
    lnk.feed(cfg(0, "vision", 9600))
    out, _ = send(lnk, bytes(40))  # 0x00 at 115200: long low stretches
    got = [d.payload for d in out]
    assert got and got[0][2] & LSR_FE and sum(1 for p in got if p[2] & LSR_FE) >= 2
    # a 9600 character lasts ~1.04 ms: far fewer characters than were sent
    assert len(got) < 10
    assert all(b.t_ns - a.t_ns >= 9 * 1e9 / 9600 for a, b in zip(out, out[1:]))


def test_exact_mismatch_decode_of_one_char():
    # 0x00 at 115200 seen by a 38400 receiver (bits 3x as long): data bit i is
    # sampled at (1.5+i)*3 = 4.5, 7.5, 10.5 ... sender bit times; the sender is
    # low for bits 0..8 (start + 8 zeros) -> data bits 0, 0, then idle 1s -> 0xFC;
    # the stop sample falls on the idle line -> no framing error
    lnk = link()
    lnk.feed(cfg(0, "vision", 38400))
    out, notes = send(lnk, b"\x00")
    assert [d.payload for d in out] == [("rx", 0xFC, 0)]
    assert out[0].t_ns == 10_000 + round(9.5 * 1e9 / 38400)
    assert [n.payload for n in notes] == [(0xFC, 38400, LCR_8N1)]


def test_format_mismatch_parity_expected_but_not_sent():
    lnk = link()
    lnk.feed(cfg(0, "vision", 115200, LCR_8E1))
    out, notes = send(lnk, bytes([0x01, 0x03, 0x07, 0x80]))
    got = [d.payload for d in out]
    assert got
    assert any(p[2] & (LSR_PE | LSR_FE) for p in got)
    assert any(n.flags & (PARITY | FRAMING) for n in notes)


def test_matching_parity_format_is_clean():
    lnk = link()
    lnk.feed(cfg(0, "vision", 115200, LCR_8E1))
    out, notes = send(lnk, b"\x01\x03", lcr=LCR_8E1)
    assert [d.payload for d in out] == [("rx", 1, 0), ("rx", 3, 0)]
    assert notes == []


def test_full_duplex_directions_are_independent():
    lnk = link()
    lnk.feed(cfg(0, "main", 115200))
    lnk.feed(cfg(0, "vision", 115200))
    lnk.feed(tx(1000, "main", 0x11))
    lnk.feed(tx(1000, "vision", 0x22))
    lnk.feed(tx(1000 + 86_806, "vision", 0x33))
    out, _ = lnk.flush(MS)
    got = sorted((d.t_ns, d.node, d.port, d.payload[1]) for d in out)
    assert [g[1:] for g in got] == [
        ("main", "UART0", 0x22), ("vision", "COM1", 0x11), ("main", "UART0", 0x33)
    ]
    assert got[0][0] == got[1][0]


def test_slow_path_returns_to_fast_when_receiver_reconfigures():
    lnk = link()
    lnk.feed(cfg(0, "vision", 57600))
    out, _ = send(lnk, b"\x55\x55", quanta=1)
    assert out
    lnk.feed(cfg(2 * MS, "vision", 115200))
    lnk.feed(tx(3 * MS, "main", 0x42))
    out, _ = lnk.flush(4 * MS)
    assert [d.payload for d in out] == [("rx", 0x42, 0)]
    assert not lnk._rx_of["main"].slow


def test_uart_is_deterministic():
    """A link is a function of its records alone (what makes replay exact): neither the
    seed of a link without faults nor the quantum the hub flushes it at changes its output."""
    step = frame_time_ns(115200, LCR_8N1)
    recs = [tx(10_000 + i * step, "main", v) for i, v in enumerate(range(0, 250, 7))]

    def run(seed=5, quantum=MS):
        lnk = UartLink(SPEC, FaultInjector("vision", None, seed))
        lnk.feed(cfg(0, "vision", 9600))
        return run_quanta(lnk, 20 * MS // quantum, recs, quantum)

    first = run()
    assert first == run()
    # a 9600 receiver of 115200 characters: the slow path, with deliveries and annotations
    assert first[0] and first[1]
    assert run(seed=6) == first
    assert run(quantum=50 * US) == first
    assert run(quantum=5 * MS) == first


def test_samples_align_agrees_with_sampling_each_bit():
    """The fast path's rule holds exactly where per-bit sampling gets the sent byte."""
    from robocon.bus.serial_line import decode_levels, frame_bits, samples_align

    value = 0x5A
    for rx_baud in range(104_000, 128_000, 250):
        tx_baud = 115_200
        bits = frame_bits(value, LCR_8N1)
        bit = 1e9 / tx_baud

        def level_at(t, bits=bits, bit=bit):
            i = int(t // bit)
            return bits[i] if i < len(bits) else 0  # a next start bit right after the stop bit

        got, lsr, _ = decode_levels(level_at, 0.0, rx_baud, LCR_8N1)
        assert samples_align(tx_baud, rx_baud, LCR_8N1) == (got == value and lsr == 0), rx_baud


def test_avr_baud_2_percent_off_is_received_on_the_fast_path():
    # the mechanism board's 16 MHz USART runs at 117 647 baud against the main board's 115 200
    lnk = link()
    lnk.feed(cfg(0, "vision", 115200))
    out, notes = send(lnk, b"\x55\x00\xff\x81", baud=117647)
    assert [d.payload for d in out] == [("rx", v, 0) for v in b"\x55\x00\xff\x81"]
    assert notes == [] and not lnk._rx_of["main"].slow
    # back to back, each byte lands at the receiver's own stop-bit sample
    assert out[0].t_ns == 10_000 + round(9.5 * 1e9 / 115200)


def test_baud_6_percent_off_goes_slow_and_errs():
    lnk = link()
    lnk.feed(cfg(0, "vision", 115200))
    out, notes = send(lnk, b"\x55\x00\xff\x81", baud=122400)
    assert [d.payload for d in out] != [("rx", v, 0) for v in b"\x55\x00\xff\x81"]
    assert notes


def test_a_byte_read_right_at_a_baud_that_does_not_align_is_still_annotated():
    # 0xFF survives a 21 % faster receiver by luck (all ones); the link still says
    # the receiver was not at the sender's rate
    lnk = link()
    lnk.feed(cfg(0, "vision", 140000))
    out, notes = send(lnk, b"\xff")
    assert [d.payload for d in out] == [("rx", 0xFF, 0)]
    assert [n.payload for n in notes] == [(0xFF, 140000, LCR_8N1)]

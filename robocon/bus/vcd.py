"""Export a capture as signal-level waveforms (VCD) that sigrok and PulseView decode.

Every line is a 1-bit wire at the top level with a flat unique name (sigrok's
VCD reader ignores scopes and stops at the first multi-bit value):

    <link>_<node>_tx     UART / RS-485 transmit line of a node (idle 1)
    <link>_<node>_de     RS-485 driver enable of a node (idle 0), from WIRE "de"
    <link>_sck/_mosi/_miso   SPI clock (idle at CPOL) and data (idle 0)
    <link>_ssel_<slave>  SPI slave select (idle 1), from WIRE "ssel_<slave>";
                         synthesised low around each frame if the capture has
                         SPI frames on the link but no select edges
    <link>, <link>_<line>    a plain wire
    <link>               a PWM signal (idle 0), drawn from its PWM records

Characters are expanded with serial_line.frame_bits at their record's baud
from the record's time, each bit at the links' whole-ns edge (serial_line.bit_edges); SPI frames are clocked at the link's ``hz`` from the
wiring in the header (or the rate of the master's last clock record, bus/spi.py), bits MSB first placed per CPOL/CPHA. Configuration and
slave-load records and the links' annotations are not line activity
(decode.line_activity) and are skipped. A PWM record (duty, period_ns) is drawn as
the square wave it stands for: from the record's time, each period high for duty x
period and low for the rest (duty 0: low, duty 1: high, no edges), until the link's
next record or the capture's end (its end record's time, else its last record's);
sigrok's ``pwm`` decoder measures the duty back (tests/bus/test_vcd.py). A real
variable would be the other way to show a duty, but sigrok's VCD reader stops at the
first multi-bit value, and the square wave is what a logic analyser on the pin sees.
RADIO records (a radio link's packets, bus/radio.py) are not exported: they are no
wire a logic analyser could probe, and sigrok has no decoder for an nRF24L01 air
packet; ``robocon capture show`` lists them.

VCD time = capture time + LEAD_NS, so that no frame starts at time 0 (sigrok
drops one that does); the timescale is 10 ns, from which sigrok derives a
100 MHz sample rate - fine enough for SPI at 5.5296 MHz (9 samples a half
period). The export streams: two passes over the capture (the first finds the
signals, which VCD must declare up front) and a small heap that merges the
edges of records whose bits overlap the next record's start.
"""

import re
from heapq import heappop, heappush

from robocon.bus.capture import CaptureReader, wiring_links
from robocon.bus.decode import line_activity
from robocon.bus.records import CFG, PWM, RS485, SPI, UART, WIRE
from robocon.bus.serial_line import bit_edges, frame_bits
from robocon.units import MS, US, S

TIMESCALE_NS = 10
#: Idle time before the capture's time 0.
LEAD_NS = 1 * MS
#: Idle time after the last edge.
TAIL_NS = 100 * US
#: SCK drawn for an SPI link whose rate the header's wiring does not give (a damaged
#: header): the thesis's SPI clock, 11.0592 MHz x 4 / 8 (3.5.2).
DEFAULT_SPI_HZ = 5_529_600
SCOPE = "robocon"
#: The export's name beside a match's capture in the docs (``--vcd out/bus.vcd``): a new
#: match into the folder removes it with the match's own files (sim/match.run_files).
VCD_NAME = "bus.vcd"


def _flat(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]", "_", name)


def spi_clocks(header: dict) -> dict[str, float]:
    """SPI clock per link name from the header's wiring ``links`` entries."""
    return {entry["name"]: entry["hz"] for entry in wiring_links(header)
            if isinstance(entry.get("name"), str)
            and isinstance(entry.get("hz"), (int, float)) and not isinstance(entry["hz"], bool) and entry["hz"] > 0}


class _Signals:
    """Pass one: which 1-bit lines the capture needs, with their idle levels."""

    def __init__(self):
        self.idle: dict[str, int] = {}  # insertion order = declaration order
        self.spi_links_with_ssel: set[str] = set()
        self.last_t = 0  # the last record's time: where a PWM line's drawing ends

    def add(self, name: str, level: int) -> str:
        name = _flat(name)
        self.idle.setdefault(name, level)
        return name

    def scan(self, rec) -> None:
        t, kind, link, src, flags, p = rec
        if t > self.last_t:
            self.last_t = t
        if not line_activity(rec):
            return
        if kind == PWM:
            self.add(link, 0)
        elif kind == UART or kind == RS485:
            self.add(f"{link}_{src}_tx", 1)
            if kind == RS485:
                self.add(f"{link}_{src}_de", 0)
        elif kind == SPI:
            self.add(f"{link}_sck", (p[4] >> 1) & 1)
            self.add(f"{link}_mosi", 0)
            self.add(f"{link}_miso", 0)
            self.add(f"{link}_ssel_{p[2]}", 1)
        elif kind == WIRE:
            level, line = p
            if line == "de":
                self.add(f"{link}_{src}_de", 0)
            elif line.startswith("ssel_"):
                self.add(f"{link}_{line}", 1)
                self.spi_links_with_ssel.add(link)
            else:
                # a wire record is a level change, so the line was at the other level before
                self.add(f"{link}_{line}" if line else link, 1 - (level & 1))


def export_vcd(capture_path, out_path) -> dict[str, int]:
    """Write the VCD; returns the exported signals and their idle levels."""
    header = CaptureReader(capture_path).header
    signals = _Signals()
    for rec in CaptureReader(capture_path):
        signals.scan(rec)
    clocks = spi_clocks(header)
    end = CaptureReader(capture_path).read_end()
    end_t = end.get("t_ns") if isinstance(end, dict) else None
    end_t = max(signals.last_t, end_t) if isinstance(end_t, int) and not isinstance(end_t, bool) else signals.last_t
    from vcd import VCDWriter  # here: pyvcd's import (10 ms) is not every match's, which needs only VCD_NAME

    with open(out_path, "w", encoding="ascii") as f:
        comment = (
            f"robocon capture export: VCD time = capture time + {LEAD_NS} ns; "
            f"seed {header.get('seed')}"
        )
        writer = VCDWriter(f, timescale=f"{TIMESCALE_NS} ns", date="", comment=comment, check_values=False)
        variables = {}
        level = {}
        for name, idle in signals.idle.items():
            variables[name] = writer.register_var(SCOPE, name, "wire", size=1, init=idle)
            level[name] = idle
        _Edges(writer, variables, level, clocks, signals.spi_links_with_ssel, end_t).run(CaptureReader(capture_path))
    return dict(signals.idle)


class _Edges:
    """Pass two: records to time-ordered edges, merged through a small heap."""

    def __init__(self, writer, variables, level, clocks, links_with_ssel, end_t=0):
        self.writer = writer
        self.end_t = end_t + LEAD_NS
        # PWM lines: link -> [start of the next period not yet drawn, duty, period_ns, signal]
        self.pwm: dict[str, list] = {}
        self.variables = variables
        self.level = level
        self.clocks = clocks
        self.links_with_ssel = links_with_ssel
        self.heap: list[tuple[int, int, str, int]] = []
        self.seq = 0
        self.last_tick = 0
        # synthesised SSEL: per link, (tick, signal) of the rise still to come
        self.pending_rise: dict[str, tuple[int, str]] = {}

    def push(self, t_ns: float, name: str, value: int) -> None:
        self.seq += 1
        heappush(self.heap, (round(t_ns / TIMESCALE_NS), self.seq, name, value))

    def push_rise(self, tick: int, name: str) -> None:
        """A synthesised select going high again, at a time already in ticks."""
        self.seq += 1
        heappush(self.heap, (tick, self.seq, name, 1))

    def emit_before(self, tick: int) -> None:
        heap = self.heap
        level = self.level
        while heap and heap[0][0] < tick:
            t, _, name, value = heappop(heap)
            if level[name] != value:
                level[name] = value
                self.writer.change(self.variables[name], t, value)
                self.last_tick = t

    def run(self, records) -> None:
        for rec in records:
            t, kind, link, src, flags, p = rec
            if kind == SPI and flags & CFG and not p[2]:
                self.clocks[link] = p[0]  # the master's clock record: its SCK rate from here on
            if kind == PWM and line_activity(rec):
                self.pwm_state(t + LEAD_NS, link, p)
                continue
            if kind > WIRE or not line_activity(rec):
                continue
            t0 = t + LEAD_NS
            tick = round(t0 / TIMESCALE_NS)
            self.pwm_until(t0)
            keep_selected = None
            if kind == SPI and link not in self.links_with_ssel:
                ssel = _flat(f"{link}_ssel_{p[2]}")
                pending = self.pending_rise.get(link)
                if pending is not None and pending[1] == ssel and pending[0] >= tick:
                    keep_selected = self.pending_rise.pop(link)  # back to back: stays low
            for key, (rise, name) in list(self.pending_rise.items()):
                if rise < tick or kind == SPI and key == link:
                    self.push_rise(rise, name)
                    del self.pending_rise[key]
            self.emit_before(tick)
            if kind == UART or kind == RS485:
                self.character(t0, _flat(f"{link}_{src}_tx"), *p)
            elif kind == SPI:
                self.frame(t0, link, p, keep_selected)
            else:
                level, line = p
                if line == "de":
                    name = f"{link}_{src}_de"
                else:
                    name = f"{link}_{line}" if line else link
                self.push(t0, _flat(name), level & 1)
        for rise, name in self.pending_rise.values():
            self.push_rise(rise, name)
        self.pwm_until(self.end_t)
        self.emit_before(1 << 62)
        self.writer.close(self.last_tick + TAIL_NS // TIMESCALE_NS)

    def pwm_state(self, t0: int, link: str, p: tuple) -> None:
        """A PWM line takes a new duty at t0: draw it up to t0, then go on with the new one."""
        self.pwm_until(t0, link)
        duty, period = float(p[0]), int(p[1])
        self.pwm[link] = [t0, duty, period, _flat(link)]
        self.pwm_period(self.pwm[link], t0)

    def pwm_until(self, t_ns: float, only: str | None = None) -> None:
        """Draw the periods of every PWM line (or ``only``'s) that start before ``t_ns``; a
        period in progress at a new duty is cut there."""
        for link, state in self.pwm.items():
            if only is not None and link != only:
                continue
            start, duty, period, name = state
            if period <= 0 or duty <= 0.0 or duty >= 1.0:
                continue  # a constant line: drawn once, at its record
            while start < t_ns:
                self.push(start, name, 1)
                self.push(min(start + duty * period, t_ns) if only else start + duty * period, name, 0)
                start += period
            state[0] = start

    def pwm_period(self, state: list, t0: int) -> None:
        _, duty, period, name = state
        if period <= 0 or duty <= 0.0 or duty >= 1.0:
            self.push(t0, name, 1 if duty >= 1.0 else 0)

    def character(self, t0: int, tx: str, value: int, baud: int, lcr: int) -> None:
        # the link's own whole-ns edges (serial_line.bit_edges), not k * S / baud in floats,
        # whose rounding to the 10 ns timescale could fall on the other side of a tick
        for edge, b in zip(bit_edges(baud, lcr), frame_bits(value, lcr)):
            self.push(t0 + edge, tx, b)

    def frame(self, t0: int, link: str, p: tuple, keep_selected) -> None:
        mosi, miso, slave, bits, mode = p
        half = S / (2 * self.clocks.get(link, DEFAULT_SPI_HZ))
        cpol = (mode >> 1) & 1
        cpha = mode & 1
        sck, mo, mi = _flat(f"{link}_sck"), _flat(f"{link}_mosi"), _flat(f"{link}_miso")
        if link not in self.links_with_ssel:
            ssel = _flat(f"{link}_ssel_{slave}")
            if keep_selected is None:
                self.push(t0, ssel, 0)
            self.pending_rise[link] = (round((t0 + (2 * bits + 1) * half) / TIMESCALE_NS), ssel)
        self.push(t0, sck, cpol)
        for i in range(bits):
            shift = bits - 1 - i  # MSB first
            # The edges sit half a half-period inside the frame's time, so that a
            # select that the firmware moves at the frame's nominal start or end
            # (the same virtual time) never coincides with a sampling edge.
            lead = t0 + (2 * i + 0.5) * half
            trail = lead + half
            # CPHA 0: data valid before the leading (sampling) edge, changes on the trailing;
            # CPHA 1: data changes on the leading edge, sampled on the trailing.
            data_at = max(t0, lead - half) if cpha == 0 else lead
            self.push(data_at, mo, (mosi >> shift) & 1)
            self.push(data_at, mi, (miso >> shift) & 1)
            self.push(lead, sck, 1 - cpol)
            self.push(trail, sck, cpol)

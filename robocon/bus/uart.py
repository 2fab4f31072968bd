"""A point-to-point UART link: two independent directions (full duplex).

Each end's receiver decodes with *its own* configuration, the last ``cfg`` the
node announced (``("cfg", baud, lcr)``, fed as a CFG record). Until a node has
announced a configuration its receiver hears nothing: characters that reach it
before are lost without an annotation (a UART held in reset, or not yet set up
by firmware). Line format and timing come from ``bus/serial_line.py``.

Fast path: a character whose format equals the receiver's, whose baud is the
receiver's or close enough that every bit is sampled inside the sent bit
(``serial_line.samples_align``), and which starts while the receiver is idle,
is delivered as ``("rx", value, 0)`` at the receiver's stop-bit sample (start +
9.5 bit times for 8N1), without per-bit work. Anything else (a baud or format mismatch, a receiver still busy with a
character it mis-framed) puts that direction on the slow path: the sender's line
levels are rebuilt from its characters (``frame_bits``) and sampled at the
receiver's rate (``decode_levels``). A receiver start bit is any falling edge
while the receiver is idle (no false-start check at mid start bit: a mismatch
gives framing errors and wrong bytes, never silence); the receiver is idle again
from its stop-bit sample on, so a received character may span two sent ones.
The slow path returns to the fast path once the receiver has caught up with the
line. Slow-path characters that are not exactly a sent character (wrong value or
format, FE, PE; another but aligned baud is no error) are annotated:
``Record(t_start_bit, UART, link, receiver node, flags, (value_as_received,
receiver baud, receiver lcr))``.

The receiver machinery (``Receiver``, ``waveform``, ``decode_generic``,
``receive``) is shared with the RS-485 bus (``bus/rs485.py``).
"""

from bisect import bisect_left, bisect_right

from robocon.bus.link import Delivery, Link, parse_end
from robocon.bus.records import CFG, DROPPED, FRAMING, INJECTED, PARITY, UART, Record
from robocon.bus.serial_line import (
    LSR_BI,
    LSR_FE,
    LSR_PE,
    bit_edges,
    decode_levels,
    frame_bits,
    listen_ns,
    parity_enabled,
    samples_align,
    stop_sample_ns,
    word_length,
)


class Receiver:
    """One node's UART receiver as the link sees it: configuration history and state."""

    __slots__ = ("node", "port", "baud", "lcr", "stop_off", "listen_off", "cfgs", "idle_from", "slow", "chars")

    def __init__(self, node: str, port: str):
        self.node = node
        self.port = port
        self.baud = None  # current configuration (None: never announced)
        self.lcr = None
        self.stop_off = 0  # start edge to the stop-bit sample, rounded: when a character is delivered
        self.listen_off = 0  # start edge to when a falling edge may start the next (listen_ns)
        self.cfgs: list[tuple] = []  # (t, baud, lcr, stop_off, listen_off), oldest first
        self.idle_from = -1  # the receiver looks for a start bit from here on (ns)
        self.slow = False  # decoding this receiver needs the per-bit path
        self.chars: list[tuple] = []  # UART only: sender characters kept for the slow path

    def set_cfg(self, t: int, baud: int, lcr: int) -> bool:
        """Apply an announced configuration; True if it is the first one."""
        first = self.baud is None
        self.baud, self.lcr = baud, lcr
        self.stop_off = stop_sample_ns(baud, lcr)
        self.listen_off = listen_ns(baud, lcr)
        self.cfgs.append((t, baud, lcr, self.stop_off, self.listen_off))
        return first

    def cfg_at(self, t: int):
        for c in reversed(self.cfgs):
            if c[0] <= t:
                return c
        return None

    def forget_cfgs_before(self, t: int) -> None:
        cfgs = self.cfgs
        i = 0
        while i + 1 < len(cfgs) and cfgs[i + 1][0] <= t:
            i += 1
        if i:
            del cfgs[:i]


def same_rate(tx_baud: int, rx_baud: int | None, lcr: int) -> bool:
    """The receiver gets the sender's bits as sent: equal bauds, or aligned ones."""
    return tx_baud == rx_baud or (rx_baud is not None and samples_align(tx_baud, rx_baud, lcr))


def sent_exactly(chars, tf: int, value: int, lsr: int, baud: int, lcr: int) -> bool:
    """Is the character a receiver decoded from ``tf`` exactly one of the sent ``chars``
    (by start time)? Another baud whose samples align is no error."""
    for c in chars:
        if c[0] == tf:
            return lsr == 0 and c[4] == value and c[6] == lcr and same_rate(c[5], baud, lcr)
        if c[0] > tf:
            break
    return False


def tx_char(t0: int, value: int, baud: int, lcr: int) -> tuple:
    """A sent character for the slow path: (t0, t_end, bit edge offsets, bits, value, baud, lcr)."""
    edges = bit_edges(baud, lcr)
    return (t0, t0 + edges[-1], edges, frame_bits(value, lcr), value, baud, lcr)


def char_level(c: tuple, t: int) -> int:
    """The level a sent character puts on its driver's output at ``t`` (1 outside it)."""
    if c[0] <= t < c[1]:
        return c[3][bisect_right(c[2], t - c[0]) - 1]
    return 1


def char_breaks(c: tuple):
    t0 = c[0]
    return [t0 + e for e in c[2][:-1]]


def waveform(breaks, view, a: int, b: int) -> tuple[list, list]:
    """The piecewise-constant line ``view`` over [a, b): segment start times and levels.

    ``breaks`` are the times the line may change (whole ns, as every time here), so
    each segment's level is the level at its start.
    """
    times = [a] + sorted({t for t in breaks if a < t < b})
    return times, [view(t) for t in times]


#: A receiver's view of the line starts this long before the time it listens from
#: (``idle_from``), so that a start bit beginning exactly then is a falling edge.
LOOK_BACK_NS = 1


def decode_generic(rx: Receiver, times: list, levels: list, b: int, on_char) -> bool:
    """Decode ``rx``'s characters on a waveform, from ``rx.idle_from`` on.

    The waveform must begin before ``idle_from`` (``LOOK_BACK_NS``): only a change
    between two of its segments is an edge.

    Calls ``on_char(rx, t_start, t_stop_sample, value, lsr, baud, lcr)`` for
    each. Returns True when no start bit is left before ``b`` (caught up), False
    when a character whose stop sample lies beyond ``b`` is held back.
    """
    n = len(times)

    def level_at(t):
        return levels[bisect_right(times, t) - 1]

    i = max(1, bisect_left(times, rx.idle_from))
    while True:
        while i < n and not (levels[i - 1] and not levels[i]):
            i += 1
        if i >= n:
            return True
        tf = times[i]
        cfg = rx.cfg_at(tf)
        if cfg is None:  # not listening yet
            i += 1
            continue
        _, baud, lcr, off, listen = cfg
        if tf + listen > b:  # listen: one ns past the stop-bit sample (listen_ns)
            return False  # the stop bit is sampled where the line is not known yet
        value, lsr, _ = decode_levels(level_at, tf, baud, lcr)
        on_char(rx, tf, tf + off, value, lsr, baud, lcr)
        rx.idle_from = tf + listen
        i = max(1, bisect_left(times, rx.idle_from))


def receive(link: Link, kind: int, rx: Receiver, tf: int, end: int, value: int, lsr: int,
            baud: int, lcr: int, clean: bool, flags: int = 0) -> None:
    """Hand one decoded character to ``rx`` through the link's faults; annotate if not clean."""
    inj = link.injector
    if inj.active:
        if inj.dropped():
            link._notes.append(Record(tf, kind, link.name, rx.node,
                                      flags | INJECTED | DROPPED, (value, baud, lcr)))
            return
        mask = inj.flip_mask(word_length(lcr))
        if mask:
            value ^= mask
            if parity_enabled(lcr) and bin(mask).count("1") & 1:
                lsr ^= LSR_PE
            flags |= INJECTED
    link._out.append(Delivery(end, rx.node, rx.port, ("rx", value, lsr)))
    if lsr & LSR_FE:
        flags |= FRAMING
    if lsr & LSR_PE:
        flags |= PARITY
    if flags or not clean:
        link._notes.append(Record(tf, kind, link.name, rx.node, flags, (value, baud, lcr)))


def stuck_low_break(link: Link, kind: int, rx: Receiver, t: int) -> None:
    """A line stuck at 0 seen by a receiver that starts listening at ``t``: one break."""
    link._out.append(Delivery(t + rx.stop_off, rx.node, rx.port, ("rx", 0, LSR_FE | LSR_BI)))
    link._notes.append(Record(t, kind, link.name, rx.node, INJECTED | FRAMING, (0, rx.baud, rx.lcr)))


class UartLink(Link):
    """Two UART ends, ``spec["ends"] = ["main:UART0", "vision:COM1"]``."""

    kind = "uart"

    def __init__(self, spec: dict, injector):
        super().__init__(spec, injector)
        ends = spec["ends"]
        if len(ends) != 2:
            raise ValueError(f"uart link {self.name!r}: needs exactly two ends, got {ends!r}")
        (na, pa), (nb, pb) = (parse_end(e) for e in ends)
        if na == nb:
            raise ValueError(f"uart link {self.name!r}: both ends on node {na!r}")
        ra, rb = Receiver(na, pa), Receiver(nb, pb)
        self._rx_of = {na: rb, nb: ra}  # sender node -> receiver at the other end
        self._own = {na: ra, nb: rb}
        self._receivers = (ra, rb)
        # the fast path is taken only when no fault can touch a character
        self._clean = not injector.active and injector.stuck is None

    def feed(self, rec: Record) -> None:
        if rec.flags & CFG:
            rx = self._own[rec.src]
            _, baud, lcr = rec.payload
            if rx.set_cfg(rec.t_ns, baud, lcr) and self.injector.stuck == 0:
                stuck_low_break(self, UART, rx, rec.t_ns)
            return
        rx = self._rx_of[rec.src]
        value, baud, lcr = rec.payload
        t = rec.t_ns
        if self._clean and not rx.slow and lcr == rx.lcr and t >= rx.idle_from and same_rate(baud, rx.baud, lcr):
            rx.idle_from = t + rx.listen_off
            self._out.append(Delivery(t + rx.stop_off, rx.node, rx.port, ("rx", value, 0)))
            return
        self._feed_slow(rx, t, value, baud, lcr)

    def _feed_slow(self, rx: Receiver, t: int, value: int, baud: int, lcr: int) -> None:
        if self.injector.stuck is not None:
            self._notes.append(Record(t, UART, self.name, rx.node, INJECTED | DROPPED,
                                      (value, baud, lcr)))
            return
        if not rx.slow:
            if rx.baud is None:
                return  # not configured: hears nothing
            if lcr == rx.lcr and t >= rx.idle_from and same_rate(baud, rx.baud, lcr):
                rx.idle_from = t + rx.listen_off
                receive(self, UART, rx, t, t + rx.stop_off, value, 0, baud, lcr, True)
                return
            rx.slow = True
        rx.chars.append(tx_char(t, value, baud, lcr))

    def flush(self, horizon_ns: int):
        for rx in self._receivers:
            if rx.slow:
                self._decode(rx, horizon_ns)
        return super().flush(horizon_ns)

    def busy(self) -> bool:
        """A receiver on the slow path decodes again at every flush until it has caught up."""
        a, b = self._receivers
        return a.slow or b.slow

    def _decode(self, rx: Receiver, horizon: int) -> None:
        chars = rx.chars
        # the sender's levels are known up to the horizon and to the end of its last character
        b = max(horizon, chars[-1][1]) if chars else horizon
        if rx.idle_from < b:
            breaks = [t for c in chars for t in char_breaks(c)]

            def view(t):
                for c in chars:
                    if t < c[0]:
                        break
                    if t < c[1]:
                        return char_level(c, t)
                return 1

            times, levels = waveform(breaks, view, rx.idle_from - LOOK_BACK_NS, b)
            caught_up = decode_generic(rx, times, levels, b, self._on_char)
        else:
            caught_up = False
        if caught_up:
            chars.clear()
            rx.slow = False
        else:
            i = 0
            while i < len(chars) and chars[i][1] <= rx.idle_from:
                i += 1
            del chars[:i]
        rx.forget_cfgs_before(rx.idle_from)

    def _on_char(self, rx, tf, end, value, lsr, baud, lcr):
        clean = sent_exactly(rx.chars, tf, value, lsr, baud, lcr)
        receive(self, UART, rx, tf, end, value, lsr, baud, lcr, clean)

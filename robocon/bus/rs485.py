"""The half-duplex RS-485 bus (main UART1 with DE/RE on P0.10, the mechanism board,
the motor control boxes; DESIGN.md "Wiring", thesis ch. 3 on the serial bus).

One shared medium. The rules:

- A node drives the bus only while its DE is high (``Record(WIRE, (level, "de"))``;
  DE is low until the node first raises it). A character sent with DE low is not
  on the bus (annotation ``UNDRIVEN``).
- The bus level is the wired combination of the enabled drivers, dominant 0: an
  enabled driver that sends 1 (or is idle) loses against one that sends 0. With
  no driver enabled the fail-safe bias holds the bus at 1 (idle). Two drivers
  enabled at once while a character is on the bus is a ``COLLISION`` (both
  characters are then received as the combination, i.e. corrupted when they differ).
- DE dropped before the character's end (before TEMT) cuts it: from then on the
  bus is idle (1), so receivers decode a corrupted or truncated character (or a
  framing error): ``TRUNCATED``.
- A node's receiver is enabled while its DE is low (``re = "not_de"``: DE and /RE
  tied) or always (``re = "always"``: it hears its own echo). A disabled receiver's
  output is taken as idle (1). Every enabled receiver decodes the bus with its own
  configuration, with the UART rules of ``bus/uart.py`` (no cfg yet: hears nothing).

Because a DE edge or another driver may still come, a character is resolved only
once the horizon has passed its end. Fast path: DE of the sender high and nobody
else's across the whole character, no DE change inside it, the receiver idle and
configured alike (the same format, and a baud whose samples fall in the sent
bits, ``serial_line.samples_align``): delivered without per-bit work. Otherwise
the receiver's view of the bus is rebuilt as a waveform and decoded bit by bit.

Annotations: ``src = "bus"`` for a transmitted character that was undriven, cut
or collided (payload = the value as sent, the sender's baud and lcr; ``t`` its
start); ``src = receiver node`` for a received character that is not exactly
what was sent (payload = the value as received, that receiver's baud and lcr; ``t``
the receiver's start bit; flags FRAMING/PARITY/COLLISION/TRUNCATED/INJECTED/DROPPED).
"""

from bisect import bisect_left, bisect_right

from robocon.bus.link import Delivery, Link, parse_end
from robocon.bus.records import (
    CFG,
    COLLISION,
    DROPPED,
    INJECTED,
    RS485,
    TRUNCATED,
    UNDRIVEN,
    WIRE,
    Record,
)
from robocon.bus.uart import (
    LOOK_BACK_NS,
    Receiver,
    char_breaks,
    char_level,
    decode_generic,
    receive,
    same_rate,
    sent_exactly,
    stuck_low_break,
    tx_char,
    waveform,
)

_RE_MODES = ("not_de", "always")


class _Node:
    __slots__ = ("name", "bit", "always", "rx", "chars", "starts")

    def __init__(self, name: str, port: str, index: int, always: bool):
        self.name = name
        self.bit = 1 << index
        self.always = always
        self.rx = Receiver(name, port)
        self.chars: list[tuple] = []  # this node's characters still needed, in time order
        self.starts: list[int] = []

    def char_at(self, t: int):
        i = bisect_right(self.starts, t) - 1
        if i >= 0 and t < self.chars[i][1]:
            return self.chars[i]
        return None


class Rs485Link(Link):
    kind = "rs485"

    def __init__(self, spec: dict, injector):
        super().__init__(spec, injector)
        self._nodes: dict[str, _Node] = {}
        for i, n in enumerate(spec["nodes"]):
            name, port = parse_end(n["end"])
            re_mode = n.get("re", "not_de")
            if re_mode not in _RE_MODES:
                raise ValueError(
                    f"rs485 link {self.name!r}: node {name!r} re={re_mode!r} "
                    f"(known: {', '.join(_RE_MODES)})"
                )
            if name in self._nodes:
                raise ValueError(f"rs485 link {self.name!r}: node {name!r} listed twice")
            self._nodes[name] = _Node(name, port, i, re_mode == "always")
        self._order = list(self._nodes.values())
        self._receivers = [n.rx for n in self._order]
        # DE of all nodes as one timeline: change times and the mask of high DEs after each
        self._de_t: list[int] = []
        self._de_m: list[int] = []
        self._chars: list[tuple] = []  # uart.tx_char's (t0, t_end, edges, bits, value, baud, lcr) + (src,), by t0
        self._next = 0  # first character not yet resolved
        # records fed since the last prune. With none, no character resolved in this flush and no
        # receiver on the slow path, a prune would find what the last one left: the same characters
        # and DE timeline, receivers' idle_from already raised to its cut (the start of the first
        # unresolved character, or, with none, a horizon the kept characters had already ended by),
        # so it is skipped
        self._fed = 0

    # -- feeding ----------------------------------------------------------------
    def feed(self, rec: Record) -> None:
        node = self._nodes[rec.src]
        self._fed += 1
        if rec.kind == WIRE:
            level = rec.payload[0]
            m = self._de_m[-1] if self._de_m else 0
            m = (m | node.bit) if level else (m & ~node.bit)
            if self._de_t and self._de_t[-1] == rec.t_ns:
                self._de_m[-1] = m
            else:
                self._de_t.append(rec.t_ns)
                self._de_m.append(m)
            return
        if rec.flags & CFG:
            rx = node.rx
            _, baud, lcr = rec.payload
            if rx.set_cfg(rec.t_ns, baud, lcr):
                rx.idle_from = rec.t_ns
                if self.injector.stuck == 0:
                    stuck_low_break(self, RS485, rx, rec.t_ns)
            return
        value, baud, lcr = rec.payload
        c = tx_char(rec.t_ns, value, baud, lcr) + (node,)
        self._chars.append(c)
        node.chars.append(c)
        node.starts.append(rec.t_ns)

    # -- resolving ----------------------------------------------------------------
    def flush(self, horizon_ns: int):
        chars = self._chars
        slow = False
        for rx in self._receivers:
            if rx.slow:
                slow = True
                break
        if not chars and len(self._de_t) <= 1 and not slow:
            # an idle bus: nothing to resolve or forget (a receiver's idle_from left
            # behind only widens a later decode over idle line, which finds nothing)
            return super().flush(horizon_ns)
        i = first = self._next
        while i < len(chars) and chars[i][1] <= horizon_ns:
            self._resolve(chars[i])
            i += 1
        self._next = i
        for node in self._order:
            if node.rx.slow:
                self._decode(node, horizon_ns)
        # a receiver put on the slow path by this flush's _resolve has resolved a character (i != first)
        if slow or self._fed or i != first:
            self._prune(horizon_ns)
            self._fed = 0
        return super().flush(horizon_ns)

    def busy(self) -> bool:
        """A character not yet resolved (still on the wire at the last horizon) or a receiver on
        the slow path. Characters kept after they were resolved, for a later character's look
        back, and the DE timeline do not count: with neither of the two, and nothing fed (the
        last flush pruned, or took the idle bus's return), a flush resolves nothing, decodes
        nothing and skips its prune."""
        if self._next < len(self._chars):
            return True
        for rx in self._receivers:  # no generator: this runs after every flush of a busy bus
            if rx.slow:
                return True
        return False

    def _mask_index(self, t: int) -> int:
        return bisect_right(self._de_t, t) - 1

    def _resolve(self, c: tuple) -> None:
        t0, t_end, src = c[0], c[1], c[7]
        if self.injector.stuck is not None:
            self._notes.append(Record(t0, RS485, self.name, "bus", INJECTED | DROPPED, c[4:7]))
            return
        de_t, de_m = self._de_t, self._de_m
        i = self._mask_index(t0)
        m = de_m[i] if i >= 0 else 0
        steady = i + 1 >= len(de_t) or de_t[i + 1] >= t_end
        if steady and m == src.bit:  # the fast path: one driver, no DE edge inside
            inj_clean = not self.injector.active
            for node in self._order:
                rx = node.rx
                if rx.slow or (node is src and not node.always):
                    continue
                cfg = rx.cfg_at(t0)
                if cfg is None:
                    continue
                if cfg[2] == c[6] and t0 >= rx.idle_from and same_rate(c[5], cfg[1], c[6]):
                    end = t0 + cfg[3]
                    rx.idle_from = t0 + cfg[4]
                    if inj_clean:
                        self._out.append(Delivery(end, rx.node, rx.port, ("rx", c[4], 0)))
                    else:
                        receive(self, RS485, rx, t0, end, c[4], 0, cfg[1], cfg[2], True)
                else:
                    rx.slow = True
            return
        if steady and not m & src.bit:  # never driven: nobody hears it
            self._notes.append(Record(t0, RS485, self.name, "bus", UNDRIVEN, c[4:7]))
            return
        flags = 0 if m & src.bit else UNDRIVEN
        was = m
        j = i
        while True:
            if m & src.bit and m & ~src.bit:
                flags |= COLLISION
            if was & src.bit and not m & src.bit:
                flags |= TRUNCATED
            j += 1
            if j >= len(de_t) or de_t[j] >= t_end:
                break
            was, m = m, de_m[j]
        self._notes.append(Record(t0, RS485, self.name, "bus", flags, c[4:7]))
        for node in self._order:
            if node.rx.cfgs:
                node.rx.slow = True

    # -- the slow path ------------------------------------------------------------
    def _view(self, listener: _Node):
        de_t, de_m, nodes = self._de_t, self._de_m, self._order

        def view(t):
            i = bisect_right(de_t, t) - 1
            m = de_m[i] if i >= 0 else 0
            if m & listener.bit and not listener.always:
                return 1  # receiver disabled while driving
            for n in nodes:
                if m & n.bit:
                    c = n.char_at(t)
                    if c is not None and not char_level(c, t):
                        return 0
            return 1

        return view

    def _decode(self, node: _Node, b: int) -> None:
        rx = node.rx
        if rx.idle_from >= b:
            return
        a = rx.idle_from - LOOK_BACK_NS
        breaks = []
        for c in self._chars[self._first_live(a):]:
            if c[0] >= b:
                break
            if c[1] > a:
                breaks += char_breaks(c)
                breaks.append(c[1])
        k = bisect_right(self._de_t, a)
        breaks += self._de_t[k:bisect_left(self._de_t, b)]
        times, levels = waveform(breaks, self._view(node), a, b)
        if decode_generic(rx, times, levels, b, self._on_char):
            rx.slow = False

    def _first_live(self, t: int) -> int:
        """Index of the first character that may still be on the line at ``t``."""
        chars = self._chars
        i = 0
        while i < len(chars) and chars[i][1] <= t:
            i += 1
        return i

    def _on_char(self, rx, tf, end, value, lsr, baud, lcr):
        de_t, de_m = self._de_t, self._de_m
        i = self._mask_index(tf)
        m = de_m[i] if i >= 0 else 0
        flags = 0
        while True:
            if m & (m - 1):  # two drivers enabled at once
                flags |= COLLISION
            i += 1
            if i >= len(de_t) or de_t[i] > end:
                break
            fell = m & ~de_m[i]
            m = de_m[i]
            for n in self._order:
                if fell & n.bit and n.char_at(de_t[i]) is not None:
                    flags |= TRUNCATED
        clean = not flags and sent_exactly(self._chars, tf, value, lsr, baud, lcr)
        receive(self, RS485, rx, tf, end, value, lsr, baud, lcr, clean, flags)

    def _prune(self, horizon: int) -> None:
        """Forget characters and DE history no receiver can need again."""
        cut = self._chars[self._next][0] if self._next < len(self._chars) else horizon
        for node in self._order:
            rx = node.rx
            if rx.cfgs:
                if not rx.slow and rx.idle_from < cut:
                    # a fast-path receiver saw only idle line up to the first unresolved character
                    rx.idle_from = cut
                cut = min(cut, rx.idle_from)
        n = 0
        chars = self._chars
        while n < self._next and chars[n][1] <= cut:
            n += 1
        if n:
            del chars[:n]
            self._next -= n
            for node in self._order:
                k = 0
                while k < len(node.chars) and node.chars[k][1] <= cut:
                    k += 1
                if k:
                    del node.chars[:k]
                    del node.starts[:k]
        k = bisect_right(self._de_t, cut) - 1
        if k > 0:
            del self._de_t[:k]
            del self._de_m[:k]
        for node in self._order:
            node.rx.forget_cfgs_before(node.rx.idle_from)

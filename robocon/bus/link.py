"""The common interface of the link models in the hub (docs/ARCHITECTURE.md, "Records, links").

A link is a pure, deterministic function of the records fed to it: the hub calls
``feed(rec)`` with every record of the link in time order (node outputs:
characters, configurations, wire edges, SPI frames and loads), then at the end of
the quantum ``flush(horizon_ns)``, which returns

- deliveries ``Delivery(t_ns, node, port, payload)``: ``t_ns`` is the *physical*
  time the receiver gets it (the hub adds the lockstep latency and clamps);
  payloads are the chip input payloads of the ports table;
- annotation records for the capture (collisions, cut or garbled characters,
  injected faults). Their ``src`` is the receiving node for what a receiver got,
  or ``"bus"`` for what happened on a shared medium as a whole.

Records fed with ``t_ns < horizon_ns`` are all the link will ever be told about
that time; a link holds back what depends on the future (an RS-485 character
still on the wire at the horizon) and resolves it at a later flush. The hub flushes every
link at the first quantum (a stuck line's level is ready at time 0), then a link only in
a quantum it was fed in and after that while ``busy()`` says it holds something; the flush
of a link that is neither would return nothing.
"""

from typing import NamedTuple

from robocon.bus.faults import FaultInjector, LinkFaults
from robocon.bus.records import NOTE, Record


class Delivery(NamedTuple):
    t_ns: int
    node: str
    port: str
    payload: object


def parse_end(end: str) -> tuple[str, str]:
    """``"main:UART0"`` -> ``("main", "UART0")``."""
    node, sep, port = end.partition(":")
    if not sep or not node or not port:
        raise ValueError(f"link end {end!r} is not NODE:PORT")
    return node, port


class Link:
    """Base of the link models: a name, a fault injector, and the feed/flush protocol."""

    kind = ""

    def __init__(self, spec: dict, injector: FaultInjector):
        self.name = spec["name"]
        self.injector = injector
        self._out: list[Delivery] = []
        self._notes: list[Record] = []

    def feed(self, rec: Record) -> None:
        raise TypeError(f"{type(self).__name__} does not take records")

    def flush(self, horizon_ns: int) -> tuple[list[Delivery], list[Record]]:
        """Deliveries (sorted by time) and annotations resolved up to ``horizon_ns``."""
        out, notes = self._out, self._notes
        if not out and not notes:
            return _NOTHING
        self._out, self._notes = [], []
        if notes:  # one place marks every annotation, so nothing mistakes it for a node's output
            notes = [n._replace(flags=n.flags | NOTE) for n in notes]
        if len(out) > 1:
            out.sort(key=_t_of)
        return out, notes

    def busy(self) -> bool:
        """After a flush: whether the link holds something a later flush resolves with no new
        record (a character still on the wire at the horizon). The hub flushes a link only in
        a quantum it was fed in, and after that while it is busy; the flush of a link neither
        fed nor busy returns nothing and changes nothing, so skipping it changes no output.
        Here: never (what a plain link resolves, it resolves at its first flush)."""
        return False


_NOTHING = ((), ())


def _t_of(d: Delivery) -> int:
    return d.t_ns


def make_link(spec: dict, faults, seed: int) -> Link:
    """Build the link model for one wiring spec.

    ``faults`` is the command line's ``{link name: LinkFaults}`` (or one
    ``LinkFaults``, or None); ``seed`` the match seed.
    """
    from robocon.bus.pwm import PwmLink
    from robocon.bus.radio import RadioLink
    from robocon.bus.rs485 import Rs485Link
    from robocon.bus.spi import SpiLink
    from robocon.bus.uart import UartLink
    from robocon.bus.wire import WireLink

    kinds = {cls.kind: cls for cls in (UartLink, Rs485Link, SpiLink, WireLink, PwmLink, RadioLink)}
    name = spec.get("name")
    kind = spec.get("kind")
    if kind not in kinds:
        raise ValueError(f"link {name!r}: unknown kind {kind!r} (known: {', '.join(kinds)})")
    if isinstance(faults, dict):
        faults = faults.get(name)
    if faults is not None and not isinstance(faults, LinkFaults):
        raise TypeError(f"link {name!r}: faults must be LinkFaults, not {type(faults).__name__}")
    return kinds[kind](spec, FaultInjector(name, faults, seed))

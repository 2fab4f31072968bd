"""A radio channel shared by transceivers (the main board's nRF24L01 and the bridge car's).

``{"name": "partner_radio", "kind": "radio", "nodes": ["main:RF", "partner:RF"]}``: a
node's record ``Record(t, RADIO, link, src, 0, (channel, rate_bps, address, payload,
crc_bytes, pcf_bits))`` is a packet whose last bit left its antenna at ``t``
(chips/nrf24l01.py); it was on the air for its air time before (``air_ns``: preamble
1 byte, address, packet control field, payload, CRC, at the data rate). Every other
node of the link gets it at ``t`` (the hub adds its lockstep latency, as for every
link); whether the receiver takes it (its mode, channel, rate, address, width) is the
receiving chip's business. The sender does not hear itself.

Two packets on the same channel whose air times overlap collide: neither reaches
anyone, and each is annotated ``COLLISION`` (``src = "bus"``, payload the packet, ``t``
its end), as the RS-485 link notes its collisions. Packets on other channels never
interfere (adjacent-channel interference is not modelled).

A packet can only be resolved once every packet that could overlap it has been fed:
one ending within ``MAX_AIR_NS`` (the longest nRF24L01 packet) after it. A packet ending
that close to a quantum's end is therefore resolved at the next flush and delivered at
most one more quantum late (the hub clamps a late delivery to the next quantum).

Faults: ``drop`` loses a packet for every receiver (annotated ``INJECTED|DROPPED``,
``src = "bus"``); ``ber`` and ``stuck`` do not apply (a flipped bit fails the CRC:
that is a drop, and a radio has no line to stick).
"""

from robocon.bus.link import Delivery, Link, parse_end
from robocon.bus.records import COLLISION, DROPPED, INJECTED, RADIO, Record
from robocon.units import S

def air_time_ns(rate_bps: int, address_bytes: int, payload_bytes: int, crc_bytes: int, pcf_bits: int) -> int:
    """How long a packet is on the air: preamble (1 byte) + address + packet control field
    (Enhanced ShockBurst: 9 bits) + payload + CRC, at the data rate, in whole ns (nRF24L01 v2.0,
    7.3; the chip model, chips/nrf24l01.py, times its sends by it)."""
    bits = 8 * (1 + address_bytes + payload_bytes + crc_bytes) + pcf_bits
    return bits * S // rate_bps


#: The longest packet on the air: 1 Mbps, a 5-byte address, 32 bytes, a 2-byte CRC and the
#: packet control field: 329 bits, 329 us.
MAX_AIR_NS = air_time_ns(1_000_000, 5, 32, 2, 9)


def air_ns(packet: tuple) -> int:
    """How long ``packet`` (a RADIO record's payload) was on the air."""
    _channel, rate, address, payload, crc, pcf = packet
    return air_time_ns(rate, len(address), len(payload), crc, pcf)


class RadioLink(Link):
    kind = "radio"

    def __init__(self, spec: dict, injector):
        super().__init__(spec, injector)
        if injector.ber > 0.0 or injector.stuck is not None:
            raise ValueError(f"fault spec {injector.spec!r}: only drop applies to {self.kind} link {self.name!r}")
        ends = [parse_end(e) for e in spec["nodes"]]
        names = [node for node, _ in ends]
        if len(ends) < 2:
            raise ValueError(f"radio link {self.name!r}: a radio link joins two nodes or more")
        if len(set(names)) != len(names):
            raise ValueError(f"radio link {self.name!r}: a node is listed twice")
        self._ends = ends
        self._nodes = set(names)
        # packets fed and not yet resolved, in end order: [start, end, src, packet, collided]
        self._air: list[list] = []

    def feed(self, rec: Record) -> None:
        if rec.src not in self._nodes:
            raise ValueError(f"radio link {self.name!r}: {rec.src!r} is no node of the link")
        packet = tuple(rec.payload)
        air = air_ns(packet)
        if air > MAX_AIR_NS:
            raise ValueError(f"radio link {self.name!r}: a packet {air} ns on the air, longer than {MAX_AIR_NS} ns")
        start, end = rec.t_ns - air, rec.t_ns
        mine = [start, end, rec.src, packet, False]
        for other in self._air:  # fed in time order: every other one ended by now
            if other[1] > start and other[3][0] == packet[0]:
                other[4] = mine[4] = True
        self._air.append(mine)

    def flush(self, horizon_ns: int):
        air = self._air
        i = 0
        while i < len(air) and air[i][1] + MAX_AIR_NS <= horizon_ns:
            self._resolve(air[i])
            i += 1
        if i:  # and forgotten: a packet still to come ends at or after the horizon, so starts too late
            del air[:i]
        return super().flush(horizon_ns)

    def busy(self) -> bool:
        """Packets still in the air are resolved at a later flush."""
        return bool(self._air)

    def _resolve(self, p: list) -> None:
        _start, end, src, packet, collided = p
        if collided:
            self._notes.append(Record(end, RADIO, self.name, "bus", COLLISION, packet))
            return
        inj = self.injector
        if inj.active and inj.dropped():
            self._notes.append(Record(end, RADIO, self.name, "bus", INJECTED | DROPPED, packet))
            return
        self._out.extend(Delivery(end, node, port, packet) for node, port in self._ends if node != src)

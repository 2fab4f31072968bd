"""Test one board alone: its firmware, scripted peers on its ports, and everything it sent.

The harness is a small hub with one live board. What the board sends goes
through the real link models, so a scripted peer sees (and a test reads) exactly
what the board put on the wire; what a test feeds arrives through the links too,
or straight on a port::

    h = BoardHarness("nav")
    h.set_wire("main_ready", 1)                    # the main board says ready
    h.load_spi("nav_ssp", "gyro", gyro_frame.encode(1500))
    h.sample("encoders", (10, 1, 10, 1))           # the encoder board counts
    h.run_loop()                                   # one pass of the superloop
    h.firmware.angle, h.regs.T0IR, h.sent(link="nav_ssp")
"""

from robocon.bus.records import CFG, LOAD, RS485, SPI, UART, WIRE, Record
from robocon.bus.serial_line import frame_time_ns
from robocon.sim import wiring as wiring_mod
from robocon.sim.host import BoardHost
from robocon.sim.playback import PlaybackNode, PlaybackWorld, solo_hub
from robocon.units import MS, US, S


class HarnessError(AssertionError):
    pass


class BoardHarness:
    def __init__(self, board: str, *, wiring=None, seed: int = 0, rom=None, quantum_us: int = 100,
                 world_config: dict | None = None):
        self.wiring = wiring_mod.load(wiring) if not isinstance(wiring, dict) else wiring
        if board not in self.wiring["boards"]:
            raise HarnessError(f"no board {board!r} in the wiring")
        self.board = board
        self.host = BoardHost(board, self.wiring, seed, rom, world_config=world_config)
        self.firmware = self.host.firmware
        self.regs = self.host.chip.regs
        self.records: list[Record] = []
        self._world = PlaybackWorld()
        self.hub, self.peers = solo_hub(self.host, self.wiring, seed, None, quantum_us * US, self._world, self)

    # -- the capture side of the hub: keep everything ----------------------------
    def write_many(self, records) -> None:
        self.records.extend(records)

    # -- time ------------------------------------------------------------------------
    @property
    def now(self) -> int:
        return self.hub.now

    def run_until(self, t_ns: int) -> None:
        q = self.hub.quantum
        while self.hub.now < t_ns:
            self.hub.step(self.hub.now + q)

    def run_for(self, ns: int) -> None:
        self.run_until(self.hub.now + ns)

    def run_loop(self, n: int = 1, counter: str = "loops", limit_ns: int = 1 * S) -> None:
        """Run until the firmware's superloop counter has advanced ``n`` times."""
        target = getattr(self.firmware, counter) + n
        deadline = self.hub.now + limit_ns
        while getattr(self.firmware, counter) < target:
            if self.hub.now >= deadline:
                raise HarnessError(f"{self.board}: {counter} did not reach {target} within {limit_ns / MS:g} ms")
            self.hub.step(self.hub.now + self.hub.quantum)

    # -- feeding ---------------------------------------------------------------------
    def _at(self, t_ns):
        return self.hub.now if t_ns is None else t_ns

    def sample(self, port: str, values: tuple, t_ns: int | None = None) -> None:
        """Hand the board a sensor sample (as the world would) on a sensor port."""
        self._world.add((self._at(t_ns), self.board, port, tuple(values)))

    def set_wire(self, link: str, level: int, t_ns: int | None = None) -> None:
        """Drive a wire link into this board, as its driving board would."""
        spec = self._link(link)
        node = spec["from"].partition(":")[0]
        self._peer(node).add(Record(self._at(t_ns), WIRE, link, node, 0, (level, "")))

    def load_spi(self, link: str, slave: str, words, t_ns: int | None = None, bits: int = 16, mode: int = 0) -> None:
        """A remote SPI slave loads ``words`` into its transmit FIFO."""
        t = self._at(t_ns)
        peer = self._peer(slave if slave in self.peers else self._slave_node(link, slave))
        for w in words:
            peer.add(Record(t, SPI, link, peer.name, LOAD, (0, w, slave, bits, mode)))

    def send_serial(self, link: str, node: str, data: bytes, t_ns: int | None = None, baud: int = 115200,
                    lcr: int = 0x03, kind: int | None = None) -> None:
        """A peer sends ``data`` on a UART or RS-485 link, back to back at ``baud``."""
        spec = self._link(link)
        kind = kind if kind is not None else (RS485 if spec["kind"] == "rs485" else UART)
        peer = self._peer(node)
        t = self._at(t_ns)
        peer.add(Record(t, kind, link, node, CFG, (0, baud, lcr)))
        step = frame_time_ns(baud, lcr)
        for i, value in enumerate(data):
            peer.add(Record(t + i * step, kind, link, node, 0, (value, baud, lcr)))

    # -- reading -------------------------------------------------------------------
    def sent(self, link: str | None = None, kind: int | None = None, flags: int | None = None) -> list[Record]:
        """Every record this board sent, optionally of one link / kind / with flags set."""
        return [
            r for r in self.records
            if r.src == self.board and (link is None or r.link == link) and (kind is None or r.kind == kind)
            and (flags is None or r.flags & flags)
        ]

    def sent_bytes(self, link: str) -> bytes:
        """The characters this board transmitted on a serial link."""
        return bytes(r.payload[0] for r in self.sent(link) if r.kind in (UART, RS485) and not r.flags & CFG)

    # -- helpers ------------------------------------------------------------------
    def _link(self, name: str) -> dict:
        for spec in self.wiring["links"]:
            if spec["name"] == name:
                return spec
        raise HarnessError(f"no link {name!r} in the wiring")

    def _peer(self, node: str) -> PlaybackNode:
        if node not in self.peers:
            raise HarnessError(f"{node!r} is not a peer of {self.board}")
        return self.peers[node]

    def _slave_node(self, link: str, slave: str) -> str:
        for s in self._link(link)["slaves"]:
            if s["name"] == slave:
                return s["end"].partition(":")[0]
        raise HarnessError(f"no slave {slave!r} on {link}")

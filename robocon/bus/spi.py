"""SPI/SSP: the master-side endpoint (in the master board's process) and the hub-side link.

The nav board's SSP is master of the gyro board and the main board (DESIGN.md
"Wiring": 5.5296 MHz, mode 0); SSEL lines are nav GPIOs, active low.

Rules of a frame (``SpiMasterEndpoint.transfer``):

- Selected slaves are those whose SSEL reads 0 at the frame's start.
- A selected slave answers with what its shift register / TX FIFO holds then: a
  local device's ``exchange`` result, or a remote slave's oldest loaded word (the
  proxy's FIFO, fed by the slave's ``load`` announcements). An empty FIFO sends
  the last word that slave shifted out (0 before any) and flags ``UNLOADED``.
- No slave selected: MISO floats; it reads as all ones (the line's pull-up).
- Two or more selected: MISO is the wired-AND of their words, ``COLLISION``.
- Mode mismatch (mode = CPOL<<1|CPHA). In terms of the master's 2n clock edges, a
  party with CPHA=0 samples on the odd edges and changes data on the even ones
  (its first bit is out before edge 1); CPHA=1 changes on the odd edges and
  samples on the even ones. A slave whose CPOL differs from the master's sees the
  edges' roles swapped, so its effective phase is CPHA_s ^ CPOL_s ^ CPOL_m (modes
  0 and 3 agree, as do 1 and 2). When the effective phases differ, one party
  samples on the edge where the other changes its data; data change lags the
  clock edge (hold time), so the sampler gets the *previous* bit: that direction's
  word arrives shifted right by one bit, its MSB being the line's level before the
  frame (the last bit the driver sent in its previous frame, 0 at first). Which
  direction: master CPHA=0 -> the master's MISO is shifted; master CPHA=1 -> the
  slave's MOSI is shifted. The other direction is intact. (``sampled_word``.)
- A slave that has not announced its format is taken to match the master; a slave
  with another word length sees the frame in the master's length (words masked).
- A remote slave is taken to be a PL022 (the wiring's are the gyro and main boards'
  LPC213x SSPs). One whose own CPHA is 0 loads its shift register from its
  TX FIFO only when its select falls (UM10120 SSP chapter, from the PL022 TRM:
  with SPH = 0 the master must pulse SSEL high between words, "the slave select
  pin freezes the data in its serial peripheral register"). A further frame in the
  same selection shifts out what the register then holds, the MOSI word it took in
  during its previous frame, and uses up no loaded word. With CPHA = 1 every frame
  takes the next loaded word. The proxy knows the slave's phase from its ``cfg``
  announcements; what it shifts back is MOSI as sent, mode shift applied (a MOSI
  fault injected on the hub's side is not seen by the proxy).

The endpoint emits one frame record ``Record(now, SPI, link, master, flags, (mosi,
miso_as_master_got, slaves, bits, mode))`` where ``slaves`` is the selected slave
names joined by "+" ("" for none). The frame lasts ``bits`` periods of the
master's SCK rate. The link starts from the wiring's ``hz`` (the rate the
master's registers give after its start-up code); a frame at another rate (the
firmware set other dividers, or clocked before its PLL was up) is preceded by
the master's clock record ``Record(now, SPI, link, master, CFG, (hz, 0, "",
bits, mode))``, and the rate holds from there until the next one. A normal match,
whose masters clock at the wiring's rate, records none. Each remote slave is
delivered ``("frame", mosi_as_it_sampled, flags, hz, first)``, so that it can judge
whether it can follow that SCK (a PL022 slave at most PCLK/12), and ``first``: True
when no frame has reached that slave since its select last fell (the link follows the
master's ``ssel_<slave>`` wire records, in the order the master made them, so it
counts selections exactly as the master's endpoint does).

Faults (``bus/faults.py``): on the master side (the endpoint's injector, stream 1,
``master_injector``) ``drop`` loses a whole frame (no slave sees it, MISO floats:
all ones; the record is flagged ``INJECTED|DROPPED``), ``stuck`` and ``ber`` act on
MISO as the master samples it and on MOSI as a local slave samples it (the record
carries the MISO the master got, flagged ``INJECTED``); on the hub side
(``SpiLink``, stream 0) on MOSI as each remote slave gets it (an annotation per
slave). ``line=miso`` / ``line=mosi`` limits ``stuck`` and ``ber`` to that line.
"""

from collections import deque

from robocon.bus.faults import FaultInjector
from robocon.bus.link import Delivery, Link, parse_end
from robocon.bus.records import (
    CFG,
    COLLISION,
    DROPPED,
    INJECTED,
    LOAD,
    SPI,
    UNLOADED,
    WIRE,
    Record,
)
from robocon.units import S

MASTER_SHIFTED = 1  # the master's MISO arrives one bit late
SLAVE_SHIFTED = 2  # the slave's MOSI arrives one bit late
#: The random stream of the master-side injector (the hub's link uses stream 0).
MASTER_STREAM = 1


def master_injector(link: str, faults, seed: int) -> FaultInjector | None:
    """The master-side fault injector of SPI link ``link`` (``faults``: its LinkFaults, or
    None); None when the link has no faults."""
    if faults is None:
        return None
    return FaultInjector(link, faults, seed, MASTER_STREAM)


def mismatch(master_mode: int, slave_mode: int) -> int:
    """0 when the modes sample compatibly, else which side's input is shifted."""
    cpol_m, cpha_m = master_mode >> 1, master_mode & 1
    phase_s = (slave_mode & 1) ^ (slave_mode >> 1) ^ cpol_m
    if phase_s == cpha_m:
        return 0
    return MASTER_SHIFTED if cpha_m == 0 else SLAVE_SHIFTED


def sampled_word(word: int, bits: int, shifted: bool, prev_bit: int) -> int:
    """What a sampler gets of ``word`` (MSB first); ``shifted``: one bit late."""
    mask = (1 << bits) - 1
    if not shifted:
        return word & mask
    return ((prev_bit & 1) << (bits - 1)) | ((word & mask) >> 1)


def announcement(rec: Record) -> tuple:
    """A remote slave's ``load`` or ``cfg`` record as its master's endpoint takes it
    (``SpiMasterEndpoint.on_remote``): ``("load", word)`` or ``("cfg", bits, mode)``."""
    if rec.flags & LOAD:
        return ("load", rec.payload[1])
    return ("cfg", rec.payload[3], rec.payload[4])


class _Slave:
    __slots__ = ("name", "device", "fifo", "mode", "last", "selected", "fresh", "shift")

    def __init__(self, name: str, device, selected: bool):
        self.name = name
        self.device = device  # None for a remote slave's proxy
        self.fifo: deque[int] = deque()
        self.mode = getattr(device, "spi_mode", None)  # None: matches the master
        self.last = 0  # last word shifted out on MISO
        self.selected = selected
        self.fresh = True  # no frame since the select fell (a frame needs a selection: True at first)
        self.shift = 0  # a remote slave's shift register after its last frame: the MOSI it took in


class SpiMasterEndpoint:
    """The SPI bus as the master chip sees it; called synchronously at each frame start.

    ``emit(rec)`` records the frame (None: a bus that never leaves the board, whose
    frames are not recorded), ``now() -> int`` gives the master's virtual time.
    ``ssel_level(slave) -> 0/1`` reads a slave's select line (active low) when the
    slave is added; from then on the host reports every change with
    ``ssel_changed``, so a frame start costs no pin reads. A local device has
    ``select(level)``, ``exchange(mosi, bits, mode, hz) -> miso`` (hz: the SCK rate, for a
    device with a clock limit of its own) and optionally
    ``spi_mode`` (its own CPOL<<1|CPHA; absent: matches the master).
    """

    def __init__(self, link_name: str, master_node: str, *, emit, ssel_level, now, injector=None, hz=None):
        self.link = link_name
        self.master = master_node
        self._emit = emit
        self._ssel = ssel_level
        self._now = now
        self.injector = injector  # master-side faults (None: none)
        self._hz = hz  # the SCK rate the link knows (the wiring's, then the last announced); None: not told
        self._slaves: dict[str, _Slave] = {}
        self._selected: list[_Slave] = []
        self._names = ""  # the selected slaves' names joined by "+"
        self._by_selection: dict[tuple, tuple] = {}  # who is selected -> (_selected, _names)
        self._last_mosi_bit = 0
        self._miso = 0  # the last frame's MISO, as _exchange leaves it

    def add_local_slave(self, name: str, device) -> None:
        self._add(name, device)

    def add_remote_slave(self, name: str) -> None:
        self._add(name, None)

    def _add(self, name: str, device) -> None:
        if name in self._slaves:
            raise ValueError(f"spi link {self.link!r}: slave {name!r} added twice")
        self._slaves[name] = _Slave(name, device, not self._ssel(name))
        self._by_selection.clear()
        self._reselect()

    def _reselect(self) -> None:
        key = tuple(s.selected for s in self._slaves.values())
        cached = self._by_selection.get(key)
        if cached is None:
            chosen = [s for s in self._slaves.values() if s.selected]
            cached = self._by_selection[key] = (chosen, "+".join(s.name for s in chosen))
        self._selected, self._names = cached

    def on_remote(self, name: str, payload: tuple) -> None:
        """A remote slave's announcement delivered by the hub: ("load", w) or ("cfg", bits, mode)."""
        slave = self._slaves[name]
        if payload[0] == "load":
            slave.fifo.append(payload[1])
        else:
            slave.mode = payload[2]

    def ssel_changed(self, name: str, level: int) -> None:
        """The host reports an SSEL pin change; a local device sees its chip select."""
        slave = self._slaves[name]
        if slave.selected == (not level):
            return
        slave.selected = not level
        if not level:
            slave.fresh = True
        self._reselect()
        if slave.device is not None:
            slave.device.select(level)

    def transfer(self, mosi: int, bits: int, mode: int, hz) -> int:
        mask = (1 << bits) - 1
        mosi &= mask
        if hz != self._hz and self._hz is not None and self._emit is not None:
            self._hz = hz  # the link learns the new rate before the frame clocked at it
            self._emit(Record(self._now(), SPI, self.link, self.master, CFG, (hz, 0, "", bits, mode)))
        inj = self.injector
        if inj is None:
            flags = self._exchange(mosi, mosi, bits, mode, mask, hz)
        else:
            flags = self._transfer_faulty(inj, mosi, bits, mode, mask, hz)
        miso = self._miso
        if self._emit is not None:
            self._emit(Record(self._now(), SPI, self.link, self.master, flags,
                              (mosi, miso, self._names, bits, mode)))
        return miso

    def _transfer_faulty(self, inj, mosi: int, bits: int, mode: int, mask: int, hz) -> int:
        """``_exchange`` through the master-side faults: the frame lost whole, or MOSI to local
        slaves and MISO corrupted. Leaves MISO as the master got it in ``_miso``."""
        if inj.dropped():
            self._miso = mask  # no slave was selected: MISO floats
            return INJECTED | DROPPED
        local_mosi = mosi
        if any(s.device is not None for s in self._selected) and inj.on("mosi"):
            local_mosi = inj.sampled(mosi, bits)
        flags = self._exchange(mosi, local_mosi, bits, mode, mask, hz)
        if local_mosi != mosi:
            flags |= INJECTED
        if inj.on("miso"):
            got = inj.sampled(self._miso, bits)
            if got != self._miso:
                self._miso = got
                flags |= INJECTED
        return flags

    def _exchange(self, mosi: int, local_mosi: int, bits: int, mode: int, mask: int, hz) -> int:
        """Shift one frame with the selected slaves; leaves MISO in ``_miso``, returns the flags.
        ``local_mosi`` is MOSI as a slave on this board samples it."""
        flags = 0
        miso = mask  # floating MISO reads as ones
        selected = self._selected
        for s in selected:
            late = 0 if s.mode is None or s.mode == mode else mismatch(mode, s.mode)
            if s.device is not None:
                seen = (sampled_word(local_mosi, bits, True, self._last_mosi_bit) if late == SLAVE_SHIFTED
                        else local_mosi)
                word = s.device.exchange(seen, bits, mode, hz) & mask
            else:
                if not s.fresh and not (mode if s.mode is None else s.mode) & 1:
                    word = s.shift & mask  # CPHA = 0, SSEL held low: the register was not reloaded
                elif s.fifo:
                    word = s.fifo.popleft() & mask
                else:
                    word = s.last & mask
                    flags |= UNLOADED
                s.fresh = False
                s.shift = sampled_word(mosi, bits, late == SLAVE_SHIFTED, self._last_mosi_bit)
            miso &= sampled_word(word, bits, True, s.last) if late == MASTER_SHIFTED else word
            s.last = word
        if len(selected) > 1:
            flags |= COLLISION
        self._last_mosi_bit = local_mosi & 1
        self._miso = miso
        return flags


class SpiLink(Link):
    """The hub side: frames to remote slaves, slaves' loads and formats to the master."""

    kind = "spi"

    def __init__(self, spec: dict, injector):
        super().__init__(spec, injector)
        self.master, _ = parse_end(spec["master"])
        self._hz = spec["hz"]  # the master's SCK rate: the wiring's until the master announces another
        self._period = S / self._hz
        self._ends: dict[str, tuple[str, str]] = {}  # remote slave name -> (node, port)
        self._by_node: dict[str, str] = {}
        self._modes: dict[str, int] = {}
        self._targets: dict[str, list] = {}  # a frame's selected names -> its remote slaves
        self._ssel: dict[str, str] = {}  # the master's wire record line "ssel_<slave>" -> remote slave
        self._low: dict[str, bool] = {}  # remote slave -> its select is low (idle high: pull-up)
        self._fresh: dict[str, bool] = {}  # remote slave -> no frame since its select fell
        for sl in spec["slaves"]:
            if sl.get("local"):
                continue  # a device on the master's board is answered in the master's process
            node, port = parse_end(sl["end"])
            if node != self.master:
                self._ends[sl["name"]] = (node, port)
                self._by_node[node] = sl["name"]
                self._ssel[f"ssel_{sl['name']}"] = sl["name"]
                self._low[sl["name"]] = False
                self._fresh[sl["name"]] = True
        self._last_mosi_bit = 0

    def feed(self, rec: Record) -> None:
        if rec.kind == WIRE:
            # an SSEL edge: the master's endpoint follows its pins itself; a remote slave is
            # told with its next frame whether a selection began
            name = self._ssel.get(rec.payload[1])
            if name is not None:
                low = not rec.payload[0]
                if low and not self._low[name]:
                    self._fresh[name] = True
                self._low[name] = low
            return
        if rec.flags & (LOAD | CFG):
            mosi, _, slave, _, mode = rec.payload
            if rec.src == self.master:  # the master's clock record: its SCK rate from here on
                self._hz = mosi
                self._period = S / mosi
                return
            slave = slave or self._by_node[rec.src]
            if not rec.flags & LOAD:
                self._modes[slave] = mode
            self._out.append(Delivery(rec.t_ns, self.master, f"{self.name}.{slave}", announcement(rec)))
            return
        if rec.flags & DROPPED:
            return  # the master's endpoint lost the frame: no slave saw it (bus/faults.py)
        mosi, _, names, bits, mode = rec.payload
        end_t = rec.t_ns + round(bits * self._period)
        flags = rec.flags & (COLLISION | UNLOADED)
        inj = self.injector
        mask = (1 << bits) - 1
        line = mosi
        stuck = inj.stuck is not None and inj.on("mosi")
        if stuck:
            line = mask if inj.stuck else 0  # every slave samples the stuck line
        targets = self._targets.get(names)
        if targets is None:
            targets = self._targets[names] = self._targets_of(names)
        flip = inj.ber > 0.0 and inj.on("mosi") and not stuck  # a stuck line has no bits to flip (faults.sampled)
        fresh = self._fresh
        for name, end in targets:
            first = fresh[name]
            fresh[name] = False
            slave_mode = self._modes.get(name, mode)
            late = 0 if slave_mode == mode else mismatch(mode, slave_mode)
            got = sampled_word(line, bits, late == SLAVE_SHIFTED, self._last_mosi_bit)
            f = flags
            if flip or line != mosi:
                if flip:
                    got ^= inj.flip_mask(bits)
                if got != sampled_word(mosi, bits, late == SLAVE_SHIFTED, self._last_mosi_bit):
                    f |= INJECTED
                    self._notes.append(Record(rec.t_ns, SPI, self.name, end[0], INJECTED,
                                              (got,) + rec.payload[1:]))
            self._out.append(Delivery(end_t, end[0], end[1], ("frame", got, f, self._hz, first)))
        self._last_mosi_bit = line & 1

    def _targets_of(self, names: str) -> list:
        """The remote slaves (name, (node, port)) among a frame's selected ``names``."""
        return [(name, self._ends[name]) for name in names.split("+") if names and name in self._ends]


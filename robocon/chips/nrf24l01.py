"""Nordic nRF24L01 2.4 GHz transceiver, an SPI slave (nRF24L01 Product Specification v2.0).

The main board has one on its SPI0 (docs/PARTNER.md), the bridge car another
(sim/devices.py). The board wires it: ``select(level)`` is CSN (0 = selected),
``exchange(mosi, bits, mode, hz) -> miso`` one frame clocked by the master (SPI mode
0, ``spi_mode``; SCK at most 8 MHz: a frame clocked faster is taken a bit late both
ways, the garbage model of chips/ads1255.py; a frame of 16 bits is two bytes),
``set_ce(level)`` the CE pin, ``on_irq(level)`` the IRQ pin, active low (the board
passes e.g. ``gpio1.drive`` of an input pin). The air side is the chip's port
(``port``, "RF" by default): a packet the chip sends is emitted there at the time
its last bit has left the antenna, as ``(channel, rate_bps, address, payload,
crc_bytes, pcf_bits)`` (``address`` the TX_ADDR bytes LSByte first as the registers
hold them, ``address`` and ``payload`` bytes; ``pcf_bits`` 9 for an Enhanced
ShockBurst packet, 0 for a ShockBurst one); a packet delivered there is received,
or not, by the rules below at the time it is delivered (the link's latency put it
there: the chip takes it as having been on the air for its air time before).

SPI (Table 16): every command starts with CSN falling; the first MISO byte is
STATUS as it was when CSN fell; data bytes LSByte first. R_REGISTER 000AAAAA,
W_REGISTER 001AAAAA (one to five bytes; a write cut short leaves the MSBytes; only
in power down and the standby modes: in RX or TX mode, TX and RX settling included,
the write is ignored, each data byte counted in ``refused_writes``), R_RX_PAYLOAD 0x61 (the
payload at the head of the RX FIFO, removed when CSN rises after at least one of its
bytes was clocked), W_TX_PAYLOAD 0xA0 (1 to 32 bytes, taken when CSN rises; into a
full TX FIFO it is lost, ``lost_uploads``), FLUSH_TX 0xE1, FLUSH_RX 0xE2,
REUSE_TX_PL 0xE3, NOP 0xFF. The v2.0 features behind ACTIVATE (R_RX_PL_WID,
W_ACK_PAYLOAD, W_TX_PAYLOAD_NOACK, DYNPD, FEATURE) stay deactivated as after reset:
their reads give zeros, their writes nothing, and ACTIVATE 0x73, which would turn
them on, is not modelled (``NotModelled``). Any other command byte is no nRF24L01
command: a firmware fault.

Registers (Table 23, reset values in ``RESET_VALUES``): CONFIG 0x00, EN_AA 0x01,
EN_RXADDR 0x02, SETUP_AW 0x03, SETUP_RETR 0x04, RF_CH 0x05, RF_SETUP 0x06 (RF_DR:
0 = 1 Mbps, 1 = 2 Mbps), STATUS 0x07 (RX_DR, TX_DS, MAX_RT write 1 to clear; RX_P_NO
the pipe of the RX FIFO's head, 7 when empty; TX_FULL), OBSERVE_TX 0x08, CD 0x09,
RX_ADDR_P0..P5 0x0A-0x0F (P2..P5 their LSByte only, the rest P1's), TX_ADDR 0x10,
RX_PW_P0..P5 0x11-0x16, FIFO_STATUS 0x17. Reserved bits read 0.

States (6.1, Table 12, Table 13 timing):
- power down (PWR_UP = 0): the reset state; SPI works, registers are kept.
- start-up: PWR_UP written 1 starts the crystal, standby-I Tpd2stby = 1.5 ms later.
  CE is looked at when standby-I is reached (the datasheet asks for CE low until
  then; a CE already high acts from that moment).
- standby-I: CE low, or a PTX whose CE has been high for less than Thce.
- RX: PWR_UP = 1, PRIM_RX = 1, CE = 1; the receiver listens Tstby2a = 130 us after
  it entered (RX settling), until CE falls.
- TX: PWR_UP = 1, PRIM_RX = 0, a payload in the TX FIFO (or TX_REUSE) and CE high
  for Thce = 10 us: the packet goes on the air Tstby2a = 130 us after CE rose (TX
  settling) and stays there for its air time (below). A CE pulse shorter than Thce
  starts nothing (assumed: the datasheet only gives the minimum; ``short_pulses``).
  When the packet is out, TX_DS rises (no auto-acknowledgement: "sent" is all the
  chip knows) and the payload leaves the TX FIFO (unless TX_REUSE); then with CE
  low: standby-I; with CE high: the next payload, again after 130 us of TX settling
  (our reading: each packet is preceded by TX settling), or standby-II.
- standby-II: a PTX with CE high and nothing to send; a payload uploaded then goes
  out 130 us after CSN rises.

A packet on the air lasts ``air_time_ns``: preamble 1 byte + address (SETUP_AW: 3,
4 or 5 bytes) + the 9-bit packet control field (Enhanced ShockBurst only) + payload
+ CRC (0, 1 or 2 bytes) at the data rate. The packet is ShockBurst (no packet
control field) when EN_AA = 0x00 and SETUP_RETR's ARC = 0, as for the nRF2401
compatibility the datasheet describes; else Enhanced ShockBurst. CRC: EN_CRC, forced
on while any EN_AA bit is set; CRCO 0 = 1 byte, 1 = 2 bytes.

Reception: only in RX mode, listening since at least the packet's air time; on our
RF_CH, at our data rate, with our CRC length and packet format; to an address (of
our address width) of an enabled pipe (EN_RXADDR); with exactly the pipe's static
width RX_PW_Px (0: pipe not used). Then the payload goes into the 3-level RX FIFO
(full: the packet is discarded, 6.1.4) and RX_DR rises. What kept a packet out is
counted in ``rejected`` by reason. Two packets that overlap on the air are the
link's business (bus/radio.py), not the receiver's.

IRQ is low while RX_DR, TX_DS or MAX_RT is set and not masked in CONFIG.

Not modelled, and refused where a firmware would rely on it:
- Auto-acknowledgement and auto-retransmit (EN_AA, SETUP_RETR): an ACK must come
  back within the PTX's ARD window (250 us and up), but every delivery between
  boards costs a lockstep quantum (about 1 ms), so no ACK could ever be in time.
  A TX with ENAA_P0 set (EN_AA bit 0: the PTX would wait for an ACK) and RX mode
  with EN_AA set on an enabled pipe (the PRX would send one) raise ``NotModelled``
  naming EN_AA. Firmware must write EN_AA = 0x00 and SETUP_RETR = 0x00, as drivers
  of a no-ack link do; MAX_RT then never rises and OBSERVE_TX stays 0.
- Carrier detect: a packet reaches the chip only once it has ended, so the model cannot say
  when a carrier is on the channel. CD reads 0 outside RX mode, where the part's is 0 too;
  read in RX mode it raises ``NotModelled`` naming CD (a firmware that sensed the channel
  before sending would otherwise always find it free).
- The ACTIVATE features (above); power-on reset time (the chip is ready at once).
"""

from collections import deque

from robocon.bus.radio import air_time_ns
from robocon.chips.core import FirmwareFault, NotModelled  # noqa: F401 (nrf.NotModelled)
from robocon.units import US

# -- commands (Table 16) ------------------------------------------------------------------
R_REGISTER, W_REGISTER = 0x00, 0x20
R_RX_PAYLOAD, W_TX_PAYLOAD = 0x61, 0xA0
FLUSH_TX, FLUSH_RX, REUSE_TX_PL, NOP = 0xE1, 0xE2, 0xE3, 0xFF
ACTIVATE, ACTIVATE_KEY = 0x50, 0x73
R_RX_PL_WID, W_ACK_PAYLOAD, W_TX_PAYLOAD_NOACK = 0x60, 0xA8, 0xB0  # deactivated after reset

# -- registers (Table 23) -------------------------------------------------------------------
CONFIG, EN_AA, EN_RXADDR, SETUP_AW, SETUP_RETR, RF_CH, RF_SETUP, STATUS = range(8)
OBSERVE_TX, CD = 0x08, 0x09
RX_ADDR_P0, RX_ADDR_P1, RX_ADDR_P2, RX_ADDR_P3, RX_ADDR_P4, RX_ADDR_P5 = range(0x0A, 0x10)
TX_ADDR = 0x10
RX_PW_P0, RX_PW_P1, RX_PW_P2, RX_PW_P3, RX_PW_P4, RX_PW_P5 = range(0x11, 0x17)
FIFO_STATUS = 0x17
N_REGISTERS = 0x18

#: Reset values (Table 23); the 5-byte registers as integers, LSByte the low byte. STATUS's
#: RX_P_NO and TX_FULL and all of FIFO_STATUS are read from the FIFOs' state (``status``,
#: ``fifo_status``): their entries here are what empty FIFOs read as.
RESET_VALUES = {
    CONFIG: 0x08,
    EN_AA: 0x3F,
    EN_RXADDR: 0x03,
    SETUP_AW: 0x03,
    SETUP_RETR: 0x03,
    RF_CH: 0x02,
    RF_SETUP: 0x0F,
    STATUS: 0x0E,
    OBSERVE_TX: 0x00,
    CD: 0x00,
    RX_ADDR_P0: 0xE7E7E7E7E7,
    RX_ADDR_P1: 0xC2C2C2C2C2,
    RX_ADDR_P2: 0xC3,
    RX_ADDR_P3: 0xC4,
    RX_ADDR_P4: 0xC5,
    RX_ADDR_P5: 0xC6,
    TX_ADDR: 0xE7E7E7E7E7,
    RX_PW_P0: 0x00,
    RX_PW_P1: 0x00,
    RX_PW_P2: 0x00,
    RX_PW_P3: 0x00,
    RX_PW_P4: 0x00,
    RX_PW_P5: 0x00,
    FIFO_STATUS: 0x11,
}
WIDE = (RX_ADDR_P0, RX_ADDR_P1, TX_ADDR)  # the 5-byte registers
#: Bits a W_REGISTER may set (the rest reserved "only 0 allowed", or read-only).
WRITABLE = {CONFIG: 0x7F, EN_AA: 0x3F, EN_RXADDR: 0x3F, SETUP_AW: 0x03, SETUP_RETR: 0xFF,
            RF_CH: 0x7F, RF_SETUP: 0x1F, **{RX_PW_P0 + i: 0x3F for i in range(6)},
            **{RX_ADDR_P2 + i: 0xFF for i in range(4)}}

# CONFIG bits
MASK_RX_DR, MASK_TX_DS, MASK_MAX_RT, EN_CRC, CRCO, PWR_UP, PRIM_RX = 0x40, 0x20, 0x10, 0x08, 0x04, 0x02, 0x01
# STATUS bits
RX_DR, TX_DS, MAX_RT, TX_FULL = 0x40, 0x20, 0x10, 0x01
IRQ_FLAGS = RX_DR | TX_DS | MAX_RT
RX_P_NO_EMPTY = 0x07
# FIFO_STATUS bits
FIFO_TX_REUSE, FIFO_TX_FULL, FIFO_TX_EMPTY, FIFO_RX_FULL, FIFO_RX_EMPTY = 0x40, 0x20, 0x10, 0x02, 0x01
# RF_SETUP
RF_DR = 0x08
DATA_RATES = {0: 1_000_000, RF_DR: 2_000_000}  # RF_DR -> bits per second
#: SETUP_AW -> address width in bytes (00 is illegal)
ADDRESS_WIDTHS = {0x01: 3, 0x02: 4, 0x03: 5}

# -- timing (Table 13) and limits ---------------------------------------------------------
TPD2STBY_NS = 1_500 * US  # power down -> standby-I (crystal start-up)
TSTBY2A_NS = 130 * US  # standby -> RX or TX settling
THCE_NS = 10 * US  # minimum CE high to start a TX
SCK_MAX_HZ = 8_000_000
FIFO_LEVELS = 3
MAX_PAYLOAD = 32
PCF_BITS = 9  # Enhanced ShockBurst packet control field

# states
POWER_DOWN, START_UP, STANDBY_I, STANDBY_II, RX, TX = (
    "power down", "start-up", "standby-I", "standby-II", "RX", "TX")
#: The states a W_REGISTER is executed in ("power down or standby modes only").
WRITABLE_STATES = (POWER_DOWN, START_UP, STANDBY_I, STANDBY_II)


class Nrf24l01:
    spi_mode = 0  # CPOL = 0, CPHA = 0 (8.3); the bus garbles another mode

    def __init__(self, mcu, on_irq=None, port: str = "RF"):
        self.mcu = mcu
        self.on_irq = on_irq
        self.port = port
        mcu.add_port(port, self._air_in)
        self.irq = 1
        self.ce = 0
        self.selected = False
        self.state = POWER_DOWN
        self.regs = [0] * N_REGISTERS
        self.wide = {reg: bytearray(5) for reg in WIDE}
        for reg, value in RESET_VALUES.items():
            if reg in WIDE:
                self.wide[reg][:] = value.to_bytes(5, "little")
            else:
                self.regs[reg] = value
        self.tx_fifo: deque[bytes] = deque()
        self.rx_fifo: deque[tuple[int, bytes]] = deque()  # (pipe, payload)
        self.tx_reuse = False
        self._last_tx: bytes | None = None
        self._ev = None  # the pending state event (start-up end, Thce check, TX end)
        self._ce_rise = 0
        self._rx_since = None  # in RX mode: when the receiver starts listening
        self._tx = None  # in TX mode: (the FIFO entry being sent, the packet)
        self._cmd = None  # the command of this selection (None: the next byte is one)
        self._index = 0
        self._upload = bytearray()
        self._status_out = 0
        # what the firmware did that the chip ignored, and what came over the air and was not received
        self.refused_writes = 0
        self.lost_uploads = 0
        self.short_pulses = 0
        self.rejected: dict[str, int] = {}
        self.sent = 0
        self.received = 0

    # -- derived configuration ---------------------------------------------------------------
    def _aw(self) -> int:
        try:
            return ADDRESS_WIDTHS[self.regs[SETUP_AW] & 0x03]
        except KeyError:
            raise FirmwareFault("nRF24L01: SETUP_AW = 0x00 is illegal (3, 4 or 5 bytes: 0x01..0x03)") from None

    def rate_bps(self) -> int:
        return DATA_RATES[self.regs[RF_SETUP] & RF_DR]

    def crc_bytes(self) -> int:
        if not (self.regs[CONFIG] & EN_CRC or self.regs[EN_AA]):  # EN_CRC is forced high by any EN_AA bit
            return 0
        return 2 if self.regs[CONFIG] & CRCO else 1

    def pcf_bits(self) -> int:
        """The packet control field: none in ShockBurst (EN_AA = 0 and ARC = 0), 9 bits else."""
        return 0 if not self.regs[EN_AA] and not self.regs[SETUP_RETR] & 0x0F else PCF_BITS

    def pipe_address(self, pipe: int) -> bytes:
        aw = self._aw()
        if pipe == 0:
            return bytes(self.wide[RX_ADDR_P0][:aw])
        base = bytes(self.wide[RX_ADDR_P1][:aw])
        if pipe == 1:
            return base
        return bytes((self.regs[RX_ADDR_P0 + pipe],)) + base[1:]

    def status(self) -> int:
        head = self.rx_fifo[0][0] if self.rx_fifo else RX_P_NO_EMPTY
        full = TX_FULL if len(self.tx_fifo) >= FIFO_LEVELS else 0
        return (self.regs[STATUS] & IRQ_FLAGS) | head << 1 | full

    def fifo_status(self) -> int:
        v = FIFO_TX_REUSE if self.tx_reuse else 0
        v |= FIFO_TX_FULL if len(self.tx_fifo) >= FIFO_LEVELS else 0
        v |= FIFO_TX_EMPTY if not self.tx_fifo else 0
        v |= FIFO_RX_FULL if len(self.rx_fifo) >= FIFO_LEVELS else 0
        v |= FIFO_RX_EMPTY if not self.rx_fifo else 0
        return v

    def listening(self) -> bool:
        return self.state == RX and self.mcu.now >= self._rx_since

    # -- pins ----------------------------------------------------------------------------------
    def _set_irq(self) -> None:
        level = 0 if self.regs[STATUS] & IRQ_FLAGS & ~self.regs[CONFIG] else 1
        if level != self.irq:
            self.irq = level
            if self.on_irq is not None:
                self.on_irq(level)

    def set_ce(self, level: int) -> None:
        level = 1 if level else 0
        if level == self.ce:
            return
        self.ce = level
        state = self.state
        if level:
            if state == STANDBY_I:
                self._ce_rose()
            return
        if state == RX:
            self.state, self._rx_since = STANDBY_I, None
        elif state == STANDBY_II:
            self.state = STANDBY_I
        elif state == STANDBY_I and self._ev is not None:  # a pulse shorter than Thce
            self._cancel()
            self.short_pulses += 1
        # TX: the packet is finished first (_tx_end looks at CE); power down, start-up: nothing

    def _ce_rose(self) -> None:
        """CE is high in standby-I (it rose, or was high when standby-I was reached)."""
        self._ce_rise = self.mcu.now
        if self.regs[CONFIG] & PRIM_RX:
            self._start_rx()
        else:
            self._ev = self.mcu.at(self.mcu.now + THCE_NS, self._ce_held, None)

    def _cancel(self) -> None:
        self.mcu.cancel(self._ev)
        self._ev = None

    # -- state machine -------------------------------------------------------------------------
    def _standby(self, _arg=None) -> None:
        """The crystal has started: standby-I, then whatever CE asks for."""
        self._ev = None
        self.state = STANDBY_I
        if self.ce:
            self._ce_rose()

    def _ce_held(self, _arg) -> None:
        """CE has been high for Thce in standby-I (a PTX)."""
        self._ev = None
        if self._payload_ready():
            self._start_tx(self._ce_rise)
        else:
            self.state = STANDBY_II

    def _payload_ready(self) -> bool:
        return bool(self.tx_fifo) or (self.tx_reuse and self._last_tx is not None)

    def _start_rx(self) -> None:
        aa = self.regs[EN_AA] & self.regs[EN_RXADDR]
        if aa:
            raise NotModelled(
                f"nRF24L01: RX mode with EN_AA = {self.regs[EN_AA]:#04x} on enabled pipes (EN_RXADDR = "
                f"{self.regs[EN_RXADDR]:#04x}): the chip would acknowledge each packet, and auto-acknowledgement "
                "is not modelled (every cross-board delivery costs a lockstep quantum, longer than the ACK "
                "window); write EN_AA = 0x00 and SETUP_RETR = 0x00")
        self._aw()
        self.state = RX
        self._rx_since = self.mcu.now + TSTBY2A_NS

    def _start_tx(self, settle_from: int) -> None:
        """TX settling began at ``settle_from``; the packet goes on the air 130 us after it."""
        if self.regs[EN_AA] & 0x01:
            raise NotModelled(
                f"nRF24L01: TX with EN_AA = {self.regs[EN_AA]:#04x} (ENAA_P0 set): the chip would wait for an "
                "auto-acknowledgement on pipe 0, and auto-acknowledgement and auto-retransmit are not modelled "
                "(every cross-board delivery costs a lockstep quantum, longer than the ACK window); write "
                "EN_AA = 0x00 and SETUP_RETR = 0x00")
        if self.tx_reuse and self._last_tx is not None:
            entry, payload = None, self._last_tx  # REUSE_TX_PL: the last payload sent, again
        else:
            entry = payload = self.tx_fifo[0]
        aw = self._aw()
        packet = (self.regs[RF_CH], self.rate_bps(), bytes(self.wide[TX_ADDR][:aw]), bytes(payload),
                  self.crc_bytes(), self.pcf_bits())
        self.state = TX
        self._tx = (entry, packet)
        end = settle_from + TSTBY2A_NS + air_time_ns(packet[1], aw, len(payload), packet[4], packet[5])
        self._ev = self.mcu.at(end, self._tx_end, None)

    def _tx_end(self, _arg) -> None:
        self._ev = None
        entry, packet = self._tx
        self._tx = None
        self.mcu.emit(self.port, packet)
        self.sent += 1
        self._last_tx = packet[3]
        if entry is not None and self.tx_fifo and self.tx_fifo[0] is entry:
            self.tx_fifo.popleft()  # sent: it leaves the FIFO (a FLUSH_TX meanwhile took it already)
        self.regs[STATUS] |= TX_DS
        self._set_irq()
        if not self.ce:
            self.state = STANDBY_I
        elif self._payload_ready():
            self._start_tx(self.mcu.now)
        else:
            self.state = STANDBY_II

    # -- the air --------------------------------------------------------------------------------
    def _reject(self, why: str) -> None:
        self.rejected[why] = self.rejected.get(why, 0) + 1

    def _air_in(self, packet) -> None:
        channel, rate, address, payload, crc, pcf = packet
        air = air_time_ns(rate, len(address), len(payload), crc, pcf)
        if self.state != RX or self._rx_since > self.mcu.now - air:
            return self._reject("not listening")
        if channel != self.regs[RF_CH]:
            return self._reject("channel")
        if rate != self.rate_bps():
            return self._reject("data rate")
        if crc != self.crc_bytes() or pcf != self.pcf_bits():
            return self._reject("packet format")
        pipe = next((p for p in range(6) if self.regs[EN_RXADDR] >> p & 1 and self.pipe_address(p) == address),
                    None)
        if pipe is None:
            return self._reject("address")
        if self.regs[RX_PW_P0 + pipe] != len(payload):
            return self._reject("payload width")
        if len(self.rx_fifo) >= FIFO_LEVELS:
            return self._reject("RX FIFO full")
        self.rx_fifo.append((pipe, bytes(payload)))
        self.received += 1
        self.regs[STATUS] |= RX_DR
        self._set_irq()

    # -- SPI ------------------------------------------------------------------------------------
    def select(self, level: int) -> None:
        if not level:
            self.selected = True
            self._status_out = self.status()  # shifted out with the command byte (Table 16 note)
            self._cmd, self._index = None, 0
            self._upload = bytearray()
            return
        self.selected = False
        cmd, n = self._cmd, self._index
        self._cmd = None
        if cmd == W_TX_PAYLOAD and self._upload:
            self._take_upload(bytes(self._upload))
        elif cmd == R_RX_PAYLOAD and n and self.rx_fifo:
            self.rx_fifo.popleft()

    def exchange(self, mosi: int, bits: int = 8, mode: int = 0, hz: float = 0.0) -> int:
        if bits % 8:
            raise FirmwareFault(f"nRF24L01: a {bits}-bit SPI frame: the chip counts whole bytes")
        late = hz > SCK_MAX_HZ  # SCK too fast: each bit taken a bit late, both ways
        mosi = (mosi & ((1 << bits) - 1)) >> late
        miso = 0
        for k in range(bits // 8 - 1, -1, -1):  # MSB first: the high byte is the first on the line
            miso = miso << 8 | self._byte(mosi >> 8 * k & 0xFF)
        return miso >> late

    def _byte(self, b: int) -> int:
        cmd = self._cmd
        if cmd is None:
            self._command(b)
            return self._status_out
        i = self._index
        self._index = i + 1
        kind = cmd & 0xE0 if cmd < 0x40 else cmd
        if kind == R_REGISTER:
            return self._read_byte(cmd & 0x1F, i)
        if kind == W_REGISTER:
            self._write_byte(cmd & 0x1F, i, b)
        elif cmd == R_RX_PAYLOAD:
            payload = self.rx_fifo[0][1] if self.rx_fifo else b""
            return payload[i] if i < len(payload) else 0
        elif cmd == W_TX_PAYLOAD:
            if i < MAX_PAYLOAD:
                self._upload.append(b)
        elif cmd == ACTIVATE and i == 0 and b == ACTIVATE_KEY:
            raise NotModelled("nRF24L01: ACTIVATE 0x73 (R_RX_PL_WID, W_ACK_PAYLOAD, W_TX_PAYLOAD_NOACK, "
                              "dynamic payload length) is not modelled")
        return 0  # R_RX_PL_WID while deactivated: zeros; write data bytes: MISO not specified

    def _command(self, b: int) -> None:
        self._cmd = b
        if b < 0x40 or b in (R_RX_PAYLOAD, W_TX_PAYLOAD, NOP, ACTIVATE, R_RX_PL_WID, W_TX_PAYLOAD_NOACK) \
                or b & 0xF8 == W_ACK_PAYLOAD:
            return
        if b == FLUSH_TX:
            self._guard_reuse("FLUSH_TX")
            self.tx_fifo.clear()
            self.tx_reuse = False
        elif b == FLUSH_RX:
            self.rx_fifo.clear()
        elif b == REUSE_TX_PL:
            if self.state == TX:
                raise FirmwareFault("nRF24L01: REUSE_TX_PL during a transmission (Table 16: must not)")
            self.tx_reuse = True
        else:
            raise FirmwareFault(f"nRF24L01: {b:#04x} is no command (Table 16)")

    def _guard_reuse(self, what: str) -> None:
        if self.tx_reuse and self.state == TX:
            raise FirmwareFault(f"nRF24L01: {what} ends TX payload reuse during a transmission (Table 16: must not)")

    def _take_upload(self, payload: bytes) -> None:
        """W_TX_PAYLOAD done (CSN rose)."""
        self._guard_reuse("W_TX_PAYLOAD")
        self.tx_reuse = False
        if len(self.tx_fifo) >= FIFO_LEVELS:
            self.lost_uploads += 1
            return
        self.tx_fifo.append(payload)
        if self.state == STANDBY_II:  # CE is high and a PTX waits for a payload
            self._start_tx(self.mcu.now)

    def _read_byte(self, reg: int, i: int) -> int:
        if reg in WIDE:
            return self.wide[reg][i] if i < 5 else 0
        if i or reg >= N_REGISTERS:  # a 1-byte register's further bytes, the deactivated feature registers: 0
            return 0
        if reg == STATUS:
            return self.status()
        if reg == FIFO_STATUS:
            return self.fifo_status()
        if reg == CD and self.state == RX:
            raise NotModelled("nRF24L01: CD (carrier detect) is not modelled: the model hears a packet only "
                              "once it has ended, so it cannot say when the channel is busy")
        return self.regs[reg]

    def _write_byte(self, reg: int, i: int, v: int) -> None:
        if self.state not in WRITABLE_STATES:
            self.refused_writes += 1  # "executable in power down or standby modes only"
            return
        if reg in WIDE:
            if i < 5:
                self.wide[reg][i] = v
            return
        if i:
            return
        if reg == STATUS:
            self.regs[STATUS] &= ~(v & IRQ_FLAGS)  # write 1 to clear
            self._set_irq()
        elif reg == CONFIG:
            self._write_config(v & WRITABLE[CONFIG])
        elif reg in WRITABLE:
            if RX_PW_P0 <= reg <= RX_PW_P0 + 5 and v & WRITABLE[reg] > MAX_PAYLOAD:
                raise FirmwareFault(f"nRF24L01: RX_PW_P{reg - RX_PW_P0} = {v & WRITABLE[reg]}: a pipe takes 1 to "
                                    f"{MAX_PAYLOAD} bytes (0: not used)")
            self.regs[reg] = v & WRITABLE[reg]
        # OBSERVE_TX, CD and FIFO_STATUS are read-only; 0x18..0x1F deactivated or reserved

    def _write_config(self, v: int) -> None:
        old = self.regs[CONFIG]
        self.regs[CONFIG] = v
        self._set_irq()  # the mask bits
        if not v & PWR_UP:
            if self.state != POWER_DOWN:
                self._cancel()
                self.state = POWER_DOWN
            return
        if self.state == POWER_DOWN:
            self.state = START_UP
            self._ev = self.mcu.at(self.mcu.now + TPD2STBY_NS, self._standby, None)
            return
        if (old ^ v) & PRIM_RX and self.ce and self.state in (STANDBY_I, STANDBY_II):
            self._cancel()  # a pending Thce check of the PTX it was
            if v & PRIM_RX:
                self._start_rx()
            else:
                self.state = STANDBY_I
                self._ce_rose()

    def report(self) -> dict:
        return {"state": self.state, "sent": self.sent, "received": self.received,
                "rejected": dict(self.rejected), "refused_writes": self.refused_writes,
                "lost_uploads": self.lost_uploads, "short_pulses": self.short_pulses}


"""LPC213x system control: the PLL and the VPB divider that make CCLK and PCLK (UM10120
chapter 3, "Phase Locked Loop" and "VPB divider"), and the MAM and SCS registers
start-up code writes.

After reset the PLL is off and unconnected, CCLK is the crystal's Fosc and VPBDIV =
0 gives PCLK = CCLK / 4. Start-up code sets the PLL up as UM10120 describes: write
PLLCFG (MSEL = M - 1 in bits 4:0, PSEL in bits 6:5
for P = 1, 2, 4, 8) and PLLCON = PLLE, feed (0xAA then 0x55: PLLCON and PLLCFG
take effect only at a valid feed, whose two writes UM10120 wants on consecutive VPB
cycles, "which implies that interrupts must be disabled": the 0x55 the very next register
write of the chip after the 0xAA, at the same instant, else the feed is void: a write to any
other register between voids it, and so does an interrupt taken between, whose handler
writes at least VICVectAddr; register reads between are not counted, a leniency of the
model), wait for PLOCK in PLLSTAT, then PLLCON = PLLE |
PLLC and feed again: from then on CCLK = M x Fosc. The current controlled
oscillator runs at Fcco = CCLK x 2 x P, which must lie in 156..320 MHz, and CCLK must
lie in 10..60 MHz ("PLL frequency calculation"); connecting a PLL outside those ranges is a
firmware fault, as the part would run out of specification. So is a feed that changes
PLLCFG while the PLL is connected: the loop loses lock while the core runs from it,
and the start-up sequence disconnects first (PLLCON = 0, feed) to reconfigure. Lock is reported at
once after the enabling feed (UM10120 gives no lock time to model), and PLLC
connects the PLL only at a feed that finds it already enabled and locked
("otherwise, the oscillator clock is used directly"): enabling and connecting in
one feed leaves CCLK = Fosc. VPBDIV = 1 gives PCLK = CCLK, 2 gives CCLK / 2; 3 is
reserved and a write of it keeps the old setting.

``on_clock(pclk_hz)`` is called whenever PCLK changes, so that every peripheral
that counts PCLK (UART divisors, timers, PWM, SPI0, SSP, watchdog) works from the
registers; nothing recomputes it per byte.
"""

from robocon.chips.core import FirmwareFault
from robocon.chips.registers import stored

PLLE, PLLC = 0x01, 0x02
PLOCK = 0x400
FEED_1, FEED_2 = 0xAA, 0x55
FCCO_MIN_HZ, FCCO_MAX_HZ = 156_000_000, 320_000_000
CCLK_MIN_HZ, CCLK_MAX_HZ = 10_000_000, 60_000_000
VPB_DIVIDE = {0: 4, 1: 1, 2: 2}  # VPBDIV code -> CCLK / PCLK


class SystemControl:
    __slots__ = (
        "_aa",
        "arm",
        "_cfg",
        "_con",
        "_connected",
        "cclk",
        "fosc",
        "mamcr",
        "mamtim",
        "name",
        "now",
        "on_clock",
        "pclk",
        "pllcfg",
        "pllcon",
        "scs",
        "vpbdiv",
    )

    def __init__(self, name: str, fosc_hz: int, on_clock=None, now=lambda: 0, arm=lambda on: None):
        self.name = name
        self.now = now  # virtual time: the feed's two writes must be at one instant
        # arm(True): any other register write voids the feed (void_feed) until arm(False): the
        # register file's guard (registers.py), so the feed's two writes are consecutive
        self.arm = arm
        self.fosc = int(fosc_hz)
        self.on_clock = on_clock
        self.pllcon = self.pllcfg = 0  # as written
        self._con = self._cfg = 0  # as fed
        self._aa = False
        self._connected = False
        self.vpbdiv = 0
        self.mamcr = 0
        self.mamtim = 0x07
        self.scs = 0
        self.cclk = self.fosc
        self.pclk = self.fosc // VPB_DIVIDE[0]

    # -- the PLL ----------------------------------------------------------------
    def _feed(self, v):
        v &= 0xFF
        if v == FEED_1:
            self._aa = self.now()  # the time of the 0xAA
            self.arm(True)
            return
        if self._aa is not False and self._aa == self.now() and v == FEED_2:
            was_locked = self._locked()
            if self._connected and self.pllcfg != self._cfg and self.pllcon & PLLC:
                raise FirmwareFault(f"{self.name}: PLLCFG changed at a feed while the PLL is connected "
                                    f"(UM10120: disconnect it, PLLCON = 0 and a feed, before reconfiguring)")
            self._con, self._cfg = self.pllcon, self.pllcfg
            self._connected = self._con & (PLLE | PLLC) == PLLE | PLLC and was_locked
            self._update()
        self.void_feed()

    def void_feed(self) -> None:
        """No feed in progress: a write between the 0xAA and the 0x55 breaks it."""
        self._aa = False
        self.arm(False)

    def _locked(self) -> bool:
        return bool(self._con & PLLE)

    def _stat(self):
        lock = PLOCK if self._locked() else 0
        return (self._cfg & 0x7F) | (self._con & 3) << 8 | lock  # PLLE, PLLC: read-back as fed

    def _connected_cclk(self) -> int:
        m = (self._cfg & 0x1F) + 1
        p = 1 << (self._cfg >> 5 & 3)
        cclk = self.fosc * m
        fcco = cclk * 2 * p
        if not FCCO_MIN_HZ <= fcco <= FCCO_MAX_HZ:
            raise FirmwareFault(f"{self.name}: PLL connected with M={m}, P={p}: Fcco {fcco} Hz is outside "
                                f"UM10120's 156..320 MHz")
        if not CCLK_MIN_HZ <= cclk <= CCLK_MAX_HZ:
            raise FirmwareFault(f"{self.name}: PLL connected with M={m}, P={p}: CCLK {cclk} Hz is outside "
                                f"UM10120's 10..60 MHz")
        return cclk

    # -- the clocks ---------------------------------------------------------------
    def _update(self) -> None:
        self.cclk = self._connected_cclk() if self._connected else self.fosc
        pclk = self.cclk // VPB_DIVIDE[self.vpbdiv]
        if pclk != self.pclk:
            self.pclk = pclk
            if self.on_clock is not None:
                self.on_clock(pclk)

    def _w_vpbdiv(self, v):
        self._aa = False  # a write between the feed's two breaks it
        code = v & 0x03
        if code in VPB_DIVIDE:
            self.vpbdiv = code
            self._update()

    def _w_pllcon(self, v):
        self._aa = False  # a write between the feed's two breaks it
        self.pllcon = v & 0x03

    def _w_pllcfg(self, v):
        self._aa = False
        self.pllcfg = v & 0x7F

    def registers(self) -> dict:
        return {
            "PLLCON": (lambda: self.pllcon, self._w_pllcon),
            "PLLCFG": (lambda: self.pllcfg, self._w_pllcfg),
            "PLLSTAT": (self._stat, None),
            "PLLFEED": (None, self._feed),
            "VPBDIV": (lambda: self.vpbdiv, self._w_vpbdiv),
            "MAMCR": stored(self, "mamcr", 0x03),
            "MAMTIM": stored(self, "mamtim", 0x07),
            "SCS": stored(self, "scs", 0x03),
        }

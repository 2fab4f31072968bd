"""LPC213x system control registers firmware writes at start-up (UM10120 ch. 3-4):
PLLCON, PLLCFG, PLLSTAT, PLLFEED, VPBDIV, MAMCR, MAMTIM, SCS.

They are stored so that start-up code runs as written; they do not change the
chip's clocks, which are fixed when the board is built (``pclk_hz``). PLL
settings take effect at a valid feed (0xAA then 0x55) as on the part, and PLOCK
is reported at once (the lock time is not modelled).
"""

from robocon.chips.registers import stored

PLLE, PLLC = 0x01, 0x02
PLOCK = 0x400


class SystemControl:
    __slots__ = (
        "_aa",
        "_cfg",
        "_con",
        "mamcr",
        "mamtim",
        "pllcfg",
        "pllcon",
        "scs",
        "vpbdiv",
    )

    def __init__(self):
        self.pllcon = self.pllcfg = 0  # as written
        self._con = self._cfg = 0  # as fed
        self._aa = False
        self.vpbdiv = 0
        self.mamcr = 0
        self.mamtim = 0x07
        self.scs = 0

    def _feed(self, v):
        if v & 0xFF == 0xAA:
            self._aa = True
            return
        if self._aa and v & 0xFF == 0x55:
            self._con, self._cfg = self.pllcon, self.pllcfg
        self._aa = False

    def _stat(self):
        lock = PLOCK if self._con & PLLE else 0
        return (self._cfg & 0x7F) | (self._con & 3) << 8 | lock

    def registers(self) -> dict:
        return {
            "PLLCON": stored(self, "pllcon", 0x03),
            "PLLCFG": stored(self, "pllcfg", 0x7F),
            "PLLSTAT": (self._stat, None),
            "PLLFEED": (None, self._feed),
            "VPBDIV": stored(self, "vpbdiv", 0x03),
            "MAMCR": stored(self, "mamcr", 0x03),
            "MAMTIM": stored(self, "mamtim", 0x07),
            "SCS": stored(self, "scs", 0x03),
        }

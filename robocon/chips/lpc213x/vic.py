"""LPC213x Vectored Interrupt Controller (UM10120 chapter 5).

Peripherals drive their interrupt request as a level: ``set_line(bit)`` /
``clear_line(bit)`` with ``bit = 1 << channel``. The VIC keeps ``mcu.irq_pending``
current; the core calls ``dispatch()`` when the ARM core would take the IRQ and
runs the handler it returns.

Firmware installs a handler as the C does: ``VICVectAddrN = handler`` (a Python
callable in place of a code address) and ``VICVectCntlN = 0x20 | channel``; slot 0
has the highest priority. Non-vectored IRQs go to ``VICDefVectAddr``. As on the
part, a handler must write ``VICVectAddr`` before returning: until it does, the
VIC's priority logic holds back requests of the same and lower priority.
FIQ: ``VICIntSelect`` is stored and FIQ channels are kept out of the IRQ; no FIQ
handler is modelled (the robot's firmware uses none).
"""

from robocon.chips.core import FirmwareFault

# UM10120 "Connection of interrupt sources to the VIC"
WDT = 0
ARM_CORE0 = 2
ARM_CORE1 = 3
TIMER0 = 4
TIMER1 = 5
UART0 = 6
UART1 = 7
PWM0 = 8
I2C0 = 9
SPI0 = 10
SPI1 = 11  # the SSP on LPC213x
SSP = 11
PLL = 12
RTC = 13
EINT0 = 14
EINT1 = 15
EINT2 = 16
EINT3 = 17
AD0 = 18
I2C1 = 19
BOD = 20
AD1 = 21

_ENABLE = 0x20  # VICVectCntl bit 5: slot enabled
_DEFAULT_SLOT = 16  # the non-vectored (default) handler ranks below every slot
_NONE = 17


class Vic:
    __slots__ = (
        "_in_service",
        "_slots",
        "_vectored",
        "def_addr",
        "enable",
        "irq_mask",
        "mcu",
        "protection",
        "raw",
        "select",
        "soft",
        "vect_addr",
        "vect_cntl",
    )

    def __init__(self, mcu):
        self.mcu = mcu
        mcu.vic = self
        self.raw = 0
        self.soft = 0
        self.enable = 0
        self.select = 0
        self.irq_mask = 0xFFFFFFFF
        self.vect_cntl = [0] * 16
        self.vect_addr = [None] * 16
        self.def_addr = None
        self._slots: list[tuple[int, int]] = []  # (slot, channel bit), by priority
        self._vectored = 0
        self._in_service: list[int] = []  # priority slots whose handler has not acked
        self.protection = 0

    # -- request lines (hot path) ---------------------------------------------
    def set_line(self, bit: int) -> None:
        self.raw |= bit
        self.mcu.irq_pending = (
            (self.raw | self.soft) & self.enable & self.irq_mask
        ) != 0

    def clear_line(self, bit: int) -> None:
        self.raw &= ~bit
        self.mcu.irq_pending = (
            (self.raw | self.soft) & self.enable & self.irq_mask
        ) != 0

    def _update(self) -> None:
        self.mcu.irq_pending = (
            (self.raw | self.soft) & self.enable & self.irq_mask
        ) != 0

    # -- the core's side -------------------------------------------------------
    def dispatch(self):
        """Highest-priority IRQ handler the VIC presents now, or None."""
        active = (self.raw | self.soft) & self.enable & self.irq_mask
        if not active:
            return None
        current = self._in_service[-1] if self._in_service else _NONE
        for slot, bit in self._slots:
            if slot >= current:
                break
            if active & bit:
                self._in_service.append(slot)
                return self.vect_addr[slot]
        if current == _NONE and active & ~self._vectored:
            if not callable(self.def_addr):
                raise FirmwareFault(
                    f"{self.mcu.name}: non-vectored IRQ {active & ~self._vectored:#x} "
                    "with no VICDefVectAddr handler"
                )
            self._in_service.append(_DEFAULT_SLOT)
            return self.def_addr
        return None

    # -- registers -------------------------------------------------------------
    def _rebuild(self) -> None:
        slots = []
        vectored = 0
        for slot in range(16):
            cntl = self.vect_cntl[slot]
            if cntl & _ENABLE and callable(self.vect_addr[slot]):
                bit = 1 << (cntl & 0x1F)
                slots.append((slot, bit))
                vectored |= bit
        self._slots = slots
        self._vectored = vectored

    def _w_enable(self, v):
        self.enable |= v
        self._update()

    def _w_enclear(self, v):
        self.enable &= ~v
        self._update()

    def _w_select(self, v):
        self.select = v
        self.irq_mask = ~v & 0xFFFFFFFF
        self._update()

    def _w_soft(self, v):
        self.soft |= v
        self._update()

    def _w_softclear(self, v):
        self.soft &= ~v
        self._update()

    def _r_vectaddr(self):
        if not self._in_service:
            return self.def_addr
        slot = self._in_service[-1]
        return self.def_addr if slot == _DEFAULT_SLOT else self.vect_addr[slot]

    def _w_vectaddr(self, _v):
        if self._in_service:
            self._in_service.pop()

    def _w_defvect(self, v):
        self.def_addr = v

    def _w_prot(self, v):
        self.protection = v & 1

    def registers(self) -> dict:
        table = {
            "VICIRQStatus": (
                lambda: (self.raw | self.soft) & self.enable & self.irq_mask,
                None,
            ),
            "VICFIQStatus": (
                lambda: (self.raw | self.soft) & self.enable & self.select,
                None,
            ),
            "VICRawIntr": (lambda: self.raw | self.soft, None),
            "VICIntSelect": (lambda: self.select, self._w_select),
            "VICIntEnable": (lambda: self.enable, self._w_enable),
            "VICIntEnClear": (None, self._w_enclear),
            "VICSoftInt": (lambda: self.soft, self._w_soft),
            "VICSoftIntClear": (None, self._w_softclear),
            "VICProtection": (lambda: self.protection, self._w_prot),
            "VICVectAddr": (self._r_vectaddr, self._w_vectaddr),
            "VICDefVectAddr": (lambda: self.def_addr, self._w_defvect),
        }
        for n in range(16):
            table[f"VICVectAddr{n}"] = (
                lambda n=n: self.vect_addr[n],
                lambda v, n=n: (self.vect_addr.__setitem__(n, v), self._rebuild()),
            )
            table[f"VICVectCntl{n}"] = (
                lambda n=n: self.vect_cntl[n],
                lambda v, n=n: (
                    self.vect_cntl.__setitem__(n, v & 0x3F),
                    self._rebuild(),
                ),
            )
        return table

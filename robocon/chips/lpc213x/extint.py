"""LPC213x external interrupts EINT0-3: EXTINT, EXTMODE, EXTPOLAR, EXTWAKE (UM10120 ch. 3.6).

An EINT input sits on one of its UM10120 pins (EINT0 P0.1/P0.16, EINT1 P0.3/P0.14,
EINT2 P0.7/P0.15, EINT3 P0.9/P0.20/P0.30) and is live only while PINSEL selects
the EINT function there. EXTMODE bit = 1 selects edge sensitivity, EXTPOLAR bit = 1
rising edge / high level. In edge mode the EXTINT flag latches on the active edge
and is cleared by writing 1. In level mode it follows the pin: writing 1 clears it
only while the pin is inactive, so the request holds as long as the level does.
"""

from robocon.chips.lpc213x import vic
from robocon.chips.lpc213x.pinsel import EINT_PINS
from robocon.chips.registers import stored

_CHANNEL_BITS = (1 << vic.EINT0, 1 << vic.EINT1, 1 << vic.EINT2, 1 << vic.EINT3)


class ExtInt:
    __slots__ = ("_pin_of", "flags", "gpio", "mode", "pinsel", "polar", "vic", "wake")

    def __init__(self, vic_, gpio, pinsel):
        self.vic = vic_
        self.gpio = gpio
        self.pinsel = pinsel
        self.flags = 0
        self.mode = 0
        self.polar = 0
        self.wake = 0
        self._pin_of = [None, None, None, None]  # the pin each EINT listens to
        for pin in EINT_PINS:
            gpio.watch_input(pin, lambda level, pin=pin: self._edge(pin, level))
        pinsel.watch(self._pinsel_changed)

    def _pinsel_changed(self) -> None:
        pin_of = [None, None, None, None]
        for pin, (code, eint) in EINT_PINS.items():
            if pin_of[eint] is None and self.pinsel.func(pin) == code:
                pin_of[eint] = pin
        self._pin_of = pin_of
        for eint in range(4):
            self._level_update(eint)

    def _active(self, eint: int) -> bool:
        pin = self._pin_of[eint]
        if pin is None:
            return False
        return self.gpio.level(pin) == (self.polar >> eint & 1)

    def _edge(self, pin: int, level: int) -> None:
        code_eint = EINT_PINS[pin]
        eint = code_eint[1]
        if self._pin_of[eint] != pin:
            return
        bit = 1 << eint
        if self.mode & bit:
            if level == (self.polar >> eint & 1):
                self.flags |= bit
                self.vic.set_line(_CHANNEL_BITS[eint])
        else:
            self._level_update(eint)

    def _level_update(self, eint: int) -> None:
        bit = 1 << eint
        if self.mode & bit:
            return
        if self._active(eint):
            self.flags |= bit
            self.vic.set_line(_CHANNEL_BITS[eint])

    def _w_extint(self, v):
        clear = v & self.flags & 0x0F
        while clear:
            bit = clear & -clear
            clear ^= bit
            eint = bit.bit_length() - 1
            if not self.mode & bit and self._active(eint):
                continue  # level mode: held while the level holds
            self.flags &= ~bit
            self.vic.clear_line(_CHANNEL_BITS[eint])

    def _w_mode(self, v):
        self.mode = v & 0x0F
        for eint in range(4):
            self._level_update(eint)

    def _w_polar(self, v):
        self.polar = v & 0x0F
        for eint in range(4):
            self._level_update(eint)

    def registers(self) -> dict:
        return {
            "EXTINT": (lambda: self.flags, self._w_extint),
            "EXTWAKE": stored(self, "wake", 0x0F),
            "EXTMODE": (lambda: self.mode, self._w_mode),
            "EXTPOLAR": (lambda: self.polar, self._w_polar),
        }

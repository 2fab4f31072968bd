"""ATmega128 I/O ports A-G: PORTx, DDRx, PINx (datasheet "I/O Ports").

Each pin is a port ``"PA0"`` .. ``"PG4"``: an output pin (DDR = 1) emits its level
when it becomes an output and on every change; a level delivered to the port is
what PINx reads for an input. An input pin no one drives reads its pull-up, i.e.
PORTx's bit (1 = pull-up on). Alternate pin functions (USART, SPI) do not gate
the port logic here. ``watch_level(pin, fn)``, ``drive(pin, level)`` and
``level(pin)`` serve on-board wires, as on the LPC.
"""

from robocon.chips.output_pins import OutputPins

PORT_WIDTH = {"A": 8, "B": 8, "C": 8, "D": 8, "E": 8, "F": 8, "G": 5}


class AvrPort(OutputPins):
    __slots__ = (
        "_drive",
        "_names",
        "_level_watch",
        "_watched",
        "_outmask",
        "_seen",
        "ddr",
        "driven",
        "inp",
        "letter",
        "mask",
        "mcu",
        "on_ddr",
        "port",
    )

    def __init__(self, mcu, letter: str):
        self.mcu = mcu
        self.letter = letter
        self.mask = (1 << PORT_WIDTH[letter]) - 1
        self.port = 0
        self.ddr = 0
        self.inp = 0
        self.driven = 0  # pins an external level has been delivered to
        self.on_ddr = None  # a timer whose compare outputs the DDR bits enable (timer1.py)
        self._drive = 0
        self._outmask = 0
        self._names = [f"P{letter}{n}" for n in range(PORT_WIDTH[letter])]
        self._level_watch: dict[int, list] = {}
        self._watched = 0  # mask of the pins in _level_watch
        self._seen: dict[int, int] = {}  # the level each watched pin had when last told
        for n, name in enumerate(self._names):
            mcu.add_port(name, lambda level, n=n: self.drive(n, level))

    def drive(self, pin: int, level: int) -> None:
        bit = 1 << pin
        self.driven |= bit
        if level:
            self.inp |= bit
        else:
            self.inp &= ~bit
        if pin in self._level_watch:
            self._tell_watchers(bit)

    def level(self, pin: int) -> int:
        return self._r_pin() >> pin & 1

    def _changed(self, inputs_moved: int = 0) -> None:
        outmask = self.ddr
        drive = self.port & outmask
        self._emit_changes(outmask, drive, inputs_moved)

    def _r_pin(self):
        ddr = self.ddr
        ext = (self.inp & self.driven) | (self.port & ~self.driven)
        return ((self.port & ddr) | (ext & ~ddr)) & self.mask

    def _w_port(self, v):
        old = self.port
        self.port = v & self.mask
        self._changed((old ^ self.port) & ~self.ddr & ~self.driven)  # an undriven input reads its pull-up

    def _w_ddr(self, v):
        self.ddr = v & self.mask
        self._changed()
        if self.on_ddr is not None:
            self.on_ddr()

    def registers(self) -> dict:
        x = self.letter
        return {
            f"PORT{x}": (lambda: self.port, self._w_port),
            f"DDR{x}": (lambda: self.ddr, self._w_ddr),
            f"PIN{x}": (self._r_pin, None),
        }

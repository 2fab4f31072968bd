"""ATmega128: the mechanism board's MCU (thesis 3.1).

``Atmega128(name, f_cpu=16_000_000)``: the clock is assumed to be 16 MHz (the
ATmega128's maximum; the thesis does not give the crystal). ``chip.regs`` holds
the datasheet's register names, ``chip.mcu`` the core.

Interrupts: ``chip.install("USART0_RX", handler)`` puts a handler in the vector
table; ``chip.sei()`` / ``chip.cli()`` (or writing SREG) set and clear the global
I bit. Pending vectors are taken by priority (lower vector number first).

Ports (``PORTS``): PA0..PG4 (pin levels), USART0/USART1 (as the LPC UART ports),
Timer1's compare outputs OC1A..OC1C (PWM levels, out only: timer1.py),
SPI (slave: out ("load", byte), ("cfg", 8, mode); in ("frame", mosi, flags, hz, first)).
An SPI master reaches its bus with ``chip.spi.attach(endpoint)``.
"""

from robocon.chips.atmega128.gpio import PORT_WIDTH, AvrPort
from robocon.chips.atmega128.interrupts import VECTORS, AvrInterrupts
from robocon.chips.atmega128.spi import AvrSpi
from robocon.chips.atmega128.timer import Timer0
from robocon.chips.atmega128.timer1 import Timer1
from robocon.chips.atmega128.usart import Usart
from robocon.chips.core import Mcu
from robocon.chips.registers import build_register_file

F_CPU_HZ = 16_000_000

PORTS = [f"P{x}{n}" for x, w in PORT_WIDTH.items() for n in range(w)] + [
    "USART0",
    "USART1",
    "SPI",
]


class Atmega128:
    def __init__(self, name: str, f_cpu: int = F_CPU_HZ):
        f_cpu = int(f_cpu)
        self.name = name
        self.f_cpu = f_cpu
        self.mcu = mcu = Mcu(name)
        self.interrupts = ic = AvrInterrupts(mcu)
        self.ports = {x: AvrPort(mcu, x) for x in PORT_WIDTH}
        self.usart0 = Usart(
            mcu,
            ic,
            0,
            f_cpu,
            (VECTORS["USART0_RX"], VECTORS["USART0_UDRE"], VECTORS["USART0_TX"]),
        )
        self.usart1 = Usart(
            mcu,
            ic,
            1,
            f_cpu,
            (VECTORS["USART1_RX"], VECTORS["USART1_UDRE"], VECTORS["USART1_TX"]),
        )
        self.spi = AvrSpi(mcu, ic, f_cpu, VECTORS["SPI_STC"])
        self.timer0 = Timer0(
            mcu, ic, f_cpu, VECTORS["TIMER0_COMP"], VECTORS["TIMER0_OVF"]
        )
        self.timer1 = Timer1(mcu, f_cpu, self.ports["B"])  # its OC1A-C outputs: ports "OC1A" .. "OC1C"
        tables = [
            self.timer1.registers(),
            ic.registers(),
            self.usart0.registers(),
            self.usart1.registers(),
            self.spi.registers(),
            self.timer0.registers(),
        ]
        tables += [p.registers() for p in self.ports.values()]
        self.regs = build_register_file(f"ATmega128_{name}", tables)

    def install(self, vector: str, handler) -> None:
        self.interrupts.install(vector, handler)

    def sei(self) -> None:
        self.interrupts.set_i(True)

    def cli(self) -> None:
        self.interrupts.set_i(False)

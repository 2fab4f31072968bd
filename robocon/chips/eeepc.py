"""The vision laptop (ASUS Eee PC, Celeron-M 900 MHz, thesis 2.3.2) as a "chip".

The vision program needs only the virtual clock and its serial port: an Mcu and a
16550 UART, COM1, on port ``"COM1"`` (same payloads as the LPC UARTs). The UART
clock is the PC's 1.8432 MHz, so 115200 baud is divisor 1. Registers have the
16550 names without prefix (``RBR``, ``THR``, ``DLL``, ``DLM``, ``IER``, ``IIR``,
``FCR``, ``LCR``, ``MCR``, ``LSR``, ``MSR``, ``SCR``). There is no interrupt
controller: the program polls LSR (as a program reading the OS's tty would wait
for data); ``pic.line`` shows the UART's IRQ4 request for completeness.
``CPU_HZ`` is for turning a computation's cycle count into a ``yield`` delay.
"""

from robocon.chips.core import Mcu
from robocon.chips.lpc213x.uart import Uart
from robocon.chips.registers import build_register_file

UART_CLOCK_HZ = 1_843_200
CPU_HZ = 900_000_000
COM1_IRQ = 4
PORTS = ("COM1",)


class _Pic:
    """Holds the UART's request line; the polled program never takes it.

    It is not the core's interrupt controller (``mcu.vic`` stays None and nothing
    raises ``irq_pending``), so it has no ``dispatch``.
    """

    __slots__ = ("line",)

    def __init__(self):
        self.line = 0

    def set_line(self, bit: int) -> None:
        self.line |= bit

    def clear_line(self, bit: int) -> None:
        self.line &= ~bit


class EeePc:
    def __init__(self, name: str = "vision"):
        self.name = name
        self.mcu = Mcu(name)
        self.pic = _Pic()
        self.com1 = Uart(self.mcu, self.pic, COM1_IRQ, UART_CLOCK_HZ, "COM1", "")
        self.regs = build_register_file(
            f"EeePc_{name}", [self.com1.registers(), self.com1.modem_registers()]
        )

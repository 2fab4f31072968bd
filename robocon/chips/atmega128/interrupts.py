"""ATmega128 interrupt vectors and the global interrupt flag (datasheet "Interrupts").

Firmware installs a handler by vector name (``chip.install("USART0_RX", fn)``).
A peripheral raises the request of vector n as a level, ``set_line(1 << n)`` /
``clear_line(1 << n)``; ``dispatch()`` (called by the core) picks the pending
vector with the lowest number, i.e. the highest priority, while SREG's I bit is
set. Flags the hardware clears "when executing the corresponding interrupt
vector" (TOV0, OCF0, TXC, SPIF) register an ``ack`` that runs at dispatch. The
core masks interrupts while a handler runs, as the AVR clears I on entry and
RETI sets it again; nested interrupts (sei() inside a handler) are not modelled.
A pending vector without a handler is a firmware fault (avr-libc's
__bad_interrupt jumps to reset).
"""

from robocon.chips.core import FirmwareFault

VECTORS = {
    "INT0": 2,
    "INT1": 3,
    "INT2": 4,
    "INT3": 5,
    "INT4": 6,
    "INT5": 7,
    "INT6": 8,
    "INT7": 9,
    "TIMER2_COMP": 10,
    "TIMER2_OVF": 11,
    "TIMER1_CAPT": 12,
    "TIMER1_COMPA": 13,
    "TIMER1_COMPB": 14,
    "TIMER1_OVF": 15,
    "TIMER0_COMP": 16,
    "TIMER0_OVF": 17,
    "SPI_STC": 18,
    "USART0_RX": 19,
    "USART0_UDRE": 20,
    "USART0_TX": 21,
    "ADC": 22,
    "EE_READY": 23,
    "ANALOG_COMP": 24,
    "TIMER1_COMPC": 25,
    "TIMER3_CAPT": 26,
    "TIMER3_COMPA": 27,
    "TIMER3_COMPB": 28,
    "TIMER3_COMPC": 29,
    "TIMER3_OVF": 30,
    "USART1_RX": 31,
    "USART1_UDRE": 32,
    "USART1_TX": 33,
    "TWI": 34,
    "SPM_READY": 35,
}
SREG_I = 0x80


class AvrInterrupts:
    __slots__ = ("acks", "handlers", "i_bit", "mcu", "pending", "sreg_low")

    def __init__(self, mcu):
        self.mcu = mcu
        mcu.vic = self
        self.pending = 0
        self.i_bit = False
        self.handlers: list = [None] * 36
        self.acks: list = [None] * 36
        self.sreg_low = (
            0  # SREG's other flags, stored for firmware that saves/restores it
        )

    def set_line(self, bit: int) -> None:
        self.pending |= bit
        self.mcu.irq_pending = self.i_bit and self.pending != 0

    def clear_line(self, bit: int) -> None:
        self.pending &= ~bit
        self.mcu.irq_pending = self.i_bit and self.pending != 0

    def install(self, name: str, handler) -> None:
        self.handlers[VECTORS[name]] = handler

    def set_ack(self, vector: int, fn) -> None:
        self.acks[vector] = fn

    def set_i(self, on: bool) -> None:
        self.i_bit = bool(on)
        self.mcu.irq_pending = self.i_bit and self.pending != 0

    def dispatch(self):
        p = self.pending
        if not p or not self.i_bit:
            return None
        vector = (p & -p).bit_length() - 1
        handler = self.handlers[vector]
        if handler is None:
            name = next(n for n, v in VECTORS.items() if v == vector)
            raise FirmwareFault(
                f"{self.mcu.name}: interrupt {name} pending with no handler"
            )
        ack = self.acks[vector]
        if ack is not None:
            ack()
        return handler

    def registers(self) -> dict:
        return {
            "SREG": (
                lambda: (SREG_I if self.i_bit else 0) | self.sreg_low,
                lambda v: (setattr(self, "sreg_low", v & 0x7F), self.set_i(v & SREG_I)),
            ),
        }

"""Mechanism board firmware (ATmega128): wait for the main board's commands (2.3.3, 3.1).

The board listens on the RS-485 bus (USART0, transceiver enable on PE2) for
messages addressed to it and answers a status query with its state; the lift
and gripper actions arrive with the mechanism issue. Register names are the
ATmega128 datasheet's.
"""

from robocon.protocols import rs485

F_CPU_HZ = 16_000_000  # assumed crystal (chips/atmega128/chip.py)
UBRR_115200_U2X = round(F_CPU_HZ / (8 * 115200)) - 1  # 16: 117647 baud, +2.1 %, inside the UART's tolerance
RXC, TXC, UDRE, U2X = 0x80, 0x40, 0x20, 0x02
RXEN, TXEN = 0x10, 0x08
UCSZ_8BIT = 0x06
DE_PIN = 1 << 2  # PE2: transceiver DE and /RE
TURNAROUND_NS = 100_000  # the C's short pause before it drives the bus

STATE_IDLE = 0


class MechFirmware:
    def __init__(self, chip, rom=None):
        self.r = chip.regs
        self.state = STATE_IDLE
        self.queries = 0
        self._parser = rs485.Parser()

    def InitUsart0(self):
        r = self.r
        r.UBRR0H = UBRR_115200_U2X >> 8
        r.UBRR0L = UBRR_115200_U2X & 0xFF
        r.UCSR0A = U2X
        r.UCSR0C = UCSZ_8BIT
        r.UCSR0B = RXEN | TXEN

    def Send(self, message: bytes):
        r = self.r
        r.PORTE = r.PORTE | DE_PIN
        for value in message:
            yield lambda: r.UCSR0A & UDRE
            r.UCSR0A = r.UCSR0A | TXC  # writing 1 clears TXC, so it marks the end of this byte
            r.UDR0 = value
        yield lambda: r.UCSR0A & TXC
        r.PORTE = r.PORTE & ~DE_PIN

    def main(self):
        r = self.r
        r.DDRE = r.DDRE | DE_PIN
        r.PORTE = r.PORTE & ~DE_PIN
        self.InitUsart0()
        while True:
            yield lambda: r.UCSR0A & RXC
            message = self._parser.feed(r.UDR0)
            if message is None or message[0] != rs485.ADDR_MECH:
                continue
            if message[1] == rs485.CMD_STATUS:
                self.queries += 1
                yield TURNAROUND_NS
                yield from self.Send(rs485.encode(rs485.REPLY | rs485.ADDR_MECH, rs485.CMD_STATUS, bytes((self.state,))))

    def report(self) -> dict:
        return {"state": self.state, "queries": self.queries}

"""SPI0 master transfer shared by the two LPC2131 boards (navigation and gyro)."""

from robocon.chips.lpc213x.spi import SPIF


def Spi0Transfer(r, value: int):
    """Clock one frame out and return the one clocked in (polled, as the C does:
    ``while (!(S0SPSR & SPIF)); return S0SPDR;``).

    The poll's last read of S0SPSR saw SPIF set, so the S0SPDR read that follows
    clears it: SPSR first, then the data register (3.5.2).
    """
    r.S0SPDR = value
    yield lambda: r.S0SPSR & SPIF
    return r.S0SPDR

"""SPI0 master transfer shared by the two LPC2131 boards (navigation and gyro)."""

from robocon.chips.lpc213x.spi import SPIF


def Spi0Transfer(r, value: int):
    """Clock one frame out and return the one clocked in (polled, as the C does)."""
    r.S0SPDR = value
    yield lambda: r.S0SPSR & SPIF
    _ = r.S0SPSR  # 3.5.2: read SPSR first, then the data register, to clear SPIF
    return r.S0SPDR

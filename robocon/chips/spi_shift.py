"""What every SPI shift register here shares: a frame's length and LSB-first order.

Used by the LPC213x SPI0 and SSP, the ATmega128 SPI and the ADS1255. A frame of
``bits`` bits clocked at clk / div lasts bits * div clock periods, rounded to the
nearest ns. The bus carries words MSB first, so an LSB-first part (SPI0 LSBF, AVR
DORD, ADS1255 ORDER) puts the word on the wire bit-reversed.
"""

from robocon.units import S


def spi_frame_ns(bits: int, div: int, clk_hz: int) -> int:
    """Duration of one ``bits``-bit frame at ``clk_hz / div``, in whole ns."""
    return (bits * div * S + clk_hz // 2) // clk_hz


def reverse_bits(v: int, bits: int) -> int:
    """``v`` with its low ``bits`` bits in the other order."""
    return int(format(v, f"0{bits}b")[::-1], 2)

"""What an asynchronous serial character looks like on the line.

The line format is described by a 16C550 line control register value (``UnLCR``
in UM10120: bits 1:0 word length 5..8, bit 2 stop bits, bit 3 parity enable,
bits 5:4 parity select); the ATmega128 USART's UCSRC settings map onto the same
code. One source of truth for byte times, frame bits and line decoding, used by
the link models, the VCD export and the chips.
"""

from functools import cache

from robocon.units import S

LCR_8N1 = 0x03

#: LSR error bits (UM10120 U0LSR), reused as receive flags on a link.
LSR_PE = 0x04
LSR_FE = 0x08
LSR_BI = 0x10


def word_length(lcr: int) -> int:
    return 5 + (lcr & 0x03)


def stop_bits(lcr: int) -> int:
    return 2 if lcr & 0x04 else 1


def parity_enabled(lcr: int) -> bool:
    return bool(lcr & 0x08)


def frame_length(lcr: int) -> int:
    """Bits in one character: start, data, parity, stop."""
    return 1 + word_length(lcr) + (1 if parity_enabled(lcr) else 0) + stop_bits(lcr)


def bit_time_ns(baud: int) -> float:
    return S / baud


def frame_time_ns(baud: int, lcr: int) -> int:
    """Duration of one character on the line, rounded to whole nanoseconds."""
    return round(frame_length(lcr) * S / baud)


def stop_sample_ns(baud: int, lcr: int) -> float:
    """From the start bit's falling edge to the middle of the (first) stop bit.

    That is when a 16C550 (or the AVR USART) samples the stop bit and moves the
    character into its receive buffer; ``decode_levels`` samples there too.
    """
    return (frame_length(lcr) - stop_bits(lcr) + 0.5) * S / baud


@cache
def samples_align(tx_baud: int, rx_baud: int, lcr: int) -> bool:
    """Does a receiver at ``rx_baud`` sample every bit of a ``tx_baud`` character in that bit?

    The receiver samples bit k (start bit k = 0, through the stop bit) at
    (k + 0.5) receiver bit times after the start edge; it gets sent bit k while
    that lies in [k, k + 1) sender bit times. The drift grows with k, so the
    stop-bit sample decides: for 8N1 the two rates may differ by about 5 % (the
    mechanism board's 117 647 baud against 115 200 is 2.1 %). Then the receiver
    gets exactly the sent character, and the links deliver it without per-bit work.
    """
    k = frame_length(lcr) - stop_bits(lcr)
    reach = (k + 0.5) * tx_baud / rx_baud  # the stop sample, in sender bit times
    return k <= reach < k + 1


def _parity_bit(value: int, lcr: int) -> int:
    ones = bin(value).count("1")
    select = (lcr >> 4) & 0x03
    if select == 0:  # odd
        return 0 if ones % 2 else 1
    if select == 1:  # even
        return ones % 2
    return 1 if select == 2 else 0  # forced 1 / forced 0


@cache
def frame_bits(value: int, lcr: int) -> tuple[int, ...]:
    """Line levels of one character, start bit first (idle and stop are 1).

    Cached: every character the links see asks for its frame, from a few hundred
    (value, format) pairs.
    """
    n = word_length(lcr)
    value &= (1 << n) - 1
    bits = [0] + [(value >> i) & 1 for i in range(n)]
    if parity_enabled(lcr):
        bits.append(_parity_bit(value, lcr))
    bits += [1] * stop_bits(lcr)
    return tuple(bits)


def lcr_name(lcr: int) -> str:
    """Conventional short form, e.g. '8N1'."""
    parity = "N"
    if parity_enabled(lcr):
        parity = "OEMS"[(lcr >> 4) & 0x03]
    return f"{word_length(lcr)}{parity}{stop_bits(lcr)}"


def decode_levels(level_at, t_start: float, baud: int, lcr: int) -> tuple[int, int, float]:
    """Sample one character whose start bit begins at ``t_start``.

    ``level_at(t)`` gives the line level at time ``t`` (ns). Bits are sampled
    at their centres, as a 16x-oversampling UART does. Returns
    ``(value, lsr_flags, t_end)`` where ``t_end`` is the middle of the (first)
    stop bit, when a 16C550 moves the character into its RX FIFO.
    """
    bit = S / baud
    n = word_length(lcr)
    value = 0
    for i in range(n):
        value |= level_at(t_start + (1.5 + i) * bit) << i
    pos = 1 + n
    flags = 0
    if parity_enabled(lcr):
        if level_at(t_start + (pos + 0.5) * bit) != _parity_bit(value, lcr):
            flags |= LSR_PE
        pos += 1
    stop_t = t_start + (pos + 0.5) * bit
    if not level_at(stop_t):
        flags |= LSR_FE
        if value == 0:
            flags |= LSR_BI
    return value, flags, stop_t

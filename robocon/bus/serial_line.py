"""What an asynchronous serial character looks like on the line.

The line format is described by a 16C550 line control register value (``UnLCR``
in UM10120: bits 1:0 word length 5..8, bit 2 stop bits, bit 3 parity enable,
bits 5:4 parity select); the ATmega128 USART's UCSRC settings map onto the same
code. One source of truth for byte times, frame bits and line decoding, used by
the link models, the VCD export and the chips.

Times are whole nanoseconds, computed exactly from the integer baud: the k-th bit
edge of a character lies ``k * S / baud`` after its start, rounded to the nearest
ns (``bit_edges``), so its last edge is exactly the chips' ``frame_time_ns``. A
float there put a byte's end 0.13 ns after the DE drop at its TXC (thesis 3.4.2's
transceiver enable) and called it cut. A receiver samples at ``(k + 0.5) * S /
baud`` after the start edge; since every edge is a whole ns, the level there is
the level at the whole ns below it (``sample_offsets``), exactly.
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


def _ns(half_bits: int, baud: int) -> int:
    """``half_bits`` half bit times in ns, rounded to the nearest (half to even), exactly
    (as ``round(half_bits * S / (2 * baud))``)."""
    q, r = divmod(half_bits * S, 2 * baud)
    return q + (r > baud or (r == baud and q & 1))


def frame_time_ns(baud: int, lcr: int) -> int:
    """Duration of one character on the line, rounded to whole nanoseconds."""
    return _ns(2 * frame_length(lcr), baud)


def stop_sample_ns(baud: int, lcr: int) -> int:
    """From the start bit's falling edge to the middle of the (first) stop bit.

    That is when a 16C550 (or the AVR USART) samples the stop bit and moves the
    character into its receive buffer; ``decode_levels`` samples there too.
    """
    return _ns(2 * (frame_length(lcr) - stop_bits(lcr)) + 1, baud)


@cache
def bit_edges(baud: int, lcr: int) -> tuple[int, ...]:
    """Offsets from a character's start of its bit edges, the start bit's first, then
    each bit's end: ``frame_length + 1`` whole-ns times, the last ``frame_time_ns``."""
    return tuple(_ns(2 * k, baud) for k in range(frame_length(lcr) + 1))


@cache
def sample_offsets(baud: int, lcr: int) -> tuple[int, ...]:
    """Offsets from the start bit's falling edge of the middle of each data bit, the
    parity bit (if any) and the (first) stop bit, rounded down to whole ns.

    Every edge of a line is at a whole ns t, the level from t on; so a sample at s
    sees an edge at t exactly when t <= floor(s): sampling at floor(s) is exact.
    """
    k = frame_length(lcr) - stop_bits(lcr)
    return tuple((2 * i + 1) * S // (2 * baud) for i in range(1, k + 1))


def listen_ns(baud: int, lcr: int) -> int:
    """From the start edge to the first whole ns at which the receiver, its stop bit
    sampled, takes a falling edge for a new start bit (the one after the sample)."""
    return sample_offsets(baud, lcr)[-1] + 1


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
    # the stop sample (k + 0.5) * tx_baud / rx_baud sender bit times in, in exact integers
    reach2 = (2 * k + 1) * tx_baud
    return 2 * k * rx_baud <= reach2 < 2 * (k + 1) * rx_baud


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


_PARITIES = "OEMS"  # LCR bits 5:4 with parity enabled: odd, even, mark, space


def lcr_name(lcr: int) -> str:
    """Conventional short form, e.g. '8N1'."""
    parity = "N"
    if parity_enabled(lcr):
        parity = _PARITIES[(lcr >> 4) & 0x03]
    return f"{word_length(lcr)}{parity}{stop_bits(lcr)}"


def lcr_of_name(text: str) -> int:
    """The inverse of ``lcr_name``: ``"8N1"`` (data bits 5..8, parity N/E/O/M/S, stop bits 1 or 2,
    any case) -> its LCR code; ValueError for anything else."""
    t = text.strip().upper()
    if len(t) != 3 or t[0] not in "5678" or t[1] not in "N" + _PARITIES or t[2] not in "12":
        raise ValueError(f"line format {text!r} is not like 8N1 (data bits 5-8, parity N/E/O/M/S, stop bits 1 or 2)")
    lcr = int(t[0]) - 5
    if t[2] == "2":
        lcr |= 0x04
    if t[1] != "N":
        lcr |= 0x08 | _PARITIES.index(t[1]) << 4
    return lcr


def decode_levels(level_at, t_start: int, baud: int, lcr: int) -> tuple[int, int, int]:
    """Sample one character whose start bit begins at ``t_start``.

    ``level_at(t)`` gives the line level at time ``t`` (ns). Bits are sampled
    at their centres, as a 16x-oversampling UART does. Returns
    ``(value, lsr_flags, t_end)`` where ``t_end`` is the middle of the (first)
    stop bit, when a 16C550 moves the character into its RX FIFO.
    """
    at = sample_offsets(baud, lcr)
    n = word_length(lcr)
    value = 0
    for i in range(n):
        value |= level_at(t_start + at[i]) << i
    flags = 0
    if parity_enabled(lcr):
        if level_at(t_start + at[n]) != _parity_bit(value, lcr):
            flags |= LSR_PE
    stop_t = t_start + at[-1]
    if not level_at(stop_t):
        flags |= LSR_FE
        if value == 0:
            flags |= LSR_BI
    return value, flags, stop_t

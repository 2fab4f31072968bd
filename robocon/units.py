"""Virtual time is an integer count of nanoseconds; these are its units.

Every module that speaks of time imports its units from here, so that no
float seconds creep into simulated behaviour. ``signed`` reads the two's-complement
words the boards and chips exchange (a 16-bit count, a 24-bit ADC code, a 32-bit angle).
"""

NS = 1
US = 1_000
MS = 1_000_000
S = 1_000_000_000

#: A time later than any event of any match (about 292 years of virtual time).
NEVER = (1 << 63) - 1


def ns_from_hz(hz: float) -> int:
    """Period in whole nanoseconds of a clock of `hz` (rounded to nearest)."""
    return round(S / hz)


def signed(value: int, bits: int) -> int:
    """The ``bits``-bit two's-complement field ``value`` (0 .. 2**bits - 1) as a signed int."""
    return value - (1 << bits) if value & (1 << (bits - 1)) else value


def fmt_time(t_ns: int) -> str:
    """Human form of a virtual time, e.g. '12.345678 s'."""
    return f"{t_ns / S:.6f} s"

"""Virtual time is an integer count of nanoseconds; these are its units.

Every module that speaks of time imports its units from here, so that no
float seconds creep into simulated behaviour.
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


def fmt_time(t_ns: int) -> str:
    """Human form of a virtual time, e.g. '12.345678 s'."""
    return f"{t_ns / S:.6f} s"

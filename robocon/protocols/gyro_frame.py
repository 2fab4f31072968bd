"""Gyro board -> navigation board: the integrated angle, read over SSP (thesis 3.5.2).

The gyro board is an SSP slave. Every 5 ms the navigation board selects it and
clocks one REQUEST word; the gyro board then loads its latest angle into its TX
FIFO as four 16-bit frames and raises its ready line, and the navigation board
clocks the four out (sending IDLE words):

    word 0      0x5AA5 header (0x5AA4 while the board is still zeroing: no angle yet)
    words 1-2   angle, int32, 0.001 degree, CCW positive
    word 3      16-bit sum of words 0..2
"""

from robocon.units import signed

HEADER = 0x5AA5
HEADER_ZEROING = 0x5AA4
WORDS = 4
REQUEST = 0x0052  # nav -> gyro: "load your latest angle"
IDLE = 0x0000  # what nav sends while it clocks the frame out
ANGLE_UNIT_DEG = 0.001


def encode(angle: int, zeroing: bool = False) -> list[int]:
    value = angle & 0xFFFFFFFF
    words = [HEADER_ZEROING if zeroing else HEADER, value >> 16, value & 0xFFFF]
    words.append(sum(words) & 0xFFFF)
    return words


def header(words) -> int | None:
    """The header of a frame whose length and sum are right (an angle or a zeroing frame), else None."""
    if len(words) != WORDS or sum(words[:3]) & 0xFFFF != words[3]:
        return None
    return words[0]


def decode(words) -> int | None:
    if header(words) != HEADER:
        return None
    value = (words[1] << 16) | words[2]
    return signed(value, 32)


def zeroing(words) -> bool:
    """A valid frame of a board still zeroing its gyro (it has no angle yet)."""
    return header(words) == HEADER_ZEROING

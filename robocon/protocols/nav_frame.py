"""Navigation board -> main board: angle and mileage, every 5 ms over SSP (thesis 4.2.1).

Eight 16-bit SSP frames, exactly one SSP FIFO's worth (UM10120: 8 frames):

    word 0      0xA55A header (0xA55B while the gyro board is still zeroing: the angle is not yet one)
    words 1-2   robot angle, int32, 0.001 degree, CCW positive from +x
    words 3-4   left measuring-wheel mileage, int32, 0.01 mm since start
    words 5-6   right measuring-wheel mileage, int32, 0.01 mm since start
    word 7      16-bit sum of words 0..6
"""

from robocon.units import signed

HEADER = 0xA55A
HEADER_ZEROING = 0xA55B
WORDS = 8
ANGLE_UNIT_DEG = 0.001
MILEAGE_UNIT_MM = 0.01


def _split(value: int) -> tuple[int, int]:
    value &= 0xFFFFFFFF
    return value >> 16, value & 0xFFFF


def _join(hi: int, lo: int) -> int:
    value = (hi << 16) | lo
    return signed(value, 32)


def encode(angle: int, mileage_left: int, mileage_right: int, zeroing: bool = False) -> list[int]:
    words = [HEADER_ZEROING if zeroing else HEADER, *_split(angle), *_split(mileage_left), *_split(mileage_right)]
    words.append(sum(words) & 0xFFFF)
    return words


def header(words) -> int | None:
    """The header of a frame whose length and sum are right (an angle or a zeroing frame), else None."""
    if len(words) != WORDS or sum(words[:7]) & 0xFFFF != words[7]:
        return None
    return words[0]


def decode(words) -> tuple[int, int, int] | None:
    """(angle, mileage_left, mileage_right) in frame units, or None if not a valid frame."""
    if header(words) != HEADER:
        return None
    return _join(words[1], words[2]), _join(words[3], words[4]), _join(words[5], words[6])


def zeroing(words) -> bool:
    """A valid frame sent while the gyro board is still zeroing (no angle yet)."""
    return header(words) == HEADER_ZEROING

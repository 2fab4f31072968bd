"""robocon.units: the two's-complement words the boards exchange, by hand."""

from robocon.units import signed


def test_signed_reads_two_s_complement_fields_of_each_width():
    assert [signed(v, 16) for v in (0, 1, 0x7FFF, 0x8000, 0xFFFF)] == [0, 1, 32767, -32768, -1]
    assert [signed(v, 24) for v in (0x7FFFFF, 0x800000, 0xFFFFFE)] == [8388607, -8388608, -2]
    assert [signed(v, 32) for v in (0x7FFFFFFF, 0x80000000, 0xFFFFFFFF)] == [2147483647, -2147483648, -1]

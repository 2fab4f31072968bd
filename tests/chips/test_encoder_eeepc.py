"""Encoder board counters and SPI latch protocol; Eee PC COM1."""

from robocon.bus.serial_line import frame_time_ns
from robocon.chips.eeepc import EeePc
from robocon.chips.encoder_board import LATCH, EncoderBoard


def test_counts_latch_and_clear_signed_big_endian():
    dirs = []
    board = EncoderBoard(
        on_dir_left=lambda lv: dirs.append(("L", lv)),
        on_dir_right=lambda lv: dirs.append(("R", lv)),
    )
    board.feed((10, 1, 4, 1))
    board.feed((3, 1, 6, 0))
    assert dirs == [("R", 0)]
    board.select(0)
    assert board.exchange(LATCH) == 0
    got = bytes(board.exchange(0) for _ in range(4))
    assert int.from_bytes(got[:2], "big", signed=True) == 13
    assert int.from_bytes(got[2:], "big", signed=True) == 4 - 6
    board.exchange(LATCH)
    assert [board.exchange(0) for _ in range(4)] == [0, 0, 0, 0]


def test_eeepc_com1_divisor_one_is_115200():
    pc = EeePc()
    r, mcu = pc.regs, pc.mcu
    r.LCR = 0x83
    r.DLL = 1
    r.DLM = 0
    r.LCR = 0x03
    r.FCR = 0x07
    r.THR = 0xFF
    r.THR = 0x01
    mcu.run_until(1_000_000)
    out = mcu.take_outputs()
    assert [p for _t, _n, p in out] == [
        ("cfg", 115200, 3),
        ("tx", 0xFF, 115200, 3),
        ("tx", 0x01, 115200, 3),
    ]
    assert out[2][0] - out[1][0] == frame_time_ns(115200, 3)
    mcu.deliver(mcu.now, "COM1", ("rx", 0x42, 0))
    mcu.run_until(mcu.now + 1)
    assert r.LSR & 1 and r.RBR == 0x42

"""Core: an IRQ made takeable by the firmware itself is taken at once, not at the next event."""

from robocon.chips.atmega128.chip import Atmega128
from robocon.chips.lpc213x.chip import Lpc2131
from robocon.units import MS


def test_vic_enable_of_asserted_line_is_taken_before_firmware_goes_on():
    chip = Lpc2131("t")
    r, mcu = chip.regs, chip.mcu
    hits = []

    def isr():
        hits.append(mcu.now)
        r.VICSoftIntClear = 1 << 3
        r.VICVectAddr = 0

    r.VICVectAddr0 = isr
    r.VICVectCntl0 = 0x20 | 3

    def main():
        yield 1000
        r.VICSoftInt = 1 << 3
        r.VICIntEnable = 1 << 3
        yield 1 * MS  # no event on the board until then

    mcu.start(main())
    mcu.run_until(2 * MS)
    assert hits == [1000]


def test_avr_sei_with_pending_flag_enters_handler_at_once():
    chip = Atmega128("m")
    r, mcu = chip.regs, chip.mcu
    hits = []
    chip.install("TIMER0_OVF", lambda: hits.append(mcu.now))
    r.TIMSK = 0x01
    r.TCCR0 = 0x01  # clk/1: overflows every 16 us

    def main():
        yield 20_000
        chip.sei()
        yield 1 * MS

    mcu.start(main())
    mcu.run_until(21_000)
    assert hits == [20_000]

"""ADS1255 on a gyro-board LPC2131: command sequence, conversion code, DRDY timing."""

import itertools

from robocon.chips import ads1255 as ads
from robocon.chips.lpc213x.chip import Lpc2131
from robocon.units import MS, US

DRDY_PIN = 16


class LocalBus:
    """SPI0 -> ADS1255 with /CS always low (a one-slave bus)."""

    def __init__(self, dev):
        self.dev = dev
        dev.select(0)

    def transfer(self, mosi, bits, mode, hz):
        return self.dev.exchange(mosi, bits, mode)


def _board():
    chip = Lpc2131("gyro")
    adc = ads.Ads1255(chip.mcu, on_drdy=lambda level: chip.gpio0.drive(DRDY_PIN, level))
    chip.spi0.attach(LocalBus(adc))
    falls = []
    chip.gpio0.watch_input(DRDY_PIN, lambda level: level or falls.append(chip.mcu.now))
    return chip, chip.regs, chip.mcu, adc, falls


def _firmware(r, results, early=False):
    def xfer(b):
        r.S0SPDR = b
        yield lambda: r.S0SPSR & 0x80
        return r.S0SPDR

    def drdy_low():
        return not r.IO0PIN >> DRDY_PIN & 1

    def main():
        r.S0SPCCR = 8
        r.S0SPCR = 0x20 | 0x08  # master, CPHA=1: SPI mode 1
        yield from xfer(ads.RESET)
        yield drdy_low
        for b in (ads.WREG | ads.DRATE, 0x00, 0xA1):  # 1000 SPS
            yield from xfer(b)
        yield from xfer(ads.SYNC)
        yield from xfer(ads.WAKEUP)
        yield lambda: r.IO0PIN >> DRDY_PIN & 1  # the restart raised DRDY ...
        yield drdy_low  # ... and the first settled conversion lowers it
        yield from xfer(ads.RDATA)
        if not early:
            yield 7 * US  # t6
        code = 0
        for _ in range(3):
            code = code << 8 | (yield from xfer(0x00))
        results["code"] = code
        for b in (ads.RREG | ads.DRATE, 0x00):
            yield from xfer(b)
        yield 7 * US
        results["drate"] = yield from xfer(0x00)
        while True:
            yield 1 * MS

    return main()


def test_command_sequence_reads_the_code_of_the_input_voltage():
    _chip, r, mcu, adc, _falls = _board()
    adc.set_input(1.25)  # 1.25 V / (2 * 2.5 V) of full scale
    results = {}
    mcu.start(_firmware(r, results))
    mcu.run_until(10 * MS)
    assert results["code"] == round(1.25 / 5.0 * 0x7FFFFF)
    assert results["drate"] == 0xA1


def test_drdy_falls_at_the_configured_rate():
    _chip, r, mcu, _adc, falls = _board()
    mcu.start(_firmware(r, {}))
    mcu.run_until(10 * MS)
    steady = falls[-5:]
    assert [b - a for a, b in itertools.pairwise(steady)] == [1 * MS] * 4


def test_reading_before_t6_returns_previous_output():
    _chip, r, mcu, adc, _falls = _board()
    adc.set_input(1.25)
    results = {}
    mcu.start(_firmware(r, results, early=True))
    mcu.run_until(10 * MS)
    # the output register still holds what it held before RDATA: nothing since RESET
    assert results["code"] == 0


def test_pga_and_clipping():
    _chip, _r, mcu, adc, _falls = _board()
    adc.regs[ads.ADCON] = 0x21  # PGA 2: full scale +/-2.5 V
    adc.set_input(3.0)
    mcu.run_until(5 * MS)
    assert adc.data == 0x7FFFFF
    adc.set_input(0.625)
    mcu.run_until(7 * MS)
    assert adc.data == round(0.625 / 2.5 * 0x7FFFFF)

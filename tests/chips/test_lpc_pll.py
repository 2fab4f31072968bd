"""LPC213x clocks: reset PCLK = Fosc / 4, the PLL's feed/lock/connect, VPBDIV, and every
peripheral that counts PCLK following them (UM10120 chapter 3)."""

import pytest

from robocon.chips.core import FirmwareFault
from robocon.chips.lpc213x.chip import FOSC_HZ, Lpc2131
from robocon.units import MS, US, S
from tests.chips.lpc_boot import PCLK_HZ, SPI0_PINS, SSP_PINS, booted, start_up


class Endpoint:
    def __init__(self):
        self.hz = []

    def transfer(self, mosi, bits, mode, hz):
        self.hz.append(hz)
        return 0


def _feed(r):
    r.PLLFEED = 0xAA
    r.PLLFEED = 0x55


def _uart_cfg(chip):
    r = chip.regs
    r.PINSEL0 = 0x05
    r.U0LCR = 0x83
    r.U0DLL = 24
    r.U0DLM = 0
    r.U0LCR = 0x03


def _bauds(chip):
    return [p[1] for _t, port, p in chip.mcu.take_outputs() if port == "UART0" and p[0] == "cfg"]


def test_after_reset_pclk_is_a_quarter_of_the_crystal():
    chip = Lpc2131("t")
    assert chip.pclk_hz == FOSC_HZ // 4
    _uart_cfg(chip)  # the divisor that gives 115200 at 44.2368 MHz
    assert _bauds(chip) == [7200]


def test_pll_settings_apply_only_at_a_valid_feed():
    chip = Lpc2131("t")
    r = chip.regs
    r.PLLCFG = 0x23
    r.PLLCON = 1
    assert not r.PLLSTAT & 0x400
    r.PLLFEED = 0xAA
    r.PLLFEED = 0x11  # a broken sequence feeds nothing
    r.PLLFEED = 0x55
    assert not r.PLLSTAT & 0x400
    _feed(r)
    assert r.PLLSTAT == 0x400 | 0x100 | 0x23


def test_a_feed_split_by_time_or_by_another_write_feeds_nothing():
    """UM10120: the two feed writes on consecutive VPB cycles, else the change does not take."""
    for between in ("wait", "vpbdiv", "pllcon", "gpio", "uart"):
        chip = Lpc2131("t")
        r, mcu = chip.regs, chip.mcu
        r.PLLCFG = 0x23
        r.PLLCON = 1
        r.PLLFEED = 0xAA
        if between == "wait":
            mcu.run_until(1 * MS)
        elif between == "vpbdiv":
            r.VPBDIV = 1
        elif between == "gpio":
            r.IO0SET = 1 << 7  # any other register write: not consecutive VPB cycles
        elif between == "uart":
            r.U0SCR = 0x5A
        else:
            r.PLLCON = 1
        r.PLLFEED = 0x55
        assert not r.PLLSTAT & 0x400, between
        _feed(r)  # the whole sequence at once still works
        assert r.PLLSTAT & 0x400, between


def test_a_feed_split_by_a_yield_feeds_nothing_as_an_interrupt_comes_between():
    """UM10120: consecutive VPB cycles "implies that interrupts must be disabled for the duration
    of the PLL feed operation". With an interrupt pending (the VIC's software interrupt on
    channel 4), a firmware that yields between the 0xAA and the 0x55, even for no time, has the
    handler run there (its writes, VICSoftIntClear and VICVectAddr, come between) and the feed
    is void; written together, the handler runs after the 0x55 and the feed takes."""
    for split in (True, False):
        chip = Lpc2131("t")
        r, mcu = chip.regs, chip.mcu
        order = []

        def handler():
            order.append("irq")
            r.VICSoftIntClear = 1 << 4
            r.VICVectAddr = 0

        def firmware():
            r.PLLCFG = 0x23
            r.PLLCON = 1
            r.VICVectAddr0 = handler
            r.VICVectCntl0 = 0x20 | 4
            r.VICIntEnable = 1 << 4
            r.VICSoftInt = 1 << 4  # pending from here: the core takes it at its next chance
            r.PLLFEED = 0xAA
            order.append("aa")
            if split:
                yield 0
            r.PLLFEED = 0x55
            order.append("55")
            yield 1 * MS

        mcu.start(firmware())
        mcu.run_until(2 * MS)
        assert order == (["aa", "irq", "55"] if split else ["aa", "55", "irq"]), split
        assert bool(r.PLLSTAT & 0x400) is not split, split


def test_connect_needs_a_locked_pll_then_cclk_is_m_times_fosc():
    chip = Lpc2131("t")
    r = chip.regs
    r.PLLCFG = 0x23  # M = 4, P = 2
    r.PLLCON = 3  # enable and connect in one feed: not locked yet, so not connected
    _feed(r)
    assert chip.sysctl.cclk == FOSC_HZ and chip.pclk_hz == FOSC_HZ // 4
    _feed(r)  # now the feed finds it locked
    assert chip.sysctl.cclk == 4 * FOSC_HZ and chip.pclk_hz == FOSC_HZ  # VPBDIV = 0: CCLK / 4
    r.VPBDIV = 2
    assert chip.pclk_hz == 2 * FOSC_HZ
    r.VPBDIV = 3  # reserved: the old setting stays
    assert r.VPBDIV == 2 and chip.pclk_hz == 2 * FOSC_HZ
    r.VPBDIV = 1
    assert chip.pclk_hz == 4 * FOSC_HZ == PCLK_HZ


def _arm_pll(r, cfg):
    """PLLCFG = cfg, enabled by a feed, then PLLCON = PLLE | PLLC: the next feed connects."""
    r.PLLCFG = cfg
    r.PLLCON = 1
    _feed(r)
    r.PLLCON = 3


def _enable_then_connect(cfg):
    chip = Lpc2131("t")
    _arm_pll(chip.regs, cfg)
    return chip, chip.regs


# at Fosc = 11.0592 MHz: CCLK = M Fosc, Fcco = 2 P CCLK (PLLCFG = M-1 | PSEL << 5, P = 1 << PSEL)
@pytest.mark.parametrize("cfg, words", [
    (0x03, "Fcco 88473600 Hz is outside"),  # M = 4, P = 1: Fcco 88.5 MHz, below 156
    (0x64, "Fcco 884736000 Hz is outside"),  # M = 5, P = 8: Fcco 884.7 MHz, above 320
    (0x25, "CCLK 66355200 Hz is outside"),  # M = 6, P = 2: CCLK 66.4 MHz above 60 (Fcco 265 MHz is fine)
])
def test_a_pll_out_of_specification_is_a_firmware_fault(cfg, words):
    _chip, r = _enable_then_connect(cfg)
    with pytest.raises(FirmwareFault, match=words):
        _feed(r)


def test_a_pll_within_specification_connects():
    chip, r = _enable_then_connect(0x24)  # M = 5, P = 2: CCLK 55.3 MHz, Fcco 221.2 MHz
    _feed(r)
    assert chip.sysctl.cclk == 5 * FOSC_HZ


def test_reconfiguring_a_connected_pll_is_a_firmware_fault_and_disconnecting_first_is_not():
    chip, r = _enable_then_connect(0x23)
    _feed(r)
    assert chip.sysctl.cclk == 4 * FOSC_HZ
    r.PLLCFG = 0x24
    with pytest.raises(FirmwareFault, match="while the PLL is connected"):
        _feed(r)
    chip, r = _enable_then_connect(0x23)
    _feed(r)
    r.PLLCON = 0  # disconnect and disable, as start-up code does
    _feed(r)
    assert chip.sysctl.cclk == FOSC_HZ
    _arm_pll(r, 0x24)
    _feed(r)
    assert chip.sysctl.cclk == 5 * FOSC_HZ


def test_uart_baud_follows_pclk_and_is_announced_again():
    chip = Lpc2131("t")
    _uart_cfg(chip)
    assert _bauds(chip) == [7200]
    _arm_pll(chip.regs, 0x23)
    _feed(chip.regs)
    chip.regs.VPBDIV = 1
    assert _bauds(chip) == [28800, 115200]  # CCLK / 4, then CCLK


def test_timer_counts_at_the_old_rate_until_the_change_then_at_the_new():
    chip = Lpc2131("t")
    r, mcu = chip.regs, chip.mcu
    r.T0TCR = 1
    mcu.run_until(1 * MS)
    before = r.T0TC
    assert before == FOSC_HZ // 4 // 1000
    start_up(r)
    mcu.run_until(2 * MS)
    assert abs(r.T0TC - (before + PCLK_HZ // 1000)) <= 1  # a PCLK edge either side of the change


def test_timer_match_period_spi_ssp_and_watchdog_follow_pclk():
    for chip, pclk in ((Lpc2131("t"), FOSC_HZ // 4), (booted("t"), PCLK_HZ)):
        r, mcu = chip.regs, chip.mcu
        r.T0MR0 = 999
        r.T0MCR = 3
        r.T0TCR = 1
        r.PINSEL0 = SPI0_PINS
        r.PINSEL1 = SSP_PINS
        spi, ssp = Endpoint(), Endpoint()
        chip.spi0.attach(spi)
        chip.ssp.attach(ssp)
        r.S0SPCCR = 8
        r.S0SPCR = 0x20
        r.S0SPDR = 0
        r.SSPCR0 = 0x0F
        r.SSPCPSR = 16
        r.SSPCR1 = 0x02
        r.SSPDR = 0
        r.WDTC = 1000
        r.WDMOD = 0x01
        r.WDFEED = 0xAA
        r.WDFEED = 0x55
        assert spi.hz == [pclk / 8] and ssp.hz == [pclk / 16]
        period_ns = 1000 * S / pclk
        mcu.run_until(round(period_ns) + 1)
        assert r.T0IR & 1
        assert (r.WDMOD & 0x08) == 0
        mcu.run_until(round(4 * period_ns) + 2)
        assert r.WDMOD & 0x08  # 1000 ticks of PCLK / 4


def test_pwm_period_follows_pclk():
    chip = Lpc2131("t")
    r, mcu = chip.regs, chip.mcu
    r.PINSEL0 = 0x8000  # P0.7 = PWM2
    r.PWMMR0 = 999
    r.PWMMR2 = 500
    r.PWMMCR = 0x2
    r.PWMPCR = 1 << 10
    r.PWMTCR = 0x09
    mcu.run_until(10 * US)
    start_up(r)
    periods = [p[1] for _t, n, p in mcu.take_outputs() if n == "PWM2"]
    # reset, the PLL connected (VPBDIV = 0 still: CCLK / 4), VPBDIV = 1
    assert periods == [round(1000 * S / pclk) for pclk in (FOSC_HZ // 4, FOSC_HZ, PCLK_HZ)]

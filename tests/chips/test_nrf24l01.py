"""nRF24L01 (chips/nrf24l01.py) against its Product Specification v2.0: registers, SPI, states,
timing, FIFOs, what is and is not received, and the auto-acknowledgement it refuses.

The chip is driven here through its own entry points (``select``, ``exchange``, ``set_ce``)
on a bare MCU core, as a board's SPI bus would drive it; time passes only when a test runs
the core (``Bench.run``)."""

import pytest

from robocon.chips import nrf24l01 as nrf
from robocon.chips.core import FirmwareFault, Mcu
from robocon.units import MS, US

ADDR = bytes((0x3C, 0x5A, 0x9E, 0x1D, 0x72))  # LSByte first, as the registers take it
PAYLOAD = bytes(range(0xA0, 0xA8))  # 8 bytes


class Bench:
    """One nRF24L01 on a core of its own; its IRQ pin's levels are logged with their times."""

    def __init__(self):
        self.mcu = Mcu("bench")
        self.irq: list[tuple[int, int]] = []
        self.chip = nrf.Nrf24l01(self.mcu, on_irq=lambda level: self.irq.append((self.mcu.now, level)))

    def run(self, ns: int) -> None:
        """Run the core for ``ns``, the events due at its end included (it ends 1 ns later)."""
        self.mcu.run_until(self.mcu.now + ns + 1)

    def cmd(self, *data: int) -> list[int]:
        self.chip.select(0)
        miso = [self.chip.exchange(b, 8, 0, 4_000_000) for b in data]
        self.chip.select(1)
        return miso

    def write(self, reg: int, *values: int) -> int:
        return self.cmd(nrf.W_REGISTER | reg, *values)[0]

    def read(self, reg: int, n: int = 1) -> list[int]:
        return self.cmd(nrf.R_REGISTER | reg, *[0xFF] * n)[1:]

    def sent(self) -> list[tuple[int, tuple]]:
        return [(t, p) for t, port, p in self.mcu.take_outputs() if port == "RF"]

    def link_setup(self, config: int, address: bytes = ADDR, width: int = len(PAYLOAD)) -> None:
        """The no-ack link settings (protocols/partner.py's: 1 Mbps, 5-byte addresses, CRC 2),
        written in power down, then CONFIG; the crystal started (Tpd2stby)."""
        for reg, v in ((nrf.EN_AA, 0x00), (nrf.SETUP_RETR, 0x00), (nrf.RF_CH, 40), (nrf.RF_SETUP, 0x07),
                       (nrf.EN_RXADDR, 0x01), (nrf.RX_PW_P0, width)):
            self.write(reg, v)
        self.write(nrf.RX_ADDR_P0, *address)
        self.write(nrf.TX_ADDR, *address)
        self.write(nrf.CONFIG, config)
        self.run(nrf.TPD2STBY_NS)
        assert self.chip.state == nrf.STANDBY_I

    def ptx(self) -> None:
        self.link_setup(0x0E)  # EN_CRC, CRCO, PWR_UP

    def prx(self, **kw) -> None:
        self.link_setup(0x0F, **kw)  # ... and PRIM_RX
        self.chip.set_ce(1)
        self.run(nrf.TSTBY2A_NS)  # RX settling
        assert self.chip.listening()
        self.run(1 * MS)  # listening for longer than any packet lasts

    def packet(self, channel=40, rate=1_000_000, address=ADDR, payload=PAYLOAD, crc=2, pcf=0) -> tuple:
        return (channel, rate, address, payload, crc, pcf)

    def hear(self, packet: tuple) -> None:
        """A packet delivered now (its air time ends now), then the core run past it."""
        self.mcu.deliver(self.mcu.now, "RF", packet)
        self.run(1)


# -- registers -------------------------------------------------------------------------------
#: The reset values of Table 23 (nRF24L01 Product Specification v2.0), written out again here
#: from the table rather than taken from the model: register, bytes LSByte first.
DATASHEET_RESET = {
    0x00: [0x08],  # CONFIG: EN_CRC
    0x01: [0x3F],  # EN_AA: all six pipes
    0x02: [0x03],  # EN_RXADDR: pipes 0 and 1
    0x03: [0x03],  # SETUP_AW: 5 bytes
    0x04: [0x03],  # SETUP_RETR: 250 us, 3 retransmits
    0x05: [0x02],  # RF_CH: 2402 MHz
    0x06: [0x0F],  # RF_SETUP: 2 Mbps, 0 dBm, LNA gain
    0x07: [0x0E],  # STATUS: RX_P_NO = 111 (RX FIFO empty)
    0x08: [0x00],  # OBSERVE_TX
    0x09: [0x00],  # CD
    0x0A: [0xE7] * 5,  # RX_ADDR_P0
    0x0B: [0xC2] * 5,  # RX_ADDR_P1
    0x0C: [0xC3],  # RX_ADDR_P2 .. P5: their LSByte
    0x0D: [0xC4],
    0x0E: [0xC5],
    0x0F: [0xC6],
    0x10: [0xE7] * 5,  # TX_ADDR
    0x11: [0x00], 0x12: [0x00], 0x13: [0x00], 0x14: [0x00], 0x15: [0x00], 0x16: [0x00],  # RX_PW_P0..P5
    0x17: [0x11],  # FIFO_STATUS: TX_EMPTY, RX_EMPTY
}


@pytest.mark.parametrize("reg", sorted(DATASHEET_RESET))
def test_every_register_reads_its_reset_value(reg):
    b = Bench()
    expected = DATASHEET_RESET[reg]
    assert b.read(reg, len(expected)) == expected
    assert b.chip.state == nrf.POWER_DOWN


def test_status_is_the_first_miso_byte_of_every_command():
    b = Bench()
    b.prx()
    b.hear(b.packet())
    status = 0x40 | 0 << 1  # RX_DR, the RX FIFO's head from pipe 0
    for command in ([nrf.NOP], [nrf.R_REGISTER | nrf.RF_CH, 0xFF], [nrf.W_REGISTER | nrf.RF_CH, 40],
                    [nrf.FLUSH_TX], [nrf.W_TX_PAYLOAD, 1], [nrf.REUSE_TX_PL]):
        assert b.cmd(*command)[0] == status, command
    assert b.cmd(nrf.R_RX_PAYLOAD, *[0] * 8) == [status, *PAYLOAD]
    assert b.cmd(nrf.NOP) == [0x40 | 0x07 << 1 | 0]  # the FIFO is empty again; RX_DR stays until cleared


def test_status_is_latched_when_csn_falls():
    b = Bench()
    b.prx()
    b.chip.select(0)
    b.hear(b.packet())  # arrives after CSN fell
    assert b.chip.exchange(nrf.NOP) == 0x0E
    b.chip.select(1)
    assert b.cmd(nrf.NOP) == [0x40]


def test_a_five_byte_register_written_short_keeps_its_msbytes():
    b = Bench()
    b.write(nrf.TX_ADDR, 0x11, 0x22)
    assert b.read(nrf.TX_ADDR, 5) == [0x11, 0x22, 0xE7, 0xE7, 0xE7]


def test_pipes_2_to_5_take_their_msbytes_from_pipe_1():
    b = Bench()
    b.write(nrf.RX_ADDR_P1, 0x01, 0x02, 0x03, 0x04, 0x05)
    assert b.chip.pipe_address(3) == bytes((0xC4, 0x02, 0x03, 0x04, 0x05))


def test_status_write_one_clears_each_interrupt_flag_and_the_irq_pin_follows():
    b = Bench()
    b.prx()
    b.hear(b.packet())  # RX_DR
    b.chip.set_ce(0)  # standby-I: registers may be written
    b.chip.regs[nrf.STATUS] |= nrf.TX_DS  # and TX_DS, as a sent packet leaves it
    assert b.irq[-1][1] == 0
    b.write(nrf.STATUS, 0x00)  # writing 0 clears nothing
    assert b.cmd(nrf.NOP)[0] & 0x70 == 0x60
    b.write(nrf.STATUS, 0x40)  # RX_DR only
    assert b.cmd(nrf.NOP)[0] & 0x70 == 0x20 and b.irq[-1][1] == 0
    b.write(nrf.STATUS, 0x0F | 0x20)  # TX_DS; RX_P_NO and TX_FULL are read-only
    assert b.cmd(nrf.NOP)[0] == 0x00 | 0 << 1  # the payload is still in the RX FIFO: RX_P_NO = 0
    assert b.irq[-1][1] == 1


def test_a_masked_flag_does_not_pull_irq_low():
    b = Bench()
    b.link_setup(0x0F | nrf.MASK_RX_DR)
    b.chip.set_ce(1)
    b.run(nrf.TSTBY2A_NS + 1 * MS)
    b.hear(b.packet())
    assert b.cmd(nrf.NOP)[0] & nrf.RX_DR and b.irq == []


# -- W_REGISTER only in power down and standby ----------------------------------------------
def test_w_register_is_refused_in_rx_mode_and_during_rx_settling():
    b = Bench()
    b.link_setup(0x0F)
    b.chip.set_ce(1)  # RX settling
    b.write(nrf.RF_CH, 10)
    b.run(nrf.TSTBY2A_NS)  # RX
    b.write(nrf.RF_CH, 11)
    b.write(nrf.STATUS, 0x70)
    b.write(nrf.CONFIG, 0x0E)
    assert b.read(nrf.RF_CH) == [40] and b.read(nrf.CONFIG) == [0x0F]
    assert b.chip.refused_writes == 4 and b.chip.state == nrf.RX


def test_w_register_is_refused_in_tx_mode():
    b = Bench()
    b.ptx()
    b.cmd(nrf.W_TX_PAYLOAD, *PAYLOAD)
    b.chip.set_ce(1)
    b.run(20 * US)  # TX settling
    b.write(nrf.RF_CH, 12)
    assert b.chip.state == nrf.TX and b.read(nrf.RF_CH) == [40] and b.chip.refused_writes == 1


def test_w_register_is_executed_in_power_down_standby_i_and_standby_ii():
    b = Bench()
    b.write(nrf.RF_CH, 5)  # power down
    assert b.read(nrf.RF_CH) == [5]
    b.ptx()  # written in power down, CONFIG last
    b.write(nrf.RF_CH, 6)  # standby-I
    assert b.read(nrf.RF_CH) == [6]
    b.chip.set_ce(1)
    b.run(nrf.THCE_NS)  # a PTX with CE high and nothing to send
    assert b.chip.state == nrf.STANDBY_II
    b.write(nrf.RF_CH, 7)
    assert b.read(nrf.RF_CH) == [7] and b.chip.refused_writes == 0


# -- TX in each state, and the on-air time ------------------------------------------------------
def test_the_on_air_time_by_hand():
    # ShockBurst (EN_AA = 0, ARC = 0): preamble 1 + address 5 + payload 8 + CRC 2 = 16 bytes =
    # 128 bits, at 1 Mbps 1 us a bit: 128 us
    assert nrf.air_time_ns(1_000_000, 5, 8, 2, 0) == 128_000
    # Enhanced ShockBurst adds the 9-bit packet control field: 137 bits; at 2 Mbps 0.5 us a bit:
    # 68.5 us
    assert nrf.air_time_ns(2_000_000, 5, 8, 2, 9) == 68_500
    # the longest: 1 + 5 + 32 + 2 bytes = 320 bits + 9 = 329 bits at 1 Mbps: 329 us
    assert nrf.air_time_ns(1_000_000, 5, 32, 2, 9) == 329_000


def test_a_tx_from_standby_i_leaves_the_antenna_130_us_plus_its_air_time_after_ce_rose():
    b = Bench()
    b.ptx()
    b.cmd(nrf.W_TX_PAYLOAD, *PAYLOAD)
    t_ce = b.mcu.now
    b.chip.set_ce(1)
    b.run(nrf.THCE_NS)
    b.chip.set_ce(0)  # a 10 us pulse
    b.run(1 * MS)
    # by hand: TX settling 130 us from CE's rise, then 128 us on the air (above): 258 us
    assert b.sent() == [(t_ce + 258_000, (40, 1_000_000, ADDR, PAYLOAD, 2, 0))]
    assert b.cmd(nrf.NOP)[0] == nrf.TX_DS | nrf.RX_P_NO_EMPTY << 1  # sent: TX_DS, the TX FIFO empty
    assert b.read(nrf.FIFO_STATUS) == [0x11]
    assert b.chip.state == nrf.STANDBY_I
    assert b.irq == [(t_ce + 258_000, 0)]


def test_a_tx_with_the_reset_retransmit_setting_is_an_enhanced_shockburst_packet():
    b = Bench()
    b.ptx()
    b.write(nrf.SETUP_RETR, 0x03)  # ARC 3 (EN_AA still 0): the packet control field is sent
    b.write(nrf.RF_SETUP, 0x0F)  # 2 Mbps
    b.cmd(nrf.W_TX_PAYLOAD, *PAYLOAD)
    t_ce = b.mcu.now
    b.chip.set_ce(1)
    b.run(1 * MS)
    assert b.sent() == [(t_ce + 130_000 + 68_500, (40, 2_000_000, ADDR, PAYLOAD, 2, 9))]


def test_a_ce_pulse_shorter_than_thce_sends_nothing():
    b = Bench()
    b.ptx()
    b.cmd(nrf.W_TX_PAYLOAD, *PAYLOAD)
    b.chip.set_ce(1)
    b.run(nrf.THCE_NS - 1_000)
    b.chip.set_ce(0)
    b.run(1 * MS)
    assert b.sent() == [] and b.chip.short_pulses == 1 and b.read(nrf.FIFO_STATUS) == [0x01]


def test_no_tx_in_power_down_or_during_the_crystal_start_up():
    b = Bench()
    for reg, v in ((nrf.EN_AA, 0), (nrf.SETUP_RETR, 0)):
        b.write(reg, v)
    b.cmd(nrf.W_TX_PAYLOAD, *PAYLOAD)
    b.chip.set_ce(1)  # power down: CE does nothing
    b.run(1 * MS)
    b.chip.set_ce(0)
    assert b.sent() == []
    b.write(nrf.CONFIG, 0x0E)  # PWR_UP: the crystal starts
    b.chip.set_ce(1)
    b.run(50 * US)
    b.chip.set_ce(0)  # a pulse inside Tpd2stby
    b.run(nrf.TPD2STBY_NS)
    assert b.chip.state == nrf.STANDBY_I and b.sent() == []


def test_ce_high_through_the_start_up_sends_once_standby_i_is_reached():
    b = Bench()
    for reg, v in ((nrf.EN_AA, 0), (nrf.SETUP_RETR, 0)):
        b.write(reg, v)
    b.cmd(nrf.W_TX_PAYLOAD, *PAYLOAD)
    t0 = b.mcu.now
    b.write(nrf.CONFIG, 0x0E)
    b.chip.set_ce(1)
    b.run(3 * MS)
    (t, _), = b.sent()
    # standby-I at 1.5 ms, then as a CE rise: 130 us of TX settling and the air time (preamble 1 +
    # address 5 + payload 8 + CRC 2 bytes = 128 bits, ShockBurst, at the reset 2 Mbps: 64 us)
    assert t == t0 + nrf.TPD2STBY_NS + 130_000 + 128 * 500


def test_a_payload_uploaded_in_standby_ii_goes_out_130_us_after_csn_rises():
    b = Bench()
    b.ptx()
    b.chip.set_ce(1)
    b.run(100 * US)
    assert b.chip.state == nrf.STANDBY_II
    t_csn = b.mcu.now
    b.cmd(nrf.W_TX_PAYLOAD, *PAYLOAD)
    b.run(1 * MS)
    assert [t for t, _ in b.sent()] == [t_csn + 258_000]
    assert b.chip.state == nrf.STANDBY_II  # CE still high, nothing more to send


def test_a_prx_in_rx_mode_does_not_transmit_what_is_in_its_tx_fifo():
    b = Bench()
    b.prx()
    b.cmd(nrf.W_TX_PAYLOAD, *PAYLOAD)
    b.run(2 * MS)
    assert b.sent() == [] and b.chip.state == nrf.RX and b.read(nrf.FIFO_STATUS) == [0x01]


def test_in_tx_mode_with_ce_held_high_the_next_payload_follows_the_first():
    b = Bench()
    b.ptx()
    b.cmd(nrf.W_TX_PAYLOAD, *PAYLOAD)
    t_ce = b.mcu.now
    b.chip.set_ce(1)
    b.run(200 * US)
    assert b.chip.state == nrf.TX
    b.cmd(nrf.W_TX_PAYLOAD, 1, 2, 3, 4, 5, 6, 7, 8)  # during the first packet
    b.run(1 * MS)
    (t1, p1), (t2, p2) = b.sent()
    assert (t1, p1[3]) == (t_ce + 258_000, PAYLOAD)
    assert (t2, p2[3]) == (t1 + 258_000, bytes(range(1, 9)))  # TX settling again, then its air time
    assert b.chip.state == nrf.STANDBY_II


def test_reuse_tx_pl_sends_the_last_payload_again_on_each_pulse():
    b = Bench()
    b.ptx()
    b.cmd(nrf.W_TX_PAYLOAD, *PAYLOAD)
    for _ in range(2):
        b.chip.set_ce(1)
        b.run(nrf.THCE_NS)
        b.chip.set_ce(0)
        b.run(1 * MS)
        b.cmd(nrf.REUSE_TX_PL)
    assert [p[3] for _, p in b.sent()] == [PAYLOAD, PAYLOAD]
    assert b.read(nrf.FIFO_STATUS)[0] & nrf.FIFO_TX_REUSE


def test_the_tx_fifo_holds_three_payloads_and_a_fourth_is_lost():
    b = Bench()
    for i in range(4):
        b.cmd(nrf.W_TX_PAYLOAD, i)
    assert b.cmd(nrf.NOP)[0] & nrf.TX_FULL and b.read(nrf.FIFO_STATUS) == [0x21] and b.chip.lost_uploads == 1
    b.cmd(nrf.FLUSH_TX)
    assert b.read(nrf.FIFO_STATUS) == [0x11]


# -- reception ----------------------------------------------------------------------------------
def test_a_packet_is_received_into_the_rx_fifo_and_read_out():
    b = Bench()
    b.prx()
    b.hear(b.packet())
    assert b.cmd(nrf.NOP)[0] == nrf.RX_DR | 0 << 1 and b.irq[-1][1] == 0
    assert b.cmd(nrf.R_RX_PAYLOAD, *[0] * 8)[1:] == list(PAYLOAD)
    assert b.read(nrf.FIFO_STATUS) == [0x11]


def test_the_rx_fifo_holds_three_and_discards_a_packet_while_full():
    b = Bench()
    b.prx()
    for i in range(4):
        b.hear(b.packet(payload=bytes([i] * 8)))
    assert b.read(nrf.FIFO_STATUS) == [0x12]  # TX_EMPTY | RX_FULL
    assert b.chip.rejected == {"RX FIFO full": 1}
    assert [b.cmd(nrf.R_RX_PAYLOAD, *[0] * 8)[1] for _ in range(3)] == [0, 1, 2]  # the fourth is gone
    b.hear(b.packet(payload=bytes([9] * 8)))  # room again
    assert b.cmd(nrf.R_RX_PAYLOAD, *[0] * 8)[1] == 9


@pytest.mark.parametrize("change, why", [
    ({"payload": PAYLOAD[:7]}, "payload width"),  # RX_PW_P0 is 8
    ({"channel": 41}, "channel"),
    ({"address": bytes((0x3C, 0x5A, 0x9E, 0x1D, 0x73))}, "address"),
    ({"address": ADDR[:4]}, "address"),  # a 4-byte address against SETUP_AW's 5
    ({"rate": 2_000_000}, "data rate"),
    ({"crc": 1}, "packet format"),
    ({"pcf": 9}, "packet format"),  # Enhanced ShockBurst against a ShockBurst receiver
])
def test_a_packet_that_does_not_fit_the_receiver_is_not_received(change, why):
    b = Bench()
    b.prx()
    b.hear(b.packet(**change))
    assert b.chip.rejected == {why: 1} and b.read(nrf.FIFO_STATUS) == [0x11] and b.irq == []


def test_a_pipe_not_enabled_does_not_receive():
    b = Bench()
    b.prx()
    b.chip.set_ce(0)  # standby-I: EN_RXADDR cannot be written in RX mode
    b.write(nrf.EN_RXADDR, 0x02)  # pipe 1 only
    b.chip.set_ce(1)
    b.run(nrf.TSTBY2A_NS + 1 * MS)
    b.hear(b.packet())
    assert b.chip.rejected == {"address": 1}


@pytest.mark.parametrize("when", ["power down", "standby-I", "RX settling", "started during settling"])
def test_no_reception_unless_listening_for_the_whole_packet(when):
    b = Bench()
    if when != "power down":
        b.link_setup(0x0F)
    if when == "RX settling":
        b.chip.set_ce(1)
        b.run(100 * US)
    if when == "started during settling":  # listening from 130 us; the packet's 128 us began before
        b.chip.set_ce(1)
        b.run(nrf.TSTBY2A_NS + 127 * US)
    b.hear(b.packet())
    assert b.chip.rejected == {"not listening": 1} and b.chip.received == 0


# -- what the model refuses ---------------------------------------------------------------------
def test_a_tx_with_auto_ack_on_pipe_0_is_refused_naming_en_aa():
    b = Bench()
    b.ptx()
    b.write(nrf.EN_AA, 0x01)
    b.cmd(nrf.W_TX_PAYLOAD, *PAYLOAD)
    b.chip.set_ce(1)
    with pytest.raises(nrf.NotModelled, match="EN_AA = 0x01.*SETUP_RETR = 0x00"):
        b.run(nrf.THCE_NS)


def test_rx_mode_with_auto_ack_on_an_enabled_pipe_is_refused_naming_en_aa():
    b = Bench()
    for reg, v in ((nrf.EN_AA, 0x3F),):  # the reset value
        b.write(reg, v)
    b.write(nrf.CONFIG, 0x0F)
    b.run(nrf.TPD2STBY_NS)
    with pytest.raises(nrf.NotModelled, match="EN_AA = 0x3f"):
        b.chip.set_ce(1)


def test_carrier_detect_reads_0_outside_rx_and_is_refused_in_rx_mode():
    """CD: the model hears a packet only once it has ended, so in RX mode, where the part's CD
    would follow the channel, a read is refused rather than always saying "free"."""
    b = Bench()
    assert b.read(nrf.CD) == [0]  # power down: the part's CD is 0 too
    b.prx()
    b.run(nrf.TSTBY2A_NS)
    assert b.chip.state == nrf.RX
    with pytest.raises(nrf.NotModelled, match="CD"):
        b.read(nrf.CD)


def test_not_modelled_is_a_firmware_fault_and_activate_is_refused():
    assert issubclass(nrf.NotModelled, FirmwareFault)
    b = Bench()
    with pytest.raises(nrf.NotModelled, match="ACTIVATE"):
        b.cmd(nrf.ACTIVATE, nrf.ACTIVATE_KEY)
    assert b.cmd(nrf.R_RX_PL_WID, 0xFF) == [0x0E, 0x00]  # deactivated: zeros


def test_a_byte_that_is_no_command_is_a_firmware_fault():
    with pytest.raises(FirmwareFault, match="no command"):
        Bench().cmd(0x40)


def test_sck_above_8_mhz_is_taken_a_bit_late():
    b = Bench()
    b.chip.select(0)
    assert b.chip.exchange(nrf.R_REGISTER | nrf.RF_CH, 8, 0, 11_059_200) == 0x0E >> 1
    b.chip.select(1)


def test_a_16_bit_frame_is_two_bytes():
    b = Bench()
    b.chip.select(0)
    assert b.chip.exchange(nrf.R_REGISTER << 8 | 0xFF, 16) == 0x0E << 8 | 0x08  # STATUS, CONFIG
    b.chip.select(1)

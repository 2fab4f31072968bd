"""ATmega128 Timer/Counter1, 16 bits: fast PWM with ICR1 as TOP (mode 14) on OC1A/B/C
(datasheet "16-bit Timer/Counter (Timer/Counter 1 and Timer/Counter 3)").

What the mechanism board uses, and only that: WGM13:0 = 14 (TCCR1A WGM11:10 = 2, TCCR1B
WGM13:12 = 3), the clock from CS12:0 (stopped, clk, /8, /64, /256, /1024; the external T1
clock is not modelled), a period of (ICR1 + 1) ticks, and each compare output in
non-inverting (COM1x1:0 = 2: set at BOTTOM, cleared at the match, high for OCR1x + 1 ticks;
OCR1x = TOP is constantly high) or inverting (3) mode. In the PWM modes OCR1x is double
buffered: a write takes effect at the next BOTTOM, the start of the next period (with the clock
stopped, when it starts). ICR1 can be written only in a mode that uses it as TOP (8, 10, 12,
14): set the mode first. The 16-bit registers go through the shared TEMP byte: write the high
byte first, then the low byte (which writes both); reading ICR1's low byte
latches its high byte for the read after; OCR1x reads do not use TEMP. Periods are counted
from time zero (the prescaler runs freely), not from the clock's start.

An output is a level of effort, as the LPC's PWM (chips/lpc213x/pwm.py): port ``"OC1A"``
(``OC1B``, ``OC1C``) gets ``(duty, period_ns)`` whenever its duty or period changes. It
drives its pin only when the pin's DDRB bit makes it an output (PB5, PB6, PB7: "the DDR bit
... must be set to enable the output driver"), the mode is 14, the clock runs and COM1x is
2 or 3; otherwise its duty is 0. Not modelled: the other WGM modes (an output in one reads
duty 0), input capture and the interrupts (TIMSK's Timer1 bits are Timer0's register's).

TCNT1 reads the count in the phase the model's periods run in: ticks of the prescaled clock
since time zero, modulo ICR1 + 1, so that it is 0 at each BOTTOM the outputs change at (the
silicon's counter starts at 0 when its clock starts: its phase differs from the model's by
where the clock was started). With the clock stopped it holds the count it had when the clock
stopped (0 from reset); after a restart it follows the model's phase again. Its 16 bits go
through TEMP as ICR1's do (the low byte's read latches the high byte). A TCNT1 write (which
would move the counter's phase) and a read in a mode other than 14 with the clock running
raise ``NotModelled``, rather than give a value the part would not.
"""

from robocon.chips.core import NotModelled
from robocon.units import S

_PRESCALE = (0, 1, 8, 64, 256, 1024, 0, 0)  # CS12:0 6 and 7: the external T1 pin (not modelled)
OUTPUTS = (("A", 5, 6), ("B", 6, 4), ("C", 7, 2))  # channel, PB pin, COM1x shift in TCCR1A
MODE_FAST_PWM_ICR1 = 14
ICR1_TOP_MODES = (8, 10, 12, 14)  # "the ICR1 Register can only be written when using a Waveform Generation mode
#                                     that utilizes the ICR1 Register for defining the counter's TOP value"


class Timer1:
    __slots__ = ("_ev", "_held", "_last", "f_cpu", "icr", "mcu", "ocr", "pending", "portb", "tccr1a", "tccr1b",
                 "temp")

    def __init__(self, mcu, f_cpu: int, portb):
        self.mcu = mcu
        self.f_cpu = f_cpu
        self.portb = portb  # the DDRB bits enable the OC pins' drivers
        self.tccr1a = self.tccr1b = 0
        self.icr = 0
        self.ocr = {"A": 0, "B": 0, "C": 0}  # in effect
        self.pending = {}  # written, taking effect at the next BOTTOM
        self.temp = 0
        self._held = 0  # TCNT1 while the clock is stopped (None: it ran in a mode the model does not count in)
        self._ev = None
        self._last = {c: (0.0, 0) for c, _, _ in OUTPUTS}
        portb.on_ddr = self._outputs

    def mode(self) -> int:
        return (self.tccr1b >> 3 & 3) << 2 | self.tccr1a & 3

    def _div(self) -> int:
        return _PRESCALE[self.tccr1b & 7]

    def period_ns(self) -> int:
        div = self._div()
        return round((self.icr + 1) * div * S / self.f_cpu) if div else 0

    def _outputs(self) -> None:
        running = self._div() and self.mode() == MODE_FAST_PWM_ICR1
        period = self.period_ns()
        top = self.icr
        for channel, pin, shift in OUTPUTS:
            com = self.tccr1a >> shift & 3
            last = self._last[channel]
            if running and com >= 2 and self.portb.ddr >> pin & 1:
                duty = min(self.ocr[channel] + 1, top + 1) / (top + 1)
                state = (1.0 - duty if com == 3 else duty, period)
            else:
                state = (0.0, last[1])
            if state != last:
                self._last[channel] = state
                self.mcu.emit(f"OC1{channel}", state)

    def _bottom(self, _arg=None) -> None:
        """The next period starts: the buffered compare values take effect."""
        self._ev = None
        self.ocr.update(self.pending)
        self.pending.clear()
        self._outputs()

    def _w_ocr(self, channel: str, value: int) -> None:
        if self.mode() == MODE_FAST_PWM_ICR1:  # double buffered, whether the clock runs or not
            self.pending[channel] = value
            if not self._div():
                return  # taken at the first BOTTOM once the clock starts (_w_tccr1b)
            if self._ev is None:
                ticks = (self.icr + 1) * self._div()
                # periods run from time zero while the clock runs (the prescaler is free-running)
                k = self.mcu.now * self.f_cpu // (ticks * S) + 1
                self._ev = self.mcu.at(-((-k * ticks * S) // self.f_cpu), self._bottom, None)
        else:
            self.ocr[channel] = value  # no PWM mode: no double buffering
            self._outputs()

    def _w16(self, setter):
        """The low byte's write: the 16-bit value is TEMP (the high byte written before) and it."""
        return lambda v: setter(self.temp << 8 | v & 0xFF)

    def _w_temp(self, v) -> None:
        self.temp = v & 0xFF

    def _r16_low(self, value_fn):
        def read():
            v = value_fn()
            self.temp = v >> 8
            return v & 0xFF

        return read

    def _w_icr(self, v) -> None:
        if self.mode() not in ICR1_TOP_MODES:
            return  # ignored by the silicon: set the mode first
        self.icr = v
        self._outputs()

    def _w_tccr1a(self, v) -> None:
        self.tccr1a = v & 0xFF
        self._outputs()

    def count(self) -> int:
        """TCNT1 (module docstring): the model's count, held while the clock is stopped."""
        div = self._div()
        if not div:
            if self._held is None:  # stopped while counting in a mode the model does not count in
                raise NotModelled("ATmega128 TCNT1: the clock stopped while Timer1 counted in a mode this "
                                  f"model does not count in (only mode {MODE_FAST_PWM_ICR1}): its count is unknown")
            return self._held
        if self.mode() != MODE_FAST_PWM_ICR1:
            raise NotModelled(f"ATmega128 TCNT1: Timer1 counts only in mode {MODE_FAST_PWM_ICR1} in this model "
                              f"(the mode is {self.mode()})")
        return self.mcu.now * self.f_cpu // (div * S) % (self.icr + 1)

    def _w_tcnt1(self, _v) -> None:
        raise NotModelled("ATmega128 TCNT1: a write is not modelled (it would move the counter's phase, which "
                          "the model's periods keep from time zero)")

    def _w_tccr1b(self, v) -> None:
        started = not self._div() and _PRESCALE[v & 7]
        if self._div() and not _PRESCALE[v & 7]:  # the clock stops: the counter holds (unknown in another mode)
            self._held = self.count() if self.mode() == MODE_FAST_PWM_ICR1 else None
        self.tccr1b = v & 0xDF
        if started and self.pending:  # the counter starts at BOTTOM: the buffered values load
            self.ocr.update(self.pending)
            self.pending.clear()
        self._outputs()

    def registers(self) -> dict:
        table = {
            "TCCR1A": (lambda: self.tccr1a, self._w_tccr1a),
            "TCCR1B": (lambda: self.tccr1b, self._w_tccr1b),
            "TCNT1H": (lambda: self.temp, self._w_tcnt1),
            "TCNT1L": (self._r16_low(self.count), self._w_tcnt1),
            "ICR1H": (lambda: self.temp, self._w_temp),
            "ICR1L": (self._r16_low(lambda: self.icr), self._w16(self._w_icr)),
        }
        for channel, _, _ in OUTPUTS:
            # reading OCR1x does not involve TEMP (datasheet "Accessing 16-bit Registers")
            table[f"OCR1{channel}H"] = (lambda c=channel: self.pending.get(c, self.ocr[c]) >> 8, self._w_temp)
            table[f"OCR1{channel}L"] = (lambda c=channel: self.pending.get(c, self.ocr[c]) & 0xFF,
                                        self._w16(lambda v, c=channel: self._w_ocr(c, v)))
        return table

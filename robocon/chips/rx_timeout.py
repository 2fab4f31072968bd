"""The idle time-out of a receive FIFO: the 16C550's character time-out, the SSP's RTIM.

It fires when the FIFO holds data and no word has entered or left it for
``span()`` ns. One queue event is outstanding at a time; when it comes due early
(activity moved the deadline) it re-arms itself from the last activity, so a
busy FIFO costs one event per time-out span, not one per word.
"""


class RxTimeout:
    __slots__ = ("mcu", "fired", "last", "_span", "_armable", "_on_fire", "_ev")

    def __init__(self, mcu, span, armable, on_fire):
        self.mcu = mcu
        self.fired = False
        self.last = 0  # time a word last entered or left the FIFO
        self._span = span  # () -> ns of silence that make a time-out
        self._armable = armable  # () -> whether a time-out can happen (data held, FIFO on)
        self._on_fire = on_fire
        self._ev = None

    def touch(self) -> None:
        """A word entered or left the FIFO now."""
        self.last = self.mcu.now
        if self._ev is None and self._armable():
            self._ev = self.mcu.at(self.last + self._span(), self._check)

    def _check(self, _arg) -> None:
        self._ev = None
        if not self._armable():
            return
        due = self.last + self._span()
        if self.mcu.now >= due:
            self.fired = True
            self._on_fire()
        else:
            self._ev = self.mcu.at(due, self._check)

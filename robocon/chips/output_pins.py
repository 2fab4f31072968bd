"""What every GPIO port shares: output-pin changes become port events and watcher calls.

A port keeps the levels it drove (``_drive``) and which pins were outputs
(``_outmask``); after any register write it hands the new pair to
``_emit_changes``, which emits each pin that changed level or became an output
on its port (``P0.7``, ``PE2``) and calls the on-board watchers of that pin.
A watched pin that stops being an output tells its watchers the level it now
reads (the input's), so a watcher's idea of the pin is never stale.
"""


class OutputPins:
    __slots__ = ()

    def watch_output(self, pin: int, fn) -> None:
        """Call ``fn(level)`` whenever output ``pin`` changes (an on-board wire)."""
        self._out_watch.setdefault(pin, []).append(fn)

    def _emit_changes(self, outmask: int, drive: int) -> None:
        changes = ((drive ^ self._drive) | (outmask & ~self._outmask)) & outmask
        released = self._outmask & ~outmask
        self._drive = drive
        self._outmask = outmask
        while changes:
            low = changes & -changes
            changes ^= low
            pin = low.bit_length() - 1
            level = 1 if drive & low else 0
            self.mcu.emit(self._names[pin], level)
            watchers = self._out_watch.get(pin)
            if watchers:
                for fn in watchers:
                    fn(level)
        if released:
            self._tell_released(released)

    def _tell_released(self, released: int) -> None:
        for pin, watchers in self._out_watch.items():
            if released >> pin & 1:
                level = self.level(pin)
                for fn in watchers:
                    fn(level)

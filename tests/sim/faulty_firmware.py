"""Deliberately broken firmware for the kernel's fault tests (loaded by name from a wiring)."""

import os
import signal

from robocon.mcu_mech.firmware import MechFirmware
from robocon.units import MS

FAIL_AT_NS = 50 * MS  # the board breaks 50 ms into the match


class _Faulty(MechFirmware):
    """The mechanism board's firmware, until it breaks at 50 ms."""

    def main(self):
        yield FAIL_AT_NS
        self.fail()
        yield from super().main()


class RaisingFirmware(_Faulty):
    def fail(self):
        raise ZeroDivisionError("division by zero in the lift PID")


class SpinningFirmware(_Faulty):
    def fail(self):
        while True:  # a C `while (1);` with the interrupts off: never yields
            pass


class SuicidalFirmware(_Faulty):
    def fail(self):
        os.kill(os.getpid(), signal.SIGKILL)


class BrokenAtBuildFirmware(MechFirmware):
    """Fails while its board is built (a bad constant table in its constructor)."""

    def __init__(self, chip, rom=None):
        super().__init__(chip, rom)
        raise KeyError("lift table entry 7")


class LateRaisingFirmware(MechFirmware):
    """Breaks at 1 s, after the multi-process placement has pinned the processes (sim/placement.py)."""

    def main(self):
        yield 1000 * MS
        raise ZeroDivisionError("division by zero in the lift PID, late")

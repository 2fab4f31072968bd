"""Where a multi-process match's processes run, on a machine with fewer cores than processes.

A board process sleeps on its pipe between quanta. The hub's grant wakes it with a pipe
write, a *synchronous* wake-up to Linux: the scheduler puts the woken board on the
hub's own core (the waker is expected to sleep soon) and lets it preempt the hub there.
With five boards and two cores the busiest boards then take turns on the hub's core
while the other core idles: the hub's writes took 190-290 us each (docs/PERFORMANCE.md,
"Speed (issue 12): multi-process, where the wake-up tax goes").

``auto`` (the default of ``robocon match --affinity``): the hub reads each board process's
cpu time (``/proc/PID/stat``) at ``WINDOW_NS[0]`` and ``WINDOW_NS[1]`` of virtual time (after
the start-up: the vision laptop's view of the field is built over the first quanta), gives
each of the busiest boards over that window a core of its own, one fewer than the cores, and
pins the hub and every other board to the remaining core; the hub then grants the
boards with a core of their own first. It was measured on two cores (``MEASURED_CORES``):
on any other count nothing is pinned, nor where the busiest board works less than
``PIN_MIN_S_PER_QUANTUM`` a quantum: a board on a core of its own pays a wake-up across
cores at each grant and each answer (a one-byte pipe round trip: 41-54 us across cores,
4.6 us on one, issue 12's measure), which only a longer piece of work in parallel repays
(measured: 0.93 of the unpinned wall at 1 ms and 500 us quanta, 1.1 at 100 us, where the
gyro board works about 30 us a quantum). ``off`` leaves every process where the scheduler
puts it. Placement changes only wall time: the capture is the same byte for byte
(tests/sim/test_placement.py), as it is whatever the machine's speed, unless the wall-clock
watchdog (``--watchdog``) runs out for a board slowed past it, pinned or not.
"""

import os

from robocon.units import NEVER

AFFINITIES = ("auto", "off")
DEFAULT_AFFINITY = "auto"
WINDOW_NS = (200_000_000, 700_000_000)  # half a second of virtual time: each board's share of the work shows
HUB = "hub"
#: the core counts the rule was measured on (docs/PERFORMANCE.md); elsewhere nothing is pinned until
#: someone measures it there (a laptop's four cores may want another split)
MEASURED_CORES = (2,)
PIN_MIN_S_PER_QUANTUM = 100e-6  # about two cross-core round trips of the pipes (41-54 us each)


def usable_cpus() -> list[int]:
    """The cores this process may run on (none where the platform cannot pin)."""
    return sorted(_affinity())


def cpu_s(pid: int) -> float | None:
    """User + system cpu seconds of process ``pid`` so far (Linux ``/proc``), or None."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            stat = f.read()
    except OSError:
        return None
    fields = stat[stat.rindex(b")") + 2:].split()  # after "pid (comm) ": the state is field 3
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime, stime: fields 14, 15


def plan(loads: dict[str, float], cpus: list[int], quanta: int = 1) -> dict[str, int] | None:
    """Process name (a board's, or ``HUB``) -> core, for boards that used cpu seconds ``loads``
    over ``quanta`` quanta, on the cores ``cpus``; None where nothing should be pinned: a core
    count the rule was not measured on (``MEASURED_CORES``), as many cores as processes, or the
    busiest board under ``PIN_MIN_S_PER_QUANTUM`` a quantum. The busiest boards (ties in name
    order) get ``cpus[1:]``, one each; the hub and the rest share ``cpus[0]``."""
    if len(cpus) not in MEASURED_CORES or len(cpus) >= len(loads) + 1:
        return None
    if max(loads.values(), default=0.0) < PIN_MIN_S_PER_QUANTUM * quanta:
        return None
    busiest = sorted(loads, key=lambda name: (-loads[name], name))
    where = {HUB: cpus[0]}
    for i, name in enumerate(busiest):
        where[name] = cpus[1 + i] if i < len(cpus) - 1 else cpus[0]
    return where


class Placement:
    """Reads the boards' cpu time at the window's start, decides at its end and pins (``auto``).
    The hub calls ``apply`` when its time reaches ``due_ns`` (``NEVER`` once decided)."""

    def __init__(self, nodes, quantum_ns: int, cpus: list[int] | None = None):
        self.nodes = [node for node in nodes if node.remote]
        self.quantum_ns = quantum_ns
        self.cpus = usable_cpus() if cpus is None else cpus
        self.due_ns = WINDOW_NS[0]
        self._start: dict[str, float] | None = None  # each board's cpu seconds at the window's start
        self.chosen: dict[str, int] | None = None  # what was pinned where (the summary's "placement")
        self._hub_was = _affinity()  # the hub's own cores, given back by restore()
        self._pinned = False  # the hub's thread was (perhaps partly) pinned: restore() must undo it

    def apply(self, boards: list) -> list:
        """At the window's start, note the cpu times; at its end, pin the processes and return
        the grant order: the boards with a core of their own first, then the others, each
        part in ``boards``' order."""
        now = {}
        for node in self.nodes:
            s = cpu_s(node.process.pid)
            if s is None:
                self.due_ns = NEVER
                return boards
            now[node.name] = s
        if self._start is None:
            self._start, self.due_ns = now, WINDOW_NS[1]
            return boards
        self.due_ns = NEVER
        quanta = (WINDOW_NS[1] - WINDOW_NS[0]) // self.quantum_ns
        where = plan({name: s - self._start[name] for name, s in now.items()}, self.cpus, quanta)
        if where is None:
            return boards
        self._pinned = True  # before the first call: a signal or a failure half-way is undone too
        try:
            os.sched_setaffinity(0, {where[HUB]})
            for node in self.nodes:
                os.sched_setaffinity(node.process.pid, {where[node.name]})
        except OSError:  # a board that has just died (the hub's death watch reports it): no pinning
            self.restore()
            return boards
        self.chosen = where
        own = {name for name, cpu in where.items() if cpu != where[HUB]}
        # the hub's process outlives the match (a test, a replay, a campaign): restore() unpins it
        order = [b for b in boards if b.name in own] + [b for b in boards if b.name not in own]
        return boards if order == boards else order

    def restore(self) -> None:
        """Give the hub's thread back the cores it had (the board processes end with the match)."""
        if self._pinned and self._hub_was:
            self._pinned = False
            try:
                os.sched_setaffinity(0, self._hub_was)
            except OSError:
                pass


def _affinity() -> set[int]:
    """This thread's cores (empty where the platform cannot say)."""
    try:
        return os.sched_getaffinity(0)
    except (AttributeError, OSError):
        return set()

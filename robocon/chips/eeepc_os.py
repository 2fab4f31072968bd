"""The vision laptop's operating system, as far as the program's timing needs it (thesis 7.3).

One Celeron M core shared by the program's threads under Windows XP's dispatcher (the
tables of 7.3 come from the program's Windows build, VC6 and MFC; docs/VISION.md):

- A thread's priority is its process's base, 8 (NORMAL_PRIORITY_CLASS), plus the value
  it gave ``SetThreadPriority`` (``THREAD_PRIORITY_LOWEST`` -2 .. ``HIGHEST`` 2;
  ``TIME_CRITICAL`` is 15 and ``IDLE`` 1 whatever the base).
- The highest-priority ready thread runs. A thread made ready at a higher priority than
  the running one takes the core at once; the one it preempted keeps the rest of its
  quantum and is first in line at its priority.
- Threads of one priority take turns of one quantum; a thread whose quantum ends goes
  behind the others ready at its priority (alone there, it runs on with a new quantum).
- A thread that waits leaves the core; when its wait is over it queues behind the
  threads ready at its priority, with a new quantum.
- Every change of the running thread costs ``switch_ns`` of the core's time.
- The serial driver (COM1's IRQ4) feeds the 16550's transmit FIFO from its buffer, 16
  characters at a time, as Linux's and Windows' 8250/16550 drivers do.

Not modelled: Windows' dynamic boosts (a thread released from a wait, the balance set
manager's lift of a thread starved for seconds: so a busy poller above the workers would
starve them for good, and the program's options do not allow one), the quantum charged
at clock ticks rather than to the nanosecond, and the interrupt handlers' own cost
(microseconds a frame).

A thread is a generator. What it yields says what it does:

``yield 2_000_000``            compute for 2 ms of the core's time (preemptible)
``yield lambda: cam.frames > n``
                               wait, off the core, until the condition is true; it is
                               re-checked whenever another thread has run or a device
                               has told the OS (``notify``)
``yield Spin(lambda: ...)``    busy-poll until the condition is true: the thread keeps the
                               core (its quantum, its turn) and looks again each time it
                               is given the core (a loop around a non-blocking read)

The scheduler runs as the chip's one firmware context (``run``), on the core's event queue.
"""

from collections import deque

from robocon.chips.core import FirmwareFault

NORMAL_BASE = 8
TIME_CRITICAL, IDLE = 15, -15
PRIORITY_NAMES = {15: "TIME_CRITICAL", 2: "HIGHEST", 1: "ABOVE_NORMAL", 0: "NORMAL", -1: "BELOW_NORMAL",
                  -2: "LOWEST", -15: "IDLE"}
TX_LOAD = 16  # characters the serial driver puts in the 16550's FIFO on each THRE
_FOREVER = 1 << 62


def priority_of(value: int) -> int:
    """The dispatcher's priority (1..15) of a thread given ``SetThreadPriority(value)``."""
    if value not in PRIORITY_NAMES:
        raise ValueError(f"SetThreadPriority takes {sorted(PRIORITY_NAMES)}, got {value}")
    if value == TIME_CRITICAL:
        return 15
    if value == IDLE:
        return 1
    return NORMAL_BASE + value


class Spin:
    """What a busy-polling thread yields: ``until`` is its loop's condition."""

    __slots__ = ("until",)

    def __init__(self, until):
        self.until = until


class Thread:
    __slots__ = ("name", "gen", "priority", "need", "spin", "wait", "quantum_left", "cpu_ns", "runs")

    def __init__(self, name: str, gen, priority: int, quantum_ns: int):
        self.name = name
        self.gen = gen
        self.priority = priority
        self.need = 0  # ns of computing still owed by its last yield
        self.spin = None  # the condition of a busy poll, or None
        self.wait = None  # the condition of a wait, or None (ready)
        self.quantum_left = quantum_ns
        self.cpu_ns = 0
        self.runs = 0  # times it was given the core


class Os:
    def __init__(self, mcu, quantum_ns: int, switch_ns: int):
        if quantum_ns <= 0 or switch_ns < 0:
            raise ValueError("the quantum must be positive and the switch cost not negative")
        self.mcu = mcu
        self.quantum_ns = quantum_ns
        self.switch_ns = switch_ns
        self.threads: list[Thread] = []
        self._ready: dict[int, deque] = {}
        self._waiting: list[Thread] = []
        self._current: Thread | None = None
        self._resched = False
        self._slice_start = None  # when the running slice began (None: none running)
        self._alone = False  # the running slice was started with no other thread ready at its priority
        self.switches = 0
        self._dispatched = False
        self.idle_ns = 0
        self._tx = deque()
        self._uart = None

    # -- threads ----------------------------------------------------------------
    def CreateThread(self, name: str, gen, priority_value: int = 0) -> Thread:
        """Start a thread at ``SetThreadPriority(priority_value)``; it is ready at once."""
        th = Thread(name, gen, priority_of(priority_value), self.quantum_ns)
        self.threads.append(th)
        self._queue(th)
        return th

    def _queue(self, th: Thread) -> None:
        q = self._ready.get(th.priority)
        if q is None:
            q = self._ready[th.priority] = deque()
        q.append(th)

    def _pick(self) -> Thread | None:
        best = None
        for prio, q in self._ready.items():
            if q and (best is None or prio > best):
                best = prio
        return self._ready[best][0] if best is not None else None

    def notify(self) -> None:
        """A device changed what a thread may wait on (a frame arrived): end the waits that are
        over, and take the core from the running thread if one of them outranks it."""
        woke = self._end_waits()
        cur = self._current
        # an equal one woken ends a slice run alone: the quantum counts again
        if (woke is not None and (cur is None or woke > cur.priority or woke == cur.priority and self._alone)
                or cur is not None and cur.spin is not None and cur.spin.until()):
            self._resched = True

    def _end_waits(self) -> int | None:
        """Make ready every waiting thread whose condition holds; the highest priority woken."""
        top = None
        if self._waiting:
            still = []
            for th in self._waiting:
                if th.wait():
                    th.wait = None
                    th.quantum_left = self.quantum_ns  # a thread back from a wait starts a new quantum
                    self._queue(th)
                    top = th.priority if top is None or th.priority > top else top
                else:
                    still.append(th)
            self._waiting = still
        return top

    def _advance(self, th: Thread) -> None:
        """Run the thread's code (zero virtual time) up to what it asks for next."""
        while True:
            try:
                req = th.gen.send(None)
            except StopIteration:
                self._ready[th.priority].remove(th)
                self.threads.remove(th)
                return
            if req.__class__ is int:
                if req < 0:
                    raise FirmwareFault(f"{self.mcu.name}: thread {th.name} computes for {req} ns")
                if req:
                    th.need = req
                    return
            elif req.__class__ is Spin:
                if not req.until():
                    th.spin, th.need = req, _FOREVER
                    return
            elif callable(req):
                if not req():
                    th.wait = req
                    self._ready[th.priority].remove(th)
                    self._waiting.append(th)
                    return
            else:
                raise FirmwareFault(f"{self.mcu.name}: thread {th.name} yielded {req!r}")

    # -- the core ---------------------------------------------------------------
    def run(self):
        """The core: give it to the highest-priority ready thread, slice by slice (a generator
        for the chip's firmware context)."""
        mcu = self.mcu
        while True:
            self._end_waits()
            th = self._pick()
            if th is None:
                self._current = None
                start = mcu.now
                self._resched = False
                yield lambda: self._resched
                self.idle_ns += mcu.now - start
                continue
            if th is not self._current:
                if self._dispatched:  # the first thread of all starts on a fresh core
                    self.switches += 1
                    if self.switch_ns:
                        yield self.switch_ns
                self._dispatched = True
                self._current = th
                th.runs += 1
                continue  # the switch took time: look again at who should run
            if th.spin is not None and th.spin.until():
                th.spin, th.need = None, 0
            if th.need == 0:
                self._advance(th)
                continue
            q = self._ready[th.priority]
            # alone at its priority, its quantum ends change nothing (a new quantum each time):
            # one slice to the end of its need, cut short only by a wake-up (notify)
            self._alone = alone = len(q) == 1
            run = th.need if alone else min(th.need, th.quantum_left)
            self._slice_start = start = mcu.now
            self._resched = False
            tick = mcu.at(start + run, self._slice_end) if run != _FOREVER else None
            yield lambda: self._resched
            mcu.cancel(tick)
            ran = mcu.now - start
            self._slice_start = None
            th.cpu_ns += ran
            if th.need != _FOREVER:
                th.need -= ran
            left = th.quantum_left - ran
            if left <= 0:
                over = -left % self.quantum_ns  # how far into the quantum it was renewed in while alone
                if over == 0 and th.need == 0 and len(q) > 1:
                    left = 0  # its step and its quantum end together: its code runs, the turn passes after
                else:
                    left = self.quantum_ns - over
                    if over == 0 and len(q) > 1 and q[0] is th:
                        q.rotate(-1)  # its quantum ends now: behind the others of its priority
            th.quantum_left = left

    def _slice_end(self, _arg) -> None:
        self._resched = True

    # -- the serial driver ----------------------------------------------------------
    def attach_serial(self, chip) -> None:
        """COM1's driver: its interrupt (THRE) refills the transmit FIFO from the OS's buffer."""
        self._uart = chip.regs
        chip.pic.handler = self._com1_irq

    def WriteFile(self, data: bytes) -> None:
        """Queue characters for COM1; the call returns at once and the driver sends them."""
        self._tx.extend(data)
        self._uart.IER = 0x02  # THRE interrupt: at once if the FIFO is empty, else when it empties

    def _com1_irq(self) -> None:
        r, tx = self._uart, self._tx
        _ = r.IIR  # acknowledge THRE
        n = 0
        while tx and n < TX_LOAD:
            r.THR = tx.popleft()
            n += 1
        if not tx:
            r.IER = 0x00  # nothing left to send: no more THRE interrupts

    def cpu_ns(self, th: Thread) -> int:
        """The core time ``th`` has had, its running slice's so far included."""
        running = th is self._current and self._slice_start is not None
        return th.cpu_ns + (self.mcu.now - self._slice_start if running else 0)

    def report(self) -> dict:
        return {"switches": self.switches, "idle_ns": self.idle_ns,
                "threads": {th.name: {"priority": th.priority, "cpu_ns": self.cpu_ns(th), "runs": th.runs}
                            for th in self.threads}}

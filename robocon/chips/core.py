"""The core of a virtual MCU: its local clock, event queue, firmware contexts and ports.

A board runs as a discrete-event machine on virtual time. Peripherals schedule
their side effects (a timer match, the end of a UART byte, an SPI frame) as
events; the firmware's superloop is a generator that runs in zero time until it
waits, and says how by what it yields:

``yield 2_000``            busy for 2 us (a delay loop, computing, a poll cost)
``yield lambda: r.S0SPSR & SPIF``
                           poll a condition; it is re-checked after every event
                           on this board, so the loop resumes at the exact
                           virtual time the condition becomes true

Interrupt handlers are plain methods (run atomically at the event's time) or
generators (they may wait too, like a C handler spinning on a FIFO flag; the
main loop stays frozen until they return). IRQs are masked while a handler runs,
as on the ARM7 core with its I bit set on IRQ entry.

The outside world reaches a board only through named ports (simavr's signals):
``deliver(t, port, payload)`` queues an input, ``emit(port, payload)`` records
an output at the current time into ``outbox``.
"""

from heapq import heappop, heappush
from types import GeneratorType

from robocon.units import NEVER


def _noop(_arg):
    return None


class FirmwareFault(Exception):
    """Raised by the core when a board's firmware itself is broken."""


class NotModelled(FirmwareFault):
    """The firmware relies on a feature of the part its model cannot simulate faithfully: said,
    rather than answered with a value the silicon would not give."""


class _Context:
    """One thread of firmware control: the superloop or a running handler."""

    __slots__ = ("gen", "resume_at", "until")

    def __init__(self, gen):
        self.gen = gen
        self.resume_at = None  # virtual time to resume at, or None
        self.until = None  # predicate polled after every event, or None


class Mcu:
    """Local virtual time, events and firmware contexts of one board."""

    def __init__(self, name: str):
        self.name = name
        self.now = 0
        self.outbox: list[tuple[int, str, object]] = []
        self.ports: dict[str, object] = {}
        self.irq_pending = False  # set by the interrupt controller
        self.irq_masked = False
        self.vic = None  # interrupt controller: has dispatch() -> handler or None
        self.halted = False  # the superloop returned
        self._queue: list[list] = []
        self._seq = 0
        self._contexts: list[_Context] = []
        self._top: _Context | None = None

    # -- events ---------------------------------------------------------------
    def at(self, t: int, fn, arg=None) -> list:
        """Schedule ``fn(arg)`` at virtual time ``t``; returns a handle for cancel()."""
        if t < self.now:
            t = self.now
        self._seq += 1
        entry = [t, self._seq, fn, arg]
        heappush(self._queue, entry)
        return entry

    @staticmethod
    def cancel(entry: list | None) -> None:
        if entry is not None:
            entry[2] = _noop

    # -- ports ----------------------------------------------------------------
    def add_port(self, name: str, handler) -> None:
        """Register ``handler(payload)`` for inputs arriving on port ``name``."""
        if name in self.ports:
            raise ValueError(f"{self.name}: port {name} defined twice")
        self.ports[name] = handler

    def deliver(self, t: int, port: str, payload) -> None:
        try:
            handler = self.ports[port]
        except KeyError:
            raise FirmwareFault(f"{self.name} has no input port {port!r}") from None
        self.at(t, handler, payload)

    def emit(self, port: str, payload) -> None:
        self.outbox.append((self.now, port, payload))

    def take_outputs(self) -> list:
        out, self.outbox = self.outbox, []
        return out

    # -- firmware -------------------------------------------------------------
    def start(self, superloop) -> None:
        """Start the firmware's superloop generator at the current time."""
        ctx = _Context(superloop)
        ctx.resume_at = self.now
        self._contexts = [ctx]
        self._top = ctx

    def next_time(self) -> int:
        """Earliest virtual time at which this board will do anything by itself."""
        t = self._queue[0][0] if self._queue else NEVER
        top = self._top
        if top is not None and top.resume_at is not None and top.resume_at < t:
            return top.resume_at
        return t

    def run_until(self, t_end: int) -> None:
        """Run every event and firmware step strictly before ``t_end``."""
        queue = self._queue
        while True:
            t_next = queue[0][0] if queue else NEVER
            top = self._top
            resume = top.resume_at if top is not None else None
            if resume is not None and resume <= t_next:
                if resume >= t_end:
                    break
                self.now = resume
                self._step(top)
                # firmware may itself have made an IRQ takeable (VICIntEnable, sei())
                if self.irq_pending and not self.irq_masked:
                    self._service_irqs()
            elif t_next < t_end:
                entry = heappop(queue)
                self.now = entry[0]
                entry[2](entry[3])
                if self.irq_pending and not self.irq_masked:
                    self._service_irqs()
                top = self._top
                if top is not None and top.until is not None and top.until():
                    top.until = None
                    top.resume_at = self.now
            else:
                break
        self.now = t_end

    def _step(self, ctx: _Context) -> None:
        ctx.resume_at = None
        try:
            wait = ctx.gen.send(None)
        except StopIteration:
            self._finish(ctx)
            return
        self._wait(ctx, wait)

    def _wait(self, ctx: _Context, wait) -> None:
        if wait.__class__ is int:
            if wait < 0:
                raise FirmwareFault(f"{self.name}: negative delay {wait} ns")
            ctx.resume_at = self.now + wait
        elif callable(wait):
            if wait():
                ctx.resume_at = self.now
            else:
                ctx.until = wait
        else:
            raise FirmwareFault(
                f"{self.name}: firmware yielded {wait!r}; yield a delay in ns or a predicate"
            )

    def _finish(self, ctx: _Context) -> None:
        self._contexts.pop()
        if not self._contexts:
            self._top = None
            self.halted = True
            return
        self._top = self._contexts[-1]
        if len(self._contexts) == 1:
            self.irq_masked = False
        top = self._top
        if top.resume_at is not None and top.resume_at < self.now:
            top.resume_at = self.now  # the handler's time was the frozen loop's too
        elif top.until is not None and top.until():
            top.until = None
            top.resume_at = self.now
        if self.irq_pending and not self.irq_masked:
            self._service_irqs()

    def _service_irqs(self) -> None:
        """Enter handlers while an IRQ is pending and the core takes it."""
        while self.irq_pending and not self.irq_masked:
            handler = self.vic.dispatch()
            if handler is None:
                return
            self.irq_masked = True
            result = handler()
            if result.__class__ is GeneratorType:
                ctx = _Context(result)
                self._contexts.append(ctx)
                self._top = ctx
                self._step(ctx)
                return
            self.irq_masked = False

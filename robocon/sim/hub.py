"""The lockstep hub: quantum by quantum, world, devices, boards and links.

For the quantum [T, T+Q) the hub

1. runs the hub-side devices (the motor control boxes) on their deliveries; their
   set-points reach the world with their own times;
2. steps the world to T+Q and turns its sensor samples into deliveries and
   SENSOR records;
3. grants the boards the quantum: every board that has a delivery in it or an
   event of its own before T+Q (a board with neither would do nothing);
4. merges all records of the quantum in time order and feeds them to the links,
   whose deliveries land one quantum after their physical time (the ``quantum``
   rule of ``wiring.lockstep.delivery``, the default), or at their physical time
   and at the earliest T+Q (``physical``); only the links fed in the quantum or still
   busy are flushed (``Link.busy``); the records go to the capture (in ``run``, during
   the next quantum's grants, when the hub would only wait).

A cross-board effect is thus never early: under ``quantum`` exactly one quantum
late; under ``physical`` a hop at least a quantum long that its link resolves at
once (a UART character at a small quantum) keeps its physical time whatever the
quantum, a shorter one lands when its quantum ends, 0 to 1 quantum late, and
deliveries landing together keep their physical order. Inside a board, timing is exact
(docs/ARCHITECTURE.md, "When a delivery lands").

Between quanta the hub looks for a board process that died while it had nothing
to do (``DeathWatch``), and honours a stop request (``request_stop``, from a
signal handler): the match then ends on a quantum boundary, every record up to
it written, with ``Stopped``.
"""

import signal
import threading
from contextlib import contextmanager

from heapq import heappop, heappush
from itertools import chain
from operator import itemgetter

from robocon.sim.host import sensor_record
from robocon.sim.nodes import DeathWatch
from robocon.sim.settings import DEFAULT_DELIVERY, DELIVERY_RULES
from robocon.units import fmt_time

_by_time = itemgetter(0)


class Stopped(KeyboardInterrupt):
    """The match was stopped by a signal (SIGINT, SIGTERM) at virtual time ``t_ns``.

    A KeyboardInterrupt, so that code catching Exception lets it through as it does
    a Ctrl-C.
    """

    def __init__(self, signum: int, t_ns: int, clean: bool = True):
        self.signum, self.t_ns, self.clean = signum, t_ns, clean  # clean: on a quantum boundary
        self.signal_name = signal.Signals(signum).name
        super().__init__(f"stopped by {self.signal_name} at {fmt_time(t_ns)}")

    def __reduce__(self):  # rebuilt from its own arguments where it crosses a process pool
        return type(self), (self.signum, self.t_ns, self.clean)


class Hub:
    def __init__(self, boards, devices, links, world, capture, quantum_ns: int, delivery: str = DEFAULT_DELIVERY,
                 placement=None):
        if delivery not in DELIVERY_RULES:
            raise ValueError(f"delivery rule {delivery!r} is not one of {', '.join(DELIVERY_RULES)}")
        self.boards = list(boards)  # LocalNode / RemoteNode, in wiring order
        # the order of the grants (sim/placement.py may put first the boards that have a core of
        # their own); answers are always taken in wiring order, which decides ties in the merge
        self._grant_order = self.boards
        self.placement = placement  # a Placement (multi-process), or None
        self.devices = list(devices)  # nodes run in the hub before the world: run(t_end, deliveries)
        self.links = {link.name: link for link in links}
        # the links to flush at the end of this quantum: those fed in it and those still busy
        # (Link.busy); every link at first (a stuck wire has its deliveries ready at time 0)
        self._live = set(self.links)
        self.world = world
        self.capture = capture
        self.quantum = quantum_ns
        # what the hub adds to a delivery's physical time before clamping it to the next boundary
        self.latency = quantum_ns if delivery == "quantum" else 0
        self.now = 0
        self.records_written = 0
        self._next = {node.name: 0 for node in self.boards + self.devices}
        self._pending: list = []  # heap of (t landed, physical t or 0, seq, node, port, payload)
        self._seq = 0
        self._unwritten: list = []  # the last quantum's records, while run() defers writing them
        remote = [node for node in self.boards if node.remote]
        for node in remote:
            node.clock = self._reached  # a board's death is reported at the time the match reached
        self._watch = DeathWatch(remote) if remote else None
        self.stop_signal = None  # set by request_stop; run() stops before the next quantum
        self.finished = False  # set by finish; run() returns before the next quantum

    def _reached(self) -> int:
        return self.now

    def finish(self) -> None:
        """End ``run`` before its next quantum, as if it had reached its time: the run is over
        (its outcome decided), not stopped."""
        self.finished = True

    def request_stop(self, signum: int) -> None:
        """Ask ``run`` to stop before its next quantum (safe to call from a signal handler)."""
        self.stop_signal = signum

    @contextmanager
    def stopping_on_signals(self):
        """While inside, SIGINT and SIGTERM stop ``run`` on the next quantum boundary
        (``Stopped``); a second signal stops it at once (a board that never yields)."""
        if threading.current_thread() is not threading.main_thread():
            yield  # only the main thread may handle signals
            return

        def handler(signum, _frame):
            if self.stop_signal is None:
                self.request_stop(signum)
            else:
                raise Stopped(signum, self.now, clean=False)

        previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield
        finally:
            for sig, old in previous.items():
                signal.signal(sig, old)

    def run(self, t_stop: int, progress=None) -> None:
        """Advance the whole robot to virtual time ``t_stop`` (a multiple of the quantum).

        Each quantum's records are written to the capture during the next quantum,
        while the boards' processes run, where the hub would otherwise only wait.
        """
        q = self.quantum
        watch = self._watch
        placement = self.placement
        try:
            while self.now < t_stop and not self.finished:
                if self.stop_signal is not None:
                    raise Stopped(self.stop_signal, self.now)
                self.step(self.now + q, defer=True)
                if watch is not None:
                    watch.check()
                if placement is not None and self.now >= placement.due_ns:
                    self._grant_order = placement.apply(self.boards)
                if progress is not None:
                    progress(self.now)
        finally:
            self._write_unwritten()

    def step(self, t1: int, defer: bool = False) -> None:
        due = self._take_due(t1)
        outputs = []
        for dev in self.devices:
            d = due.get(dev.name)
            if d or self._next[dev.name] < t1:
                recs, self._next[dev.name] = dev.run(t1, d or ())
                if recs:
                    outputs.append(recs)
        world = self.world
        world.step_to(t1)
        sensors = []
        for t, board, port, values in world.take_samples():
            due.setdefault(board, []).append((t, port, values))
            sensors.append(sensor_record(t, board, port, values))
        granted = []
        nxt = self._next
        for node in self._grant_order:
            name = node.name
            d = due.get(name)
            if d or nxt[name] < t1:
                node.grant(t1, d or [])
                granted.append(node)
        if self._unwritten:
            self._write_unwritten()
        if self._grant_order is not self.boards and len(granted) > 1:
            granted = [node for node in self.boards if node in granted]
        for node in granted:
            recs, nxt[node.name] = node.collect()
            if recs:
                outputs.append(recs)
        records = self._route(outputs, sensors, t1)
        self.now = t1
        if records:
            self._unwritten = records
            if not defer:
                self._write_unwritten()

    def _take_due(self, t1: int) -> dict:
        due: dict = {}
        pending = self._pending
        while pending and pending[0][0] < t1:
            t, _tie, _seq, node, port, payload = heappop(pending)
            due.setdefault(node, []).append((t, port, payload))
        return due

    def _write_unwritten(self) -> None:
        records, self._unwritten = self._unwritten, []
        if records:
            self.capture.write_many(records)
            self.records_written += len(records)

    def _route(self, outputs, sensors, t1: int) -> list:
        """Feed the quantum's records to the links; returns them with the links' notes, in time order."""
        if len(outputs) == 1 and not sensors:
            records = outputs[0]
        else:
            # each output is in time order: a stable sort of the runs is their merge
            # (ties keep the boards' order), done in C
            records = sorted(chain(*outputs, sensors), key=_by_time)
        links = self.links
        live = self._live
        for rec in records:
            link = rec.link
            if link != "world":
                links[link].feed(rec)
                live.add(link)
        notes = []
        latency = self.latency
        tie = not latency
        pending = self._pending
        for name, link in links.items():  # in wiring order, which orders deliveries and notes that tie
            if name not in live:
                continue  # neither fed nor busy: its flush would return nothing
            deliveries, annotations = link.flush(t1)
            if not link.busy():
                live.discard(name)
            for t, node, port, payload in deliveries:
                landed = t + latency
                if landed < t1:
                    landed = t1
                self._seq += 1
                # deliveries that land together (clamped to one boundary) keep their physical order
                # under ``physical``; under ``quantum`` the link order, as every capture before it
                heappush(pending, (landed, tie and t, self._seq, node, port, payload))
            if annotations:
                notes.extend(annotations)
        if notes:
            records = sorted([*records, *notes], key=_by_time)
        return records

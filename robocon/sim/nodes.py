"""Where a board runs: in the hub's process or in a process of its own.

Both kinds of node offer the hub the same two calls, so the hub has one code
path for both modes: ``grant(t_end, deliveries)`` starts the board on a quantum
and ``collect()`` returns its records and the time of its next own event. A
local node does the work in ``grant``; a remote node sends the grant down a pipe
in ``grant`` and waits for the answer in ``collect``, so that all remote boards
of a quantum run at once. ``take_trace()`` returns the board host's trace
samples taken since the last call (a remote answer carries them as its fourth
element), or None.

A board that raises, dies or stops answering becomes a ``BoardFault`` that names
the board, the virtual time and the cause. Stopping to answer is judged by a
wall-clock watchdog: the one use of wall time in the simulator, which only ever
aborts a match and never changes what it computes.
"""

import marshal
import multiprocessing
import os
import select
import signal
import struct
import traceback

from robocon.bus.records import Record
from robocon.units import fmt_time

DEFAULT_WATCHDOG_S = 10.0

_OK, _ERROR, _REPORT, _READY = 0, 1, 2, 3
_REPORT_REQUEST = -1


#: What kind of failure a BoardFault is: the firmware raised (replay reproduces it), the
#: board's process died (killed from outside, or crashed), or it stopped answering.
FIRMWARE, DIED, HUNG = "firmware", "died", "hung"


class BoardFault(Exception):
    """A board's firmware raised, its process died, or it stopped answering.

    ``t_ns`` is the board's own time for a firmware error, else the virtual time
    the match had reached when the hub noticed; ``log`` is the firmware's traceback
    (empty for a death or a hang); ``kind`` one of FIRMWARE, DIED, HUNG.
    """

    def __init__(self, board: str, t_ns: int, cause: str, log: str = "", kind: str = FIRMWARE):
        super().__init__(f"board {board} failed at {fmt_time(t_ns)}: {cause}")
        self.board, self.t_ns, self.cause, self.log, self.kind = board, t_ns, cause, log, kind

    def describe(self) -> str:
        """What fault.log holds: board, virtual time, cause, then the traceback if any."""
        text = f"board: {self.board}\nvirtual time: {fmt_time(self.t_ns)} ({self.t_ns} ns)\ncause: {self.cause}\n"
        return text + (f"\n{self.log}" if self.log else "")


class _Hung(BaseException):
    """Raised inside a local board by the watchdog's signal handler."""


def firmware_error(board: str, t_ns: int, exc: BaseException) -> BoardFault:
    tb = "".join(traceback.format_exception(exc))
    return BoardFault(board, t_ns, f"firmware raised {type(exc).__name__}: {exc}", tb)


class LocalNode:
    """A board hosted in the hub's own process."""

    remote = False

    def __init__(self, name: str, host, watchdog=None):
        self.name = name
        self.host = host
        self._watchdog = watchdog
        self._result = None

    def grant(self, t_end: int, deliveries) -> None:
        dog = self._watchdog
        try:
            if dog is not None:
                dog.arm()
            self._result = self.host.run(t_end, deliveries)
        except BoardFault:  # the host's own account of a failure (an attached node's port: sim/attach.py)
            raise
        except _Hung:
            raise BoardFault(self.name, self.host.mcu.now, dog.cause(), kind=HUNG) from None
        except Exception as exc:
            raise firmware_error(self.name, self.host.mcu.now, exc) from None
        finally:
            if dog is not None:
                dog.disarm()

    def collect(self):
        return self._result

    def take_trace(self):
        return self.host.take_trace()

    def run(self, t_end: int, deliveries):
        """Grant and collect at once: how the hub runs its own devices."""
        self.grant(t_end, deliveries)
        return self._result

    def report(self) -> dict:
        return self.host.report()

    def close(self) -> None:
        pass


class Watchdog:
    """Aborts a local board that keeps the hub's thread longer than ``limit_s`` of wall time.

    A periodic interval timer (SIGALRM) ticks a counter; arming a grant costs two
    attribute writes, so the watchdog is nearly free on the hot path.
    """

    TICK_S = 0.25

    def __init__(self, limit_s: float = DEFAULT_WATCHDOG_S):
        self.limit_ticks = max(1, round(limit_s / self.TICK_S))
        self.limit_s = limit_s
        self._ticks = 0
        self._armed_at = None
        self._previous = None

    def start(self) -> None:
        self._previous = signal.signal(signal.SIGALRM, self._tick)
        signal.setitimer(signal.ITIMER_REAL, self.TICK_S, self.TICK_S)

    def stop(self) -> None:
        signal.setitimer(signal.ITIMER_REAL, 0, 0)
        if self._previous is not None:
            signal.signal(signal.SIGALRM, self._previous)
            self._previous = None

    def arm(self) -> None:
        self._armed_at = self._ticks

    def disarm(self) -> None:
        self._armed_at = None

    def cause(self) -> str:
        return f"no progress for {self.limit_s:g} s of wall time (firmware never yields?)"

    def _tick(self, _signum, _frame) -> None:
        self._ticks += 1
        if self._armed_at is not None and self._ticks - self._armed_at >= self.limit_ticks:
            self._armed_at = None
            raise _Hung()


_LENGTH = struct.Struct("<I")
_READ_CHUNK = 1 << 16


class Channel:
    """One end of a board's pair of pipes: length-prefixed marshal messages on raw fds.

    The protocol strictly alternates (a grant, then its answer), so a read never
    meets the start of a next message. ``multiprocessing.Connection`` would build a
    selector for every timed wait; at a thousand quanta a second and five boards
    that was a large part of the hub's time, so the hub keeps one poll object.
    """

    __slots__ = ("rfd", "wfd", "_poll")

    def __init__(self, rfd: int, wfd: int):
        self.rfd, self.wfd = rfd, wfd
        self._poll = select.poll()
        self._poll.register(rfd, select.POLLIN)

    def send(self, message) -> None:
        data = marshal.dumps(message)
        view = memoryview(_LENGTH.pack(len(data)) + data)
        while view:
            view = view[os.write(self.wfd, view):]

    def ready(self, timeout_s: float) -> bool:
        return bool(self._poll.poll(timeout_s * 1000.0))

    def recv(self):
        buf = os.read(self.rfd, _READ_CHUNK)
        if len(buf) < _LENGTH.size:
            buf += self._read_exactly(_LENGTH.size - len(buf))
        (n,) = _LENGTH.unpack_from(buf)
        missing = _LENGTH.size + n - len(buf)
        if missing > 0:
            buf += self._read_exactly(missing)
        elif missing < 0:
            raise EOFError("bytes after the message: the grant/answer alternation is broken")
        return marshal.loads(memoryview(buf)[_LENGTH.size:])

    def _read_exactly(self, n: int) -> bytes:
        parts = []
        while n > 0:
            part = os.read(self.rfd, n)
            if not part:
                raise EOFError("peer closed its pipe")
            parts.append(part)
            n -= len(part)
        return b"".join(parts)

    def close(self) -> None:
        """Close both ends once (a second call must not close an fd number reused since)."""
        for fd in (self.rfd, self.wfd):
            if fd >= 0:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self.rfd = self.wfd = -1


class RemoteNode:
    """A board in its own OS process, spoken to over a pair of pipes.

    ``clock()`` gives the virtual time the match has reached (the hub sets it to its
    own); a death or a hang is reported at that time.
    """

    remote = True

    def __init__(self, name: str, process, channel: Channel, watchdog_s: float):
        self.name = name
        self.process = process
        self.channel = channel
        self.watchdog_s = watchdog_s
        self.t_granted = 0
        self.clock = lambda: self.t_granted
        self._trace = None  # trace samples that came with answers since the last take_trace()
        self._owed = False  # a grant was sent and its answer not read yet

    def grant(self, t_end: int, deliveries) -> None:
        self.t_granted = t_end
        self._owed = True
        self._send((t_end, deliveries))

    def _send(self, message) -> None:
        try:
            self.channel.send(message)
        except OSError:
            raise self.death() from None

    def collect(self):
        self._owed = False  # read or not, this answer is gone: a fault here is the board's last word
        answer = self._receive()
        status, a, b = answer[:3]
        if status == _OK:
            if answer[3] is not None:
                self._trace = answer[3] if self._trace is None else self._trace + answer[3]
            return [Record._make(r) for r in a], b
        raise BoardFault(self.name, b[0], a, b[1])

    def take_trace(self):
        out, self._trace = self._trace, None
        return out

    def wait_ready(self) -> None:
        status, a, b = self._receive()
        if status != _READY:
            raise BoardFault(self.name, 0, a, b[1])

    def report(self) -> dict:
        """The board's report(); an answer the board still owes (the hub stopped in the middle
        of a quantum, at another board's failure) is read first and dropped, so that the
        report request meets a board that waits for it."""
        if self._owed:
            self.collect()
        self._send((_REPORT_REQUEST, []))
        status, a, b = self._receive()
        if status != _REPORT:
            raise BoardFault(self.name, b[0], a, b[1])
        return a

    def _receive(self):
        channel = self.channel
        try:
            if not channel.ready(self.watchdog_s):
                self.kill()
                raise BoardFault(
                    self.name,
                    self.clock(),
                    f"no answer for {self.watchdog_s:g} s of wall time (firmware never yields?)",
                    kind=HUNG,
                )
            return channel.recv()
        except (EOFError, OSError):
            raise self.death() from None

    def death(self) -> BoardFault:
        """The fault of this board's dead process: its exit status or signal."""
        self.process.join(1.0)
        code = self.process.exitcode
        if code is not None and code < 0:
            how = f"its process was killed by signal {-code} ({signal.Signals(-code).name})"
        elif code is not None:
            how = f"its process exited with status {code}"
        else:
            how = "its process stopped answering"
        return BoardFault(self.name, self.clock(), how, kind=DIED)

    def kill(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.process.join(2.0)

    def close(self) -> None:
        self.channel.close()
        self.process.join(1.0)
        if self.process.is_alive():
            self.kill()


class DeathWatch:
    """Notices a board process that died while the hub was not waiting for its answer.

    A board the hub skips (nothing to do this quantum) is never read from, so its
    death would show only at its next grant, or at the end. Between quanta no board
    owes the hub an answer, so any event on a board's pipe (EOF, hang-up) is its
    death; one ``poll`` with time-out 0 over all the pipes costs about a microsecond.
    """

    __slots__ = ("_poll", "_by_fd")

    def __init__(self, nodes):
        self._poll = select.poll()
        self._by_fd = {}
        for node in nodes:
            self._by_fd[node.channel.rfd] = node
            self._poll.register(node.channel.rfd, select.POLLIN)

    def check(self) -> None:
        """Raise the BoardFault of a board whose process has died."""
        events = self._poll.poll(0)
        if events:
            raise self._by_fd[events[0][0]].death()


def _board_process(name: str, channel: Channel, inherited_fds, make_host) -> None:
    """Main function of a board's process: build the host, then serve grants."""
    for fd in inherited_fds:
        os.close(fd)  # so that each board sees the hub's death as EOF on its own pipe
    # the hub decides when a match stops: a Ctrl-C or a SIGTERM to the process group is its alone
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    _name_process(f"robocon-{name}")  # `ps -o pid,comm` shows which process is which board
    host = None
    try:
        host = make_host()
        channel.send((_READY, None, None))
        while True:
            t_end, deliveries = channel.recv()
            if t_end == _REPORT_REQUEST:
                channel.send((_REPORT, host.report(), None))
                continue
            records, next_t = host.run(t_end, deliveries)
            channel.send((_OK, [tuple(r) for r in records], next_t, host.take_trace()))
    except (EOFError, BrokenPipeError, KeyboardInterrupt):
        return
    except Exception as exc:
        now = host.mcu.now if host is not None else 0
        cause = f"firmware raised {type(exc).__name__}: {exc}"
        log = "".join(traceback.format_exception(exc))
        try:
            channel.send((_ERROR, cause, (now, log)))
        except OSError:
            pass
    finally:
        os._exit(0)


def _name_process(name: str) -> None:
    """Show the board's name in ps/top (Linux; elsewhere the process keeps its name)."""
    try:
        with open("/proc/self/comm", "w") as f:
            f.write(name[:15])
    except OSError:
        pass


def start_remote(name: str, make_host, watchdog_s: float, others: list, close_fds=()) -> RemoteNode:
    """Fork a process for board ``name``; ``make_host()`` builds its BoardHost there. ``close_fds``:
    more of the hub's descriptors the child must not hold (an attached node's port: sim/attach.py)."""
    ctx = multiprocessing.get_context("fork")
    down_r, down_w = os.pipe()  # hub -> board
    up_r, up_w = os.pipe()  # board -> hub
    # the child closes the hub's ends of its own pipes and every other board's
    inherited = [down_w, up_r, *close_fds] + [fd for n in others for fd in (n.channel.rfd, n.channel.wfd)]
    process = ctx.Process(
        target=_board_process,
        args=(name, Channel(down_r, up_w), inherited, make_host),
        name=f"robocon-{name}",
        daemon=True,
    )
    try:
        process.start()
    except BaseException:
        os.close(up_r)
        os.close(down_w)
        raise
    finally:
        os.close(down_r)  # the child's ends, now the child's alone
        os.close(up_w)
    return RemoteNode(name, process, Channel(up_r, down_w), watchdog_s)

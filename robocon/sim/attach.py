"""A node of the robot on a real serial port, and the real-time pacing a match with one needs.

``robocon match --attach vision=PORT`` takes the vision laptop out of the simulation and
puts whatever is on the other side of a serial port in its place: a program on a new
pseudo-terminal (``pty``: its path is said, and the match waits until a program opens
it), a device (``/dev/ttyUSB0``) or a pyserial URL (``socket://``, ``rfc2217://``,
``loop://``); bus/serial_port.py opens them. Only a board whose every link is a UART can
be attached (``attachable``): an RS-485 node shares a bus whose driver enable a port
cannot carry, and an SPI node is clocked by its master bit by bit.

``AttachedNode`` is that node's host in the hub's process (a LocalNode wraps it, in both
modes). Each quantum [t0, t1) it

- writes to the port what its link delivered to it (the other board's characters);
- reads what has arrived and makes each byte a character record of the node: the first
  at t0, the quantum it was seen in (virtual time runs at the wall clock's rate, so that
  is when it arrived, to a quantum and the pacing's lag), each next one a frame time
  after the one before (``serial_line.frame_time_ns`` at the link's baud), so a burst
  goes out back to back as the laptop's UART would send it. A character whose turn falls
  at or after t1 waits for the next quantum: a quantum's records lie in it.

It announces its line format first, at 0, as the laptop's chip does when its program opens
COM1: the vision protocol's 115200 8N1 (protocols/vision.py), which a device or URL is
set to (a pty has no line rate). The records enter the capture as the node's own, so the
match replays with the node played back from its capture (sim/replay.py): what came from
outside is an input, as the peers are in a board replay. The node gets no camera frames:
the program on the port has its own eyes (``robocon vision`` renders the robot's view).

**Wall time.** The program on the port lives in real time, so a match with an attached
node is paced (``Pacer``): after each quantum the hub waits until the wall clock has
reached the quantum's end, so virtual time is never ahead of wall time. When the
simulation cannot keep up, virtual time falls behind: the pacer says so once, with the
figures, and the summary keeps the worst lag. With bus/serial_port.py this is the one
place the wall clock (``time.monotonic``, which never jumps) decides anything in a match,
and only with an attached port (the hub's watchdog and the summary's ``wall_s`` read it
too, and decide nothing the match computes); the capture records what happened, so its
replay is deterministic.

A port that fails (a socket closed, an adapter pulled out) stops the match as a dying
board does, once the bytes it gave before have gone out on the line: they are the
program's last words, and the capture keeps them.
"""

import time
from collections import deque

from robocon.bus.records import CFG, UART, Record
from robocon.bus.serial_line import LCR_8N1, frame_time_ns
from robocon.bus.serial_port import PortError, open_port
from robocon.protocols import vision
from robocon.sim.nodes import DIED, BoardFault
from robocon.sim.wiring import link_nodes
from robocon.units import S, fmt_time


class AttachError(ValueError):
    """An --attach that cannot be done (one line for the user)."""


def parse_attach(texts) -> dict[str, str]:
    """``["vision=pty", ...]`` -> {node: port}; a node given twice or a malformed entry is an AttachError."""
    out = {}
    for text in texts:
        node, sep, port = text.partition("=")
        node, port = node.strip(), port.strip()
        if not sep or not node or not port:
            raise AttachError(f"--attach {text!r}: give NODE=PORT, e.g. vision=pty")
        if node in out:
            raise AttachError(f"--attach {node}: given twice")
        out[node] = port
    return out


def attachable(wiring: dict, node: str) -> str:
    """The name of the one UART link ``node`` is on, if it can be attached; else an AttachError
    saying why (not a board of the wiring, on a link that is not a UART, on more than one)."""
    boards = wiring["boards"]
    uart_nodes = sorted(name for name in boards if _links_of(wiring, name)
                        and all(link["kind"] == "uart" for link in _links_of(wiring, name)))
    can = f"boards that can be: {', '.join(uart_nodes) or 'none'}"
    if node not in boards:
        what = "a device of the world" if node in wiring.get("devices", {}) else "not a board of the wiring"
        raise AttachError(f"--attach {node}: {what}; only a board on a UART link can be attached ({can})")
    links = _links_of(wiring, node)
    other = [link for link in links if link["kind"] != "uart"]
    if other:
        kinds = ", ".join(sorted({link["kind"] for link in other}))
        too = " too" if len(other) < len(links) else ""
        raise AttachError(f"--attach {node}: it is on {kinds} links{too}; only a board on UART links alone can be "
                          f"attached (RS-485 and SPI nodes are out of scope: a port carries no driver enable or "
                          f"clock; {can})")
    if len(links) != 1:
        raise AttachError(f"--attach {node}: it is on {len(links)} links; a port stands for one ({can})")
    return links[0]["name"]


def _links_of(wiring: dict, node: str) -> list:
    return [link for link in wiring["links"] if node in link_nodes(link)]


class AttachedNode:
    """The host of a node on a port: ``run(t1, deliveries) -> (records, next)`` as a board's."""

    #: bytes taken from the port in one quantum at most (a flood waits for the next quantum)
    READ_MAX = 1 << 16

    #: a backlog of this much line time means the program sends faster than the line's baud
    BACKLOG_WARN_NS = S

    def __init__(self, name: str, link: str, port_end: str, port, quantum_ns: int,
                 baud: int = vision.BAUD, lcr: int = LCR_8N1, say=None):
        self.name, self.link, self.port_end = name, link, port_end
        self.port = port
        self.quantum = quantum_ns
        self.baud, self.lcr = baud, lcr
        self.frame = frame_time_ns(baud, lcr)
        self.say = say
        self._waiting: deque = deque()  # bytes read from the port, not yet on the line
        self._line_free = 0  # when the node's transmitter is free for its next character (ns)
        self._announced = False
        self._failed = None  # why the port failed: the match stops once what it gave is on the line
        self._warned = False
        self.bytes_in = self.bytes_out = 0

    def fds(self) -> list[int]:
        """The port's file descriptors, which a board process forked after it must not hold."""
        try:
            fd = self.port.fileno()
        except (OSError, ValueError):  # loop:// has none (io.UnsupportedOperation)
            return []
        return [fd] if isinstance(fd, int) and fd >= 0 else []

    def run(self, t1: int, deliveries) -> tuple[list, int]:
        t0 = t1 - self.quantum
        waiting = self._waiting
        if self._failed is not None and not waiting:  # what the port gave before it failed is on the line
            raise BoardFault(self.name, t0, self._failed, kind=DIED)
        out = []
        if not self._announced:
            out.append(Record(0, UART, self.link, self.name, CFG, (0, self.baud, self.lcr)))
            self._announced = True
        data = b""
        if self._failed is None:
            try:
                sent = bytes(payload[1] & 0xFF for _t, _port, payload in deliveries if payload[0] == "rx")
                if sent:
                    self.port.write(sent)
                    self.bytes_out += len(sent)
                while len(data) < self.READ_MAX:  # some handlers (socket://) hand out a byte a read
                    chunk = self.port.read(0)
                    if not chunk:
                        break
                    data += chunk
            except PortError as exc:
                self._failed = f"attached port {port_error_detail(exc)}"
        if data:
            waiting.extend(data)
            self.bytes_in += len(data)
        if waiting:
            t, frame, link, name, fmt = max(t0, self._line_free), self.frame, self.link, self.name, (self.baud, self.lcr)
            while waiting and t < t1:
                out.append(Record(t, UART, link, name, 0, (waiting.popleft(), *fmt)))
                t += frame
            self._line_free = t
            if len(waiting) * frame > self.BACKLOG_WARN_NS and not self._warned:
                self._warned = True
                if self.say is not None:
                    self.say(f"warning: the program on {self.port_end} sends faster than the line's {self.baud} baud: "
                             f"{len(waiting)} bytes wait, {len(waiting) * frame / S:.1f} s of line time; they go "
                             "out as the line allows, stamped later than they came")
        return out, t1  # looked at every quantum: bytes may arrive at any time

    def take_trace(self):
        return None

    def report(self) -> dict:
        return {"attached": self.port_end, "bytes_in": self.bytes_in, "bytes_out": self.bytes_out,
                "waiting": len(self._waiting)}

    def close(self) -> None:
        """Close the port (more than once is fine: the match closes it whatever happened)."""
        if self.port is not None:
            self.port.close()
            self.port = None


def port_error_detail(exc: PortError) -> str:
    """A PortError's message without its ``--port `` prefix (bus/serial_port.py words them
    ``--port NAME: why``): ``NAME: why``."""
    return str(exc).removeprefix("--port ")


def open_attached(name: str, wiring: dict, port_name: str, quantum_ns: int, say=None) -> AttachedNode:
    """Open ``port_name`` for node ``name``; AttachError if the node cannot be attached
    (``attachable``) or the port cannot be opened. The match says where it is and, for a pty,
    waits for its program when it starts (``announce``, ``port.wait_for_peer``)."""
    link = attachable(wiring, name)
    try:
        port = open_port(port_name, vision.BAUD, LCR_8N1)
    except PortError as exc:
        why = port_error_detail(exc).removeprefix(f"{port_name}: ")
        raise AttachError(f"--attach {name}={port_name}: {why}") from None
    return AttachedNode(name, link, getattr(port, "slave_path", port_name), port, quantum_ns, say=say)


def announce(node: AttachedNode, duration_s: float, say) -> None:
    """The line a user needs first: where the node is, what it gets, and that the match is paced."""
    if say is not None:
        say(f"{node.name} is attached to {node.port_end}: the program there speaks for it on link {node.link} at "
            f"{node.baud} baud 8N1 and gets no camera frames (`robocon vision` renders the robot's view); the "
            f"match runs paced to the wall clock, its {duration_s:g} virtual s in at least as many real ones")


class Pacer:
    """The hub's per-quantum callback that holds virtual time behind the wall clock (module
    docstring): ``begin()`` when the first quantum starts, then ``pacer(t_ns)`` after each."""

    #: how far behind the wall clock the simulation may fall before the pacer says so
    WARN_S = 0.1

    def __init__(self, say=None, clock=time.monotonic, sleep=time.sleep):
        self.say, self.clock, self.sleep = say, clock, sleep
        self.start = None
        self.worst_lag_s = 0.0
        self.warned = False

    def begin(self) -> None:
        self.start = self.clock()

    def __call__(self, t_ns: int) -> None:
        due = self.start + t_ns / S
        now = self.clock()
        if due > now:
            self.sleep(due - now)
            return
        lag = now - due
        if lag > self.worst_lag_s:
            self.worst_lag_s = lag
            if lag > self.WARN_S and not self.warned:
                self.warned = True
                if self.say is not None:
                    rate = t_ns / S / (now - self.start)
                    self.say(f"warning: the simulation cannot keep up with the wall clock: {lag:.3f} s behind at "
                             f"{fmt_time(t_ns)} virtual ({rate:.2f}x real time); bytes from the port are stamped "
                             "up to that late")

    def report(self) -> dict:
        return {"worst_lag_s": round(self.worst_lag_s, 4), "fell_behind": self.warned}

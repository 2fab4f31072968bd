"""Real serial ports: a recorded node's bytes out on a port, and a port's bytes into a capture.

``robocon capture play`` sends what one node drove on one UART or RS-485 link of a
capture out on a port, each character at its recorded time; ``robocon capture record``
writes what arrives on a port into a capture that ``capture show``, ``capture export``
and the decoders read (docs/CAPTURE.md, "Serial ports: play and record").

A port is named as pyserial names it (``serial.serial_for_url``): a device path
(``/dev/ttyUSB0``), or a URL (``loop://``, ``socket://HOST:PORT``, ``rfc2217://HOST:PORT``);
or ``pty``: a new pseudo-terminal pair (``os.openpty``, set raw) whose slave's path is
printed for the user's program to open, robocon holding the master.

**Wall time.** Everything else in robocon runs on virtual time and never reads a wall
clock (docs/ARCHITECTURE.md, "Virtual time"). A port is the exception, and the one place
where wall time is right: the program at the other end lives in real time. ``play`` and
``record`` read ``time.monotonic`` (never the time of day, which may jump), ``play`` to
hold the recorded gaps, ``record`` to stamp arrivals; neither runs a simulation. The
pty's sleeps (``wait_for_peer`` until a program opens the slave, ``read`` when no one
has it open, ``drain`` while the program reads what was written) wait for that program
and decide nothing: a match with an attached port (sim/attach.py) reads it with a
time-out of 0 at each quantum, and what it read is the outside world's input, kept in
the capture for replay.

**Play timing.** The first character goes at once, then each at its recorded distance
from the first divided by ``speed``; the characters already due when the program wakes
(back-to-back characters of a frame, which a real UART paces itself at the baud rate)
go in one write. How well the gaps are kept is measured by ``scripts/serial_gaps.py``
(docs/PERFORMANCE.md), not asserted by a test.

**Record stamps.** A record's time is when its start bit began, as in every UART record
(bus/records.py). A read returns the bytes that have arrived, the last of them just now;
so the k-th last byte of a read at wall time t (since the recording began) is stamped
t - k frame times (``serial_line.frame_time_ns`` at the recorded baud and format), and
never earlier than the end of the byte before it: back-to-back bytes come out
back-to-back, and characters never overlap on the line the VCD export draws.
"""

import errno
import fcntl
import math
import os
import select
import struct
import termios
import time
import tty
from typing import NamedTuple

from robocon.bus.capture import CaptureReader, CaptureWriter, wiring_links
from robocon.bus.decode import line_activity
from robocon.bus.records import CFG, KIND_NAMES, RS485, UART, Record
from robocon.bus.serial_line import (LCR_8N1, frame_time_ns, lcr_name, lcr_of_name, parity_enabled, stop_bits,
                                      word_length)
from robocon.units import S

PTY = "pty"

#: --protocol -> (the record kind, what the header's wiring says the link is). decode.py parses
#: UART characters as the vision laptop's packets, RS-485 ones as the main board's bus messages,
#: and an RS-485 link with a device of protocol "motor_box" as the motor boxes' ASCII commands.
PROTOCOLS = {"vision": UART, "rs485": RS485, "motor_box": RS485}

#: The recorder's own end of a recorded link (the port's other end is --node).
RECORDER = "robocon"

class PortError(ValueError):
    """A port that cannot be opened or used, or an argument about it (one line)."""


class PortClosed(PortError):
    """The program or device at the other end closed the port (a hang-up): the end of a
    recording, not a mistake."""


class PlayError(ValueError):
    """What ``play`` refuses: a link that is not a byte link, a node that drove nothing on it."""


# -- line formats -------------------------------------------------------------------------

def parse_line_format(text: str) -> int:
    """``"8N1"`` -> its 16C550 LCR code (``serial_line.lcr_of_name``); PortError for a bad one."""
    try:
        return lcr_of_name(text)
    except ValueError as exc:
        raise PortError(str(exc)) from None


def pyserial_settings(lcr: int) -> dict:
    """pyserial's bytesize, parity and stopbits for a line format (LCR code)."""
    import serial

    parity = serial.PARITY_NONE
    if parity_enabled(lcr):
        parity = (serial.PARITY_ODD, serial.PARITY_EVEN, serial.PARITY_MARK, serial.PARITY_SPACE)[(lcr >> 4) & 3]
    return {"bytesize": word_length(lcr), "parity": parity,
            "stopbits": serial.STOPBITS_TWO if stop_bits(lcr) == 2 else serial.STOPBITS_ONE}


# -- ports --------------------------------------------------------------------------------

class SerialPort:
    """A pyserial port (``serial.Serial`` or what ``serial_for_url`` returns) as play and record use it."""

    def __init__(self, port, name: str | None = None):
        self.port = port
        self.name = name or getattr(port, "portstr", None) or str(getattr(port, "port", "port"))

    def configure(self, baud: int, lcr: int) -> None:
        try:
            self.port.baudrate = baud
            for key, value in pyserial_settings(lcr).items():
                setattr(self.port, key, value)
        except (ValueError, OSError) as exc:
            raise PortError(f"--port {self.name}: cannot set {baud} baud {lcr_name(lcr)}: {exc}") from None

    def write(self, data: bytes) -> None:
        import serial

        try:
            self.port.write(data)
        except (serial.SerialException, OSError) as exc:  # an adapter unplugged, a socket closed
            raise PortError(f"--port {self.name}: {exc}") from None

    #: what pyserial's POSIX port says when a read finds the line hung up (the pty's master
    #: closed, a USB adapter's driver gone): select said readable, read returned nothing
    HANGUP = "returned no data"

    def read(self, timeout: float) -> bytes:
        """What has arrived, waiting up to ``timeout`` s for the first byte; PortClosed when the
        other end has hung up."""
        import serial

        try:
            if self.port.timeout != timeout:  # pyserial reconfigures the port at every assignment
                self.port.timeout = timeout
            waiting = self.port.in_waiting
            return self.port.read(max(1, waiting))
        except (serial.SerialException, OSError) as exc:
            if self.HANGUP in str(exc):
                raise PortClosed(f"--port {self.name}: the other end closed the port") from None
            raise PortError(f"--port {self.name}: {exc}") from None

    def fileno(self) -> int:
        """The port's descriptor (a device's, a socket's); io.UnsupportedOperation (an OSError)
        for one without (``loop://``)."""
        return self.port.fileno()

    def wait_for_peer(self, say=None) -> None:
        """A device or URL needs no one to open it."""

    def drain(self) -> None:
        """Wait until what was written has left (tcdrain on a device)."""
        self.port.flush()

    def close(self) -> None:
        self.port.close()


class PtyPort:
    """The master end of a new pseudo-terminal pair, both ends raw; a program opens
    ``slave_path``. The slave is not held open here, so ``peer_open`` can tell (Linux: the
    master polls POLLHUP while no one has the slave open); what is written before a program
    opens it waits in the terminal's buffer."""

    def __init__(self):
        self.fd, slave = os.openpty()
        try:
            tty.setraw(slave)
            tty.setraw(self.fd)
            self.slave_path = os.ttyname(slave)
        finally:
            os.close(slave)
        self.name = self.slave_path
        self._poll = select.poll()
        self._poll.register(self.fd, select.POLLIN | select.POLLHUP)
        os.set_blocking(self.fd, False)  # a write never blocks: a program that stops reading is seen
        self._out = select.poll()
        self._out.register(self.fd, select.POLLOUT | select.POLLHUP)

    def configure(self, baud: int, lcr: int) -> None:
        """A pseudo-terminal has no line rate: the bytes pass at once, at any baud."""

    def fileno(self) -> int:
        return self.fd

    def peer_open(self) -> bool:
        return not any(ev & select.POLLHUP for _fd, ev in self._poll.poll(0))

    #: After a program opens the slave, how long to leave it before writing: a program opening a
    #: port configures it and empties its input buffer first (pyserial's ``open`` does both),
    #: which would throw away what was already written.
    SETTLE_S = 0.25

    def wait_for_peer(self, say=None) -> None:
        """Block until a program has opened the slave, then ``SETTLE_S`` (Ctrl-C stops)."""
        if self.peer_open():
            return
        if say is not None:
            say(f"waiting for a program to open {self.slave_path}")
        while not self.peer_open():
            time.sleep(0.01)
        time.sleep(self.SETTLE_S)

    #: how long a write waits for a program that has stopped reading before it gives up
    STALL_S = 5.0

    def write(self, data: bytes) -> None:
        view = memoryview(data)
        stalled = 0.0
        while view:
            try:
                n = os.write(self.fd, view)
            except BlockingIOError:
                n = 0
            except OSError as exc:
                raise PortError(f"--port pty: {self.slave_path}: {exc.strerror}") from None
            view = view[n:]
            if not view:
                return
            if not self.peer_open():
                raise PortError(f"--port pty: {self.slave_path}: the program closed the port")
            if n == 0:  # the terminal's buffer is full: wait for the program to read
                self._out.poll(100)
                stalled += 0.1
                if stalled >= self.STALL_S:
                    raise PortError(f"--port pty: {self.slave_path}: the program stopped reading "
                                    f"({len(view)} bytes not sent)")
            else:
                stalled = 0.0

    def read(self, timeout: float) -> bytes:
        events = self._poll.poll(max(0, timeout) * 1000)
        if any(ev & select.POLLIN for _fd, ev in events):
            try:
                return os.read(self.fd, 4096)
            except OSError as exc:
                if exc.errno != errno.EIO:  # EIO: the program closed the slave; another may open it
                    raise PortError(f"--port pty: {self.slave_path}: {exc.strerror}") from None
        if events and timeout > 0:  # no one has the slave open (POLLHUP at once): do not spin
            time.sleep(min(timeout, 0.01))
        return b""

    def unread(self) -> int:
        """Bytes written that no program has read yet (0 when none is open)."""
        try:
            fd = os.open(self.slave_path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        except OSError:
            return 0
        try:
            return struct.unpack("i", fcntl.ioctl(fd, termios.FIONREAD, b"\0\0\0\0"))[0]
        finally:
            os.close(fd)

    def drain(self, timeout: float = 5.0) -> None:
        """Before closing: let the program read what was written (closing the master hangs the
        slave up, and its unread bytes are lost), up to ``timeout`` s, while it has the slave open."""
        give_up = time.monotonic() + timeout
        time.sleep(0.02)  # a write reaches the slave's buffer a moment later
        while time.monotonic() < give_up and self.peer_open() and self.unread():
            time.sleep(0.01)

    def close(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1


def open_port(name: str, baud: int = 115200, lcr: int = LCR_8N1):
    """Open ``name`` (``pty``, a device path or a pyserial URL) at ``baud`` and line format ``lcr``."""
    if name == PTY:
        try:
            return PtyPort()
        except OSError as exc:
            raise PortError(f"--port pty: cannot create a pseudo-terminal: {exc.strerror}") from None
    import serial

    try:
        port = serial.serial_for_url(name, baudrate=baud, timeout=0, **pyserial_settings(lcr))
    except (serial.SerialException, OSError, ValueError) as exc:
        raise PortError(f"--port {name}: cannot open: {exc}") from None
    return SerialPort(port, name)


# -- play ---------------------------------------------------------------------------------

class Char(NamedTuple):
    """One recorded character: its start time in the capture (ns), value and line format."""

    t_ns: int
    value: int
    baud: int
    lcr: int


def node_chars(path, link: str, node: str) -> tuple[int, list[Char]]:
    """The record kind (UART or RS485) of ``link`` and the characters ``node`` drove on it
    (``decode.line_activity``: not cfg, load or note records), in capture order. Raises
    PlayError for a link the capture has not, a link that is not a byte link, a node that
    drove nothing on it; CaptureError / OSError for a file that cannot be read."""
    reader = CaptureReader(path)
    wired = {spec.get("name"): spec.get("kind") for spec in wiring_links(reader.header)}
    byte_links = [name for name, kind in wired.items() if kind in ("uart", "rs485")]
    if link not in reader.links and link not in wired:
        raise PlayError(f"--link: no link {link!r} in {path} (byte links: {', '.join(byte_links) or 'none'})")
    kind_of_link = wired.get(link)
    if kind_of_link is not None and kind_of_link not in ("uart", "rs485"):
        raise PlayError(f"--link {link} is a {kind_of_link} link, not a byte link (UART or RS-485); "
                        f"byte links: {', '.join(byte_links) or 'none'}")
    chars: list[Char] = []
    drivers: set[str] = set()
    others: set[int] = set()  # other kinds on the link: an RS-485 node's driver enable edges, or no byte link
    kind = None
    for rec in reader:
        if rec.link != link or not line_activity(rec):
            continue
        if rec.kind not in (UART, RS485):
            others.add(rec.kind)
            continue
        drivers.add(rec.src)
        if rec.src == node:
            value, baud, lcr = rec.payload
            if not all(isinstance(v, int) for v in (value, baud, lcr)) or baud <= 0:
                continue  # a damaged payload is no character one could send
            kind = rec.kind
            chars.append(Char(rec.t_ns, value, baud, lcr))
    if kind_of_link is None and others and not drivers:  # no wiring to go by: the records say
        names = ", ".join(KIND_NAMES[k] if 0 <= k < len(KIND_NAMES) else f"kind {k}" for k in sorted(others))
        raise PlayError(f"--link {link} carries {names} records, not a byte link (UART or RS-485)")
    if not chars:
        did = f"nodes that did: {', '.join(sorted(drivers))}" if drivers else "no node drove anything on it"
        raise PlayError(f"--node {node} drove nothing on link {link} in {path} ({did})")
    return kind, chars


class PlayStats(NamedTuple):
    chars: int
    writes: int
    wall_s: float  # from the first write to the last
    worst_late_ms: float  # how late the latest write was against its character's due time


def play(port, chars: list[Char], speed: float = 1.0, clock=time.monotonic, sleep=time.sleep) -> PlayStats:
    """Write ``chars`` to ``port`` with their recorded gaps divided by ``speed``, the first at
    once; the port is set to each character's baud and format (drained first when that
    changes). Wall time by ``clock`` (``time.monotonic``): see the module docstring."""
    if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0):
        raise ValueError(f"speed must be a positive number, not {speed!r}")
    if not chars:
        return PlayStats(0, 0, 0.0, 0.0)
    t_first = chars[0].t_ns
    due = [(c.t_ns - t_first) / speed / S for c in chars]
    fmt = None
    writes = 0
    worst = 0.0
    start = clock()
    i, n = 0, len(chars)
    while i < n:
        wait = start + due[i] - clock()
        if wait > 0:
            sleep(wait)
        now = clock() - start
        worst = max(worst, now - due[i])
        c = chars[i]
        j = i + 1
        while j < n and due[j] <= now and (chars[j].baud, chars[j].lcr) == (c.baud, c.lcr):
            j += 1
        if (c.baud, c.lcr) != fmt:
            if fmt is not None:
                port.drain()
            port.configure(c.baud, c.lcr)
            fmt = (c.baud, c.lcr)
        mask = (1 << word_length(c.lcr)) - 1
        port.write(bytes(ch.value & mask for ch in chars[i:j]))
        writes += 1
        i = j
    wall = clock() - start
    port.drain()
    return PlayStats(n, writes, wall, worst * 1000)


# -- record -------------------------------------------------------------------------------

def recorded_header(*, link: str, node: str, port: str, baud: int, lcr: int, protocol: str) -> dict:
    """A capture header for a recording: the link, as the wiring a capture's readers look at
    (a UART for vision packets, an RS-485 link for the bus messages, one with a motor box
    device for its ASCII commands: bus/decode.py decides by them), the port, the baud and
    the line format."""
    if protocol not in PROTOCOLS:
        raise PortError(f"--protocol {protocol!r}: one of {', '.join(PROTOCOLS)}")
    line = lcr_name(lcr)
    devices = {}
    if protocol == "vision":
        spec = {"kind": "uart", "name": link, "ends": [f"{node}:TX", f"{RECORDER}:RX"]}
    else:
        spec = {"kind": "rs485", "name": link, "nodes": [{"end": f"{node}:TX"}, {"end": f"{RECORDER}:RX"}]}
        if protocol == "motor_box":
            devices[node] = {"model": "recorded", "protocol": "motor_box"}
    spec.update(baud=baud, line=line)
    return {
        "seed": None,
        "config": None,
        "recorded": {"port": port, "baud": baud, "line": line, "lcr": lcr, "protocol": protocol,
                     "link": link, "node": node,
                     "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())},
        "wiring": {"links": [spec], "devices": devices},
        "firmware": {},
        "quantum_ns": None,
        "links": [link],
        "nodes": [node, RECORDER],
        "sensors": [],
    }


def record(port, out_path, *, baud: int = 115200, lcr: int = LCR_8N1, link: str = "recorded", node: str = "port",
           port_name: str = "port", protocol: str = "vision", duration: float | None = None,
           count: int | None = None, stop=None, clock=time.monotonic, started=None) -> dict:
    """Record what arrives on ``port`` into a capture at ``out_path`` until ``duration`` s of
    wall time, ``count`` bytes, ``stop()`` is true (the CLI's Ctrl-C; a string it returns,
    the signal's name, goes into the end record) or the other end closes the port; returns the
    end record written (``reason`` duration / count / stopped / closed, ``t_ns``, ``bytes``,
    ``records``). ``started()``, if given, is called once the capture is open (the CLI says
    then that it records: an ``out_path`` that cannot be written is its only line).
    A record's time: see the module docstring."""
    kind = PROTOCOLS.get(protocol)
    header = recorded_header(link=link, node=node, port=port_name, baud=baud, lcr=lcr, protocol=protocol)
    frame = frame_time_ns(baud, lcr)
    got = 0
    with CaptureWriter(out_path, header) as w:
        w.write(Record(0, kind, link, RECORDER, CFG, (0, baud, lcr)))  # the recorder's end: its line format
        if started is not None:
            started()
        last = -frame
        start = clock()
        reason = None
        failed = None
        while reason is None:
            elapsed = clock() - start
            why = stop() if stop is not None else None
            if why:
                reason = "stopped"
                break
            if duration is not None and elapsed >= duration:
                reason = "duration"
                break
            timeout = 0.05 if duration is None else max(0.0, min(0.05, duration - elapsed))
            try:
                data = port.read(timeout)
            except PortClosed:  # the other end hung up: the recording's natural end
                reason = "closed"
                break
            except PortError as exc:  # the port went away: the file is finished, then the error told
                reason, failed = "port", exc
                break
            if not data:
                continue
            t_arrival = int((clock() - start) * S)
            n = len(data)
            for k, value in enumerate(data):
                t = max(t_arrival - (n - k) * frame, last + frame, 0)
                w.write(Record(t, kind, link, node, 0, (value, baud, lcr)))
                last = t
                got += 1
                if count is not None and got >= count:
                    reason = "count"
                    break
        end = {"reason": reason, "t_ns": max(int((clock() - start) * S), last + frame), "bytes": got}
        if failed is not None:
            end["error"] = str(failed)
        if reason == "stopped" and isinstance(why, str):
            end["signal"] = why  # e.g. SIGINT: Ctrl-C, the usual way to end a recording
        w.close(end)
    if failed is not None:
        raise failed
    return dict(end, records=got + 1)

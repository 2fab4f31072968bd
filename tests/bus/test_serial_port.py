"""`capture play` and `capture record` over pseudo-terminals and pyserial's loop://, never hardware.

No assertion here is about time: how well play keeps the recorded gaps is measured by
scripts/serial_gaps.py (docs/PERFORMANCE.md). Waits on other threads and processes have
generous limits that only keep a broken run from hanging.
"""

import os
import select
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import serial

from robocon.bus.capture import CaptureReader, CaptureWriter
from robocon.bus.records import CFG, NOTE, PWM, RADIO, RS485, SPI, UART, WIRE, Record
from robocon.bus.serial_line import frame_time_ns, lcr_name, lcr_of_name
from robocon.bus.serial_port import (
    Char,
    PtyPort,
    SerialPort,
    node_chars,
    open_port,
    parse_line_format,
    play,
    record,
)
from robocon.bus.show import show_lines
from robocon.cli import main as cli_main
from robocon.protocols import rs485, vision

BIN = Path(sys.executable).parent
HANG = 30  # s: only a broken run waits this long

WIRING = {"links": [
    {"kind": "uart", "name": "vision", "ends": ["main:UART0", "vision:COM1"]},
    {"kind": "rs485", "name": "rs485", "nodes": [{"end": "main:UART1", "de": "main:P0.10", "re": "not_de"},
                                                 {"end": "mech:USART0", "de": "mech:PE2", "re": "not_de"}]},
    {"kind": "spi", "name": "nav_ssp", "hz": 2764800, "master": "nav:SSP",
     "slaves": [{"end": "main:SSP", "name": "main", "ssel": "nav:P0.11"}]},
    {"kind": "wire", "name": "data_ready", "from": "nav:P0.12", "to": ["main:P0.16"], "idle": 0},
    {"kind": "pwm", "name": "pwm_left", "from": "nav:PWM4", "to": ["motor_left:PWM"]},
    {"kind": "radio", "name": "partner_radio", "nodes": ["main:RF", "partner:RF"]},
], "devices": {}}
HEADER = {"seed": 1, "config": None, "wiring": WIRING, "firmware": {}, "quantum_ns": 1_000_000,
          "links": [spec["name"] for spec in WIRING["links"]],
          "nodes": ["main", "vision", "mech", "nav", "motor_left", "partner"], "sensors": []}
PACKETS = [vision.encode(vision.TYPE_RESULT, vision.result_payload((350, -20), 2, [(500, 0)])),
           vision.encode(vision.TYPE_RESULT, vision.result_payload(None, 1, [])),
           vision.encode(vision.TYPE_RESULT, vision.result_payload((-75, 1200), 0, [(10, 20), (30, 40)]))]
SENT = b"".join(PACKETS)
BYTE_NS = frame_time_ns(115200, 3)


@pytest.fixture(scope="module")
def capture(tmp_path_factory) -> Path:
    """A small match-like capture: three vision packets 15 ms apart (each back to back), the bus,
    and links that carry no bytes; what a node did not drive (cfg, notes) is in it too."""
    path = tmp_path_factory.mktemp("serial") / "capture.rbcap"
    recs = [Record(0, UART, "vision", "main", CFG, (0, 115200, 3)),
            Record(0, UART, "vision", "vision", CFG, (0, 115200, 3))]
    t = 2_000_000
    for packet in PACKETS:
        for b in packet:
            recs.append(Record(t, UART, "vision", "vision", 0, (b, 115200, 3)))
            recs.append(Record(t + BYTE_NS, UART, "vision", "main", NOTE, (b ^ 0xFF, 115200, 3)))  # not driven
            t += BYTE_NS
        t += 15_000_000
    recs += [Record(t, WIRE, "rs485", "main", 0, (1, "de"))]
    for b in rs485.encode(rs485.ADDR_MECH, rs485.CMD_STATUS):
        recs.append(Record(t, RS485, "rs485", "main", 0, (b, 115200, 3)))
        t += BYTE_NS
    recs += [Record(t, SPI, "nav_ssp", "nav", 0, (0xA55A, 0, "main", 16, 0)),
             Record(t, WIRE, "data_ready", "nav", 0, (1, "")),
             Record(t, PWM, "pwm_left", "nav", 0, (0.5, 50_000)),
             Record(t, RADIO, "partner_radio", "main", 0, (2, 1_000_000, b"\x01\x02\x03", b"\x07", 1, 0))]
    recs.sort(key=lambda r: r.t_ns)
    with CaptureWriter(path, HEADER) as w:
        w.write_many(recs)
    return path


def _recorder(path: str, out: Path, count: int, **kw) -> tuple[threading.Thread, dict]:
    """``record`` from ``path`` in a thread until ``count`` bytes; its end record lands in the dict."""
    done: dict = {}
    port = open_port(path, 115200)

    def run():
        try:
            done["end"] = record(port, out, count=count, duration=HANG, **kw)
        finally:
            port.close()

    thread = threading.Thread(target=run)
    thread.start()
    return thread, done


def _values(path: Path) -> bytes:
    return bytes(r.payload[0] for r in CaptureReader(path) if not r.flags & CFG)


# -- the round trip ---------------------------------------------------------------------

def test_play_then_record_over_a_pty_pair_gives_back_the_same_bytes_in_order(capture, tmp_path):
    kind, chars = node_chars(capture, "vision", "vision")
    assert kind == UART and bytes(c.value for c in chars) == SENT  # the notes (main's) are not the node's
    pty = PtyPort()
    out = tmp_path / "rec.rbcap"
    try:
        thread, done = _recorder(pty.slave_path, out, len(SENT))
        pty.wait_for_peer()
        stats = play(pty, chars, speed=4)
        thread.join(HANG)
    finally:
        pty.close()
    assert not thread.is_alive() and done["end"]["reason"] == "count"
    assert stats.chars == len(SENT) and _values(out) == SENT


def _stderr(proc) -> str:
    """A failed child's stderr, for the assertion's message: killed first, so that reading cannot hang."""
    proc.kill()
    return proc.communicate(timeout=HANG)[1]


@pytest.mark.parametrize("count", [True, False])
def test_the_commands_play_then_record_over_a_pty(capture, tmp_path, capsys, count):
    """`capture play --port pty` prints the path and waits for a program; `capture record` reads it.
    With --count the recording ends there; without it, when play has sent everything and closes
    its end: the two-terminal workflow of docs/CAPTURE.md, where a hang-up is the recording's
    natural end (exit 0, end reason closed), not bad input."""
    play_cmd = subprocess.Popen([str(BIN / "robocon"), "capture", "play", str(capture), "--link", "vision",
                                 "--node", "vision", "--port", "pty", "--speed", "5"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        path = play_cmd.stdout.readline().strip()
        assert path.startswith("/dev/"), _stderr(play_cmd)
        out = tmp_path / "rec.rbcap"
        until = ["--count", str(len(SENT))] if count else []
        assert cli_main(["capture", "record", "--port", path, *until, "--duration", str(HANG),
                         "--out", str(out)]) == 0
        assert play_cmd.wait(HANG) == 0
    finally:
        play_cmd.kill()
        play_cmd.wait()
    why = "--count" if count else "the other end closed the port"
    assert f"recorded {len(SENT)} bytes ({why}" in capsys.readouterr().out
    assert _values(out) == SENT
    assert CaptureReader(out).read_end()["reason"] == ("count" if count else "closed")
    assert f"played {len(SENT)} characters of vision on vision" in play_cmd.stdout.read()


MOTOR_COMMANDS = b"1V+0120\r2V-0040\r1V+0125\r2V-0035\r"  # the motor boxes' ASCII speed commands (5.3)


@pytest.mark.skipif(shutil.which("picocom") is None, reason="picocom is not installed (.ci/run installs it)")
def test_picocom_on_a_pty_sees_the_characters_play_sends(tmp_path):
    """A user's terminal program: picocom, run on a terminal of its own (a pty this test holds), opens
    the pty `capture play` prints and shows the motor boxes' commands as they were recorded."""
    path = tmp_path / "motor.rbcap"
    frame = frame_time_ns(9600, 3)
    wiring = {"links": [{"kind": "rs485", "name": "motor_serial",
                         "nodes": [{"end": "nav:UART0", "de": "nav:P0.13"}, {"end": "motor_left:RX"}]}],
              "devices": {"motor_left": {"model": "motor_box", "protocol": "motor_box"}}}
    header = dict(HEADER, wiring=wiring, links=["motor_serial"], nodes=["nav", "motor_left"])
    with CaptureWriter(path, header) as w:
        w.write_many([Record(1_000_000 + k * frame + (k // 8) * 8_000_000, RS485, "motor_serial", "nav", 0,
                             (b, 9600, 3)) for k, b in enumerate(MOTOR_COMMANDS)])
    play_cmd = subprocess.Popen([str(BIN / "robocon"), "capture", "play", str(path), "--link", "motor_serial",
                                 "--node", "nav", "--port", "pty"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    master, slave = os.openpty()  # picocom's own terminal, as in a user's shell
    log = tmp_path / "picocom.log"
    try:
        port = play_cmd.stdout.readline().strip()
        assert port.startswith("/dev/"), _stderr(play_cmd)
        term = subprocess.Popen(["picocom", "--baud", "9600", "--quiet", "--exit-after", "1000",
                                 "--logfile", str(log), port], stdin=slave, stdout=slave, stderr=slave,
                                start_new_session=True)
        assert play_cmd.wait(HANG) == 0, _stderr(play_cmd)
        term.wait(HANG)
        shown = b""
        while select.select([master], [], [], 0.1)[0]:
            shown += os.read(master, 4096)
    finally:
        for proc in [play_cmd, *([term] if "term" in locals() else [])]:
            proc.kill()
            proc.wait()
        os.close(master)
        os.close(slave)
    assert log.read_bytes() == MOTOR_COMMANDS  # what picocom received, byte for byte
    assert b"1V+0120\r2V-0040\r1V+0125" in shown  # and put on its terminal


def test_play_to_loop_url_is_read_back(capture):
    _kind, chars = node_chars(capture, "vision", "vision")
    port = serial.serial_for_url("loop://", timeout=0)
    try:
        play(SerialPort(port), chars, speed=10)
        assert port.read(4096) == SENT
        assert (port.baudrate, port.bytesize, port.parity, port.stopbits) == (115200, 8, "N", 1)
    finally:
        port.close()


def test_play_sets_the_recorded_line_format_and_keeps_order_across_a_change():
    chars = [Char(0, 0x41, 9600, parse_line_format("7E2")), Char(10, 0x42, 9600, parse_line_format("7E2")),
             Char(20, 0xC3, 19200, 0x03)]
    port = serial.serial_for_url("loop://", timeout=0)
    seen = []
    wrapped = SerialPort(port)
    real_write = wrapped.write
    wrapped.write = lambda data: (seen.append((port.baudrate, port.bytesize, port.parity, port.stopbits)),
                                  real_write(data))
    try:
        play(wrapped, chars, speed=1e9)
        assert port.read(16) == b"\x41\x42\xc3"
    finally:
        port.close()
    assert seen[0] == (9600, 7, "E", 2) and seen[-1] == (19200, 8, "N", 1)


def test_play_waits_the_recorded_gaps_divided_by_speed_and_batches_what_is_due():
    """On a fake clock: the first at once, then each at its gap / speed; all that is due, one write."""
    now = [100.0]
    writes = []

    class Port:
        def configure(self, baud, lcr): pass
        def drain(self): pass
        def write(self, data): writes.append((round(now[0] - 100.0, 9), data))

    def sleep(s):
        now[0] += s + 0.0005  # the scheduler wakes half a millisecond late

    chars = [Char(5_000_000, 1, 115200, 3), Char(15_000_000, 2, 115200, 3), Char(15_000_100, 3, 115200, 3),
             Char(55_000_000, 4, 115200, 3)]
    play(Port(), chars, speed=2, clock=lambda: now[0], sleep=sleep)
    assert writes == [(0.0, b"\x01"), (0.0055, b"\x02\x03"), (0.0255, b"\x04")]


# -- record -----------------------------------------------------------------------------

@pytest.mark.parametrize("protocol,data,named", [
    ("vision", SENT, "= vision RESULT: block (350, -20) mm"),
    ("rs485", rs485.encode(rs485.ADDR_MECH, rs485.CMD_ACTION, b"\x02"), "= rs485 ACTION command to mech: action 2"),
])
def test_record_from_a_pty_the_test_writes_then_show_names_the_frames(tmp_path, capsys, protocol, data, named):
    master, slave = os.openpty()
    path = os.ttyname(slave)
    os.close(slave)  # the master polls POLLHUP until the command opens the slave

    def write_when_opened():
        poll = select.poll()
        poll.register(master, select.POLLOUT)
        give_up = time.monotonic() + HANG
        while any(ev & select.POLLHUP for _fd, ev in poll.poll(0)) and time.monotonic() < give_up:
            time.sleep(0.005)
        time.sleep(PtyPort.SETTLE_S)  # as play does: opening the port empties its input buffer
        for i in range(0, len(data), 4):  # a few chunks
            os.write(master, data[i:i + 4])
            time.sleep(0.002)

    writer = threading.Thread(target=write_when_opened)
    writer.start()
    out = tmp_path / "rec.rbcap"
    try:
        code = cli_main(["capture", "record", "--port", path, "--protocol", protocol, "--count", str(len(data)),
                         "--duration", str(HANG), "--out", str(out)])
    finally:
        writer.join(HANG)
        os.close(master)
    assert code == 0 and _values(out) == data
    capsys.readouterr()
    assert cli_main(["capture", "show", str(out)]) == 0
    listing = capsys.readouterr().out
    assert named in listing and f"end of capture: count, {len(data) + 1} records" in listing
    assert "recorded     port         " + ("uart" if protocol == "vision" else "rs485") in listing
    assert cli_main(["capture", "export", str(out), "--vcd", str(tmp_path / "r.vcd"),
                     "--pcapng", str(tmp_path / "r.pcapng")]) == 0
    header = CaptureReader(out).header
    assert header["recorded"]["port"] == path and header["recorded"]["line"] == "8N1"


def test_record_stamps_a_read_back_from_its_arrival_and_never_overlaps(tmp_path):
    """The k-th last byte of a read at t: t - k frame times, but not before the previous byte ended."""
    now = [0.0]
    reads = [(0.010, b"\x01\x02\x03"), (0.010001, b"\x04")]

    class Port:
        def read(self, timeout):
            if not reads:
                now[0] += timeout
                return b""
            now[0], data = reads.pop(0)
            return data

    out = tmp_path / "r.rbcap"
    end = record(Port(), out, baud=115200, count=4, clock=lambda: now[0])
    recs = [r for r in CaptureReader(out) if not r.flags & CFG]
    f = frame_time_ns(115200, 3)
    assert [r.t_ns for r in recs] == [10_000_000 - 3 * f, 10_000_000 - 2 * f, 10_000_000 - f, 10_000_000]
    assert end["reason"] == "count" and end["bytes"] == 4


def test_ctrl_c_stops_a_recording_and_keeps_the_file(tmp_path):
    out = tmp_path / "r.rbcap"
    proc = subprocess.Popen([str(BIN / "robocon"), "capture", "record", "--port", "pty", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        path = proc.stdout.readline().strip()
        assert path.startswith("/dev/"), _stderr(proc)
        fd = os.open(path, os.O_RDWR | os.O_NOCTTY)  # a program on the other end, which writes
        os.write(fd, b"\xff\x01")
        proc.send_signal(signal.SIGINT)  # its handler is in place before the path is printed
        assert proc.wait(HANG) == 0, _stderr(proc)
        os.close(fd)
    finally:
        proc.kill()
        proc.wait()
    assert "Traceback" not in _stderr(proc)
    end = CaptureReader(out).read_end()
    assert end["reason"] == "stopped" and end["signal"] == "SIGINT"
    assert "end of capture: stopped" in list(show_lines(out))[-1]


# -- refusals ---------------------------------------------------------------------------

def _refused(argv, capsys) -> str:
    try:
        code = cli_main(argv)
    except SystemExit as exc:  # argparse
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and err.startswith("robocon: "), err
    assert "Traceback" not in err
    return err


@pytest.mark.parametrize("args,says", [
    (["--link", "nav_ssp", "--node", "nav"], "spi link, not a byte link"),
    (["--link", "data_ready", "--node", "nav"], "wire link, not a byte link"),
    (["--link", "pwm_left", "--node", "nav"], "pwm link, not a byte link"),
    (["--link", "partner_radio", "--node", "main"], "radio link, not a byte link"),
    (["--link", "nosuch", "--node", "main"], "no link 'nosuch'"),
    (["--link", "vision", "--node", "mech"], "drove nothing on link vision"),
    (["--link", "rs485", "--node", "mech"], "drove nothing on link rs485"),
    (["--link", "vision", "--node", "vision", "--speed", "0"], "--speed"),
    (["--link", "vision", "--node", "vision", "--speed", "-2"], "--speed"),
    (["--link", "vision", "--node", "vision", "--speed", "nan"], "--speed"),
    (["--link", "vision", "--node", "vision", "--speed", "inf"], "--speed"),
    (["--link", "vision", "--node", "vision", "--speed", "fast"], "--speed"),
])
def test_play_refuses(capture, capsys, args, says):
    assert says in _refused(["capture", "play", str(capture), *args, "--port", "loop://"], capsys)


@pytest.mark.parametrize("port", ["/dev/no-such-port", "socket://127.0.0.1:1", "bogus://x", "rfc2217://"])
def test_play_and_record_refuse_a_port_that_cannot_be_opened(capture, capsys, tmp_path, port):
    assert "--port" in _refused(["capture", "play", str(capture), "--link", "vision", "--node", "vision",
                                 "--port", port], capsys)
    assert "--port" in _refused(["capture", "record", "--port", port, "--duration", "1",
                                 "--out", str(tmp_path / "r.rbcap")], capsys)


def test_play_refuses_a_missing_file_and_a_file_that_is_no_capture(tmp_path, capsys):
    assert "No such file" in _refused(["capture", "play", str(tmp_path / "none.rbcap"), "--link", "vision",
                                       "--node", "vision", "--port", "loop://"], capsys)
    (tmp_path / "text").write_text("hello")
    assert "not a robocon capture" in _refused(["capture", "play", str(tmp_path / "text"), "--link", "vision",
                                                "--node", "vision", "--port", "loop://"], capsys)


@pytest.mark.parametrize("args", [["--format", "9N1"], ["--format", "8X1"], ["--baud", "0"], ["--baud", "fast"],
                                  ["--protocol", "spi"], ["--duration", "0"], ["--count", "-1"]])
def test_record_refuses_bad_arguments(tmp_path, capsys, args):
    _refused(["capture", "record", "--port", "loop://", *args, "--out", str(tmp_path / "r.rbcap")], capsys)
    assert not (tmp_path / "r.rbcap").exists()


def test_record_into_a_folder_that_does_not_exist_is_one_line(tmp_path, capsys):
    """The capture is opened before the recorder says it records: an --out that cannot be
    written is the only line (it used to follow a 'recording ...' line)."""
    says = _refused(["capture", "record", "--port", "loop://", "--duration", "0.2",
                     "--out", str(tmp_path / "none" / "r.rbcap")], capsys)
    assert "No such file or directory" in says and "recording" not in says


def test_line_formats():
    assert [parse_line_format(f) for f in ("8N1", "7e2", "5N1", "8O1", "8M1", "8S2")] == [
        0x03, 0x1E, 0x00, 0x0B, 0x2B, 0x3F]
    # the inverse of the name every capture listing prints, for every format a 16C550 has (without
    # parity, LCR bits 5:4 are unused: their code has them 0)
    assert all(lcr_of_name(lcr_name(lcr)) == lcr for lcr in range(0x40) if lcr & 0x08 or not lcr & 0x30)

"""`robocon match --attach vision=PORT`: a program on a pty or a socket:// URL speaks for the
vision laptop, the main board takes its packets in vision mode, and the capture replays with
the program gone (sim/attach.py).

The programs here are plain Python and pyserial, as a user's would be. One assertion is about
wall time, a lower bound that a paced match cannot miss (the loop takes at least the match's
virtual length); the pacing's figures are the summary's, checked only for being reported. Waits
on other threads have generous limits that only keep a broken run from hanging.
"""

import os
import re
import signal
import socket
import subprocess
import sys
import threading
from pathlib import Path

import pytest
import serial

from robocon.bus.capture import CaptureReader
from robocon.bus.records import CFG, UART, Record
from robocon.bus.serial_line import LCR_8N1
from robocon.cli import main as cli_main
from robocon.protocols import vision
from robocon.sim import wiring as wiring_mod
from robocon.sim.attach import AttachedNode, AttachError, Pacer, attachable, parse_attach
from robocon.sim.match import MatchConfig, run_match
from robocon.sim.replay import replay
from robocon.units import MS, S

HANG = 30  # s: only a broken run waits this long
BIN = Path(sys.executable).parent
# 115200 8N1: a start bit, 8 data bits and a stop bit, 10 bits of 1/115200 s each
CHAR_NS = round(10 * S / 115_200)
BLOCK, LINES, OBSTACLES = (1234, -56), 3, [(2000, 100), (2500, -300)]
PACKET = vision.encode(vision.TYPE_RESULT, vision.result_payload(BLOCK, LINES, OBSTACLES))


class _Program:
    """The user's vision program: opens ``url`` with pyserial and sends PACKET every 50 ms."""

    def __init__(self):
        self.url = None
        self.opened = threading.Event()
        self.stop = threading.Event()
        self.sent = 0
        self.error = None
        self.thread = threading.Thread(target=self._run, daemon=True)

    def notice(self, line: str) -> None:  # run_match's notice: the pty's path is in the first line
        found = re.match(r"vision is attached to (\S+):", line)
        if found and self.url is None:
            self.url = found.group(1)
            self.thread.start()

    def _run(self):
        try:
            with serial.serial_for_url(self.url, baudrate=vision.BAUD, timeout=0) as port:
                self.opened.set()
                while not self.stop.wait(0.05):
                    port.write(PACKET)
                    self.sent += 1
        except serial.SerialException:
            pass  # the match ended and closed its end (EIO): the program's end too
        except Exception as exc:  # reported by the test
            self.error = exc
            self.opened.set()


def _vision_bytes(path):
    """The records the attached node put on the vision link, in capture order."""
    return [rec for rec in CaptureReader(path) if rec.link == "vision" and rec.src == "vision"]


def _check_match(out, summary, program):
    assert program.error is None, program.error
    assert program.sent >= 5
    main = summary["boards"]["main"]["vision"]
    # the main board took the program's packets, whole (its parser checks the sum), in vision mode
    assert main["mode"] is True
    assert main["packets"] >= program.sent - 3  # the last one or two may still be on the line at the end
    assert main["last"] == {"block": list(BLOCK), "lines": LINES, "obstacles": [list(o) for o in OBSTACLES]}
    # paced: virtual time never ahead of the wall clock, so the loop took at least the match's length
    assert summary["wall_s"] - summary["startup_s"] >= summary["duration_s"] - 0.002  # both rounded to 1 ms
    assert set(summary["pacing"]) == {"worst_lag_s", "fell_behind"} and set(summary["attached"]) == {"vision"}
    recs = _vision_bytes(out / "capture.rbcap")
    assert recs[0] == Record(0, UART, "vision", "vision", CFG, (0, vision.BAUD, LCR_8N1))
    chars = [rec for rec in recs if not rec.flags]
    data = bytes(rec.payload[0] for rec in chars)
    assert data.startswith(PACKET * 3)
    # every byte read from the port is the program's (it may write a last packet or two after the last read)
    got = summary["boards"]["vision"]["bytes_in"]
    assert (program.sent - 2) * len(PACKET) <= got <= program.sent * len(PACKET)
    assert data == (PACKET * program.sent)[: len(data)] and len(data) <= got
    # a packet written at once leaves back to back, a character time apart (the line's baud)
    first = chars[: len(PACKET)]
    assert [b.t_ns - a.t_ns for a, b in zip(first, first[1:])] == [CHAR_NS] * (len(PACKET) - 1)
    # nothing of the simulated laptop's program: the node drove only its UART, and only bytes that came in
    assert not [rec for rec in CaptureReader(out / "capture.rbcap")
                if rec.src == "vision" and rec.link not in ("vision", "world")]


@pytest.mark.parametrize("mode", ["inprocess", "multiprocess"])
def test_a_pty_program_drives_the_main_boards_vision_mode_and_the_capture_replays_without_it(tmp_path, mode):
    program = _Program()
    cfg = MatchConfig(duration_s=1.5, mode=mode, out=str(tmp_path), scenario="still",
                      settings={"main.vision_mode": "on"}, attach={"vision": "pty"})
    summary = run_match(cfg, notice=program.notice)
    program.stop.set()
    program.thread.join(HANG)
    assert program.url.startswith("/dev/")
    _check_match(tmp_path, summary, program)
    assert CaptureReader(tmp_path / "capture.rbcap").header["attached"] == {"vision": "pty"}
    # the program is gone: its bytes come from the capture, every record compared
    whole = replay(tmp_path / "capture.rbcap")
    assert whole.identical, whole.summary_line()
    alone = replay(tmp_path / "capture.rbcap", board="main")
    assert alone.identical, alone.summary_line()


def test_a_socket_url_stands_for_the_laptop_too(tmp_path):
    """pyserial's socket:// handler: the program is a TCP server the match connects to."""
    server = socket.create_server(("127.0.0.1", 0))
    port = server.getsockname()[1]
    program = _Program()

    def serve():
        server.settimeout(HANG)
        conn, _ = server.accept()
        with conn:
            program.opened.set()
            while not program.stop.wait(0.05):
                try:
                    conn.sendall(PACKET)
                except OSError:
                    return  # the match ended and closed its end
                program.sent += 1

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    cfg = MatchConfig(duration_s=1.0, mode="inprocess", out=str(tmp_path), scenario="still",
                      settings={"main.vision_mode": "on"}, attach={"vision": f"socket://127.0.0.1:{port}"})
    try:
        summary = run_match(cfg)
    finally:
        program.stop.set()
        thread.join(HANG)
        server.close()
    _check_match(tmp_path, summary, program)
    assert replay(tmp_path / "capture.rbcap").identical


def test_outside_vision_mode_the_main_board_drops_what_the_port_sends(tmp_path):
    program = _Program()
    cfg = MatchConfig(duration_s=1.0, mode="inprocess", out=str(tmp_path), scenario="still",
                      settings={"main.vision_mode": "off"}, attach={"vision": "pty"})
    summary = run_match(cfg, notice=program.notice)
    program.stop.set()
    program.thread.join(HANG)
    main = summary["boards"]["main"]["vision"]
    assert program.sent >= 5 and main["packets"] == 0 and main["last"] is None
    assert main["dropped"] >= (program.sent - 3) * len(PACKET) and main["overruns"] == 0


# -- the parts, by hand -----------------------------------------------------------------------

class _FakePort:
    def __init__(self, chunks):
        self.chunks = list(chunks)
        self.written = b""

    def read(self, timeout):
        return self.chunks.pop(0) if self.chunks else b""

    def write(self, data):
        self.written += data

    def close(self):
        pass

    def fileno(self):  # as loop:// answers: no descriptor to close in the forked boards
        import io

        raise io.UnsupportedOperation("fileno")


def test_a_burst_goes_out_back_to_back_and_what_falls_past_the_quantum_waits():
    q = 1 * MS
    # 15 characters (in two reads) of 86.8 us: 12 fit in the first 1 ms quantum (11 x 86.8 = 955 us), 3 in the next
    node = AttachedNode("vision", "vision", "fake", _FakePort([bytes(range(10)), bytes(range(10, 15)), b"", b"", b"\xAA"]), q)
    recs, nxt = node.run(q, [(0, "COM1", ("rx", 0x41, 0))])
    assert nxt == q  # looked at every quantum
    assert recs[0] == Record(0, UART, "vision", "vision", CFG, (0, 115200, LCR_8N1))
    chars = recs[1:]
    assert [r.t_ns for r in chars] == [k * CHAR_NS for k in range(12)]
    assert [r.payload[0] for r in chars] == list(range(12))
    assert node.port.written == b"A"  # what the main board sent goes out on the port
    recs, _ = node.run(2 * q, [])
    assert [r.t_ns for r in recs] == [k * CHAR_NS for k in range(12, 15)] and [r.payload[0] for r in recs] == [12, 13, 14]
    recs, _ = node.run(3 * q, [])  # a byte seen in a later quantum starts at that quantum's start
    assert [(r.t_ns, r.payload[0]) for r in recs] == [(2 * q, 0xAA)]
    assert node.report()["bytes_in"] == 16 and node.report()["bytes_out"] == 1
    assert node.fds() == []  # the fake has no file descriptor, as loop:// has none


@pytest.mark.parametrize("name, has_fd", [("pty", True), ("loop://", False)])
def test_the_descriptor_a_forked_board_must_not_hold_is_the_real_ports(name, has_fd):
    """The board processes forked after the port opened close what ``fds`` names (sim/match.py,
    nodes.start_remote): a pty's master, so that its program sees the match's hang-up alone."""
    from robocon.bus.serial_port import open_port

    port = open_port(name)
    try:
        fds = AttachedNode("vision", "vision", name, port, 1 * MS).fds()
        assert fds == ([port.fd] if has_fd else [])
        if has_fd:
            os.fstat(fds[0])  # an open descriptor
    finally:
        port.close()


def test_a_program_faster_than_the_line_is_said_once():
    """12 000 bytes at once are 12 000 x 86.8 us = 1.04 s of line time at 115200 8N1: over the 1 s
    the node warns at, once; they go out a character time apart whatever the program did."""
    said = []
    node = AttachedNode("vision", "vision", "fake", _FakePort([bytes(12_000)]), 1 * MS, say=said.append)
    node.run(1 * MS, [])
    node.run(2 * MS, [])
    assert len(said) == 1 and "sends faster than the line's 115200 baud" in said[0] and "1.0 s of line time" in said[0]
    assert node.report()["waiting"] == 12_000 - 24  # two quanta: 12 characters each


def test_the_pacer_holds_virtual_time_behind_the_wall_clock_and_says_once_when_it_falls_behind():
    now = [100.0]
    slept, said = [], []
    pacer = Pacer(said.append, clock=lambda: now[0], sleep=slept.append)
    pacer.begin()
    now[0] = 100.0004
    pacer(1 * MS)  # the quantum's end is 0.6 ms ahead of the wall clock: wait for it
    assert slept == [pytest.approx(0.0006)]
    now[0] = 100.3
    pacer(100 * MS)  # 0.2 s behind
    now[0] = 100.5
    pacer(200 * MS)  # 0.3 s behind: said once only
    assert len(said) == 1 and "0.200 s behind" in said[0] and "0.33x real time" in said[0]
    assert pacer.report() == {"worst_lag_s": 0.3, "fell_behind": True}


def test_only_a_board_on_uart_links_alone_can_be_attached():
    wiring = wiring_mod.load(None)
    assert attachable(wiring, "vision") == "vision"
    for node, why in (("nav", "RS-485 and SPI nodes are out of scope"), ("main", "RS-485 and SPI"),
                      ("motor_left", "a device of the world"), ("nobody", "not a board")):
        with pytest.raises(AttachError, match=why):
            attachable(wiring, node)
    assert parse_attach(["vision=pty"]) == {"vision": "pty"}
    for bad in (["vision"], ["=pty"], ["vision=pty", "vision=loop://"]):
        with pytest.raises(AttachError):
            parse_attach(bad)


@pytest.mark.parametrize("argv, words", [
    (["--attach", "nav=pty"], "RS-485 and SPI nodes are out of scope"),
    (["--attach", "vision=/dev/no-such-port"], "--attach vision=/dev/no-such-port: cannot open"),
    (["--attach", "vision"], "give NODE=PORT"),
])
def test_a_bad_attach_is_one_line_and_exit_2_with_nothing_written(tmp_path, capsys, argv, words):
    out = tmp_path / "out"
    assert cli_main(["match", "--duration", "1", "--out", str(out), "--no-progress", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err
    assert not out.exists()


def test_the_attached_board_alone_is_not_replayed(tmp_path, capsys):
    cfg = MatchConfig(duration_s=0.2, mode="inprocess", out=str(tmp_path), scenario="still",
                      attach={"vision": "loop://"})
    run_match(cfg)
    assert cli_main(["replay", str(tmp_path / "capture.rbcap"), "--board", "vision"]) == 2
    err = capsys.readouterr().err
    assert "was attached to loop://" in err and err.count("\n") == 1
    # nothing came on loop:// (the main board sends nothing): no character of the laptop's in the capture
    assert [r.flags for r in _vision_bytes(tmp_path / "capture.rbcap")] == [CFG]


def test_a_header_whose_attached_names_no_board_is_refused(tmp_path, capsys):
    from robocon.bus.capture import CaptureWriter

    cfg = MatchConfig(duration_s=0.05, mode="inprocess", out=str(tmp_path), scenario="still")
    run_match(cfg)
    reader = CaptureReader(tmp_path / "capture.rbcap")
    header = dict(reader.header, attached={"laptop": "pty"})
    with CaptureWriter(tmp_path / "bad.rbcap", header) as w:
        w.write_many(list(reader))
    assert cli_main(["replay", str(tmp_path / "bad.rbcap")]) == 2
    err = capsys.readouterr().err
    assert "attached is not a table of the recorded wiring's boards" in err and err.count("\n") == 1


def test_ctrl_c_while_the_match_waits_for_the_ptys_program_is_a_clean_stop(tmp_path):
    """Nobody opens the pty: the match prints its path alone on the first line and waits (saying
    so); SIGINT stops it, exit 130, one line, the capture closed as stopped at 0, no board process
    left."""
    out = tmp_path / "out"
    proc = subprocess.Popen([str(BIN / "robocon"), "match", "--attach", "vision=pty", "--duration", "5",
                             "--mode", "multiprocess", "--scenario", "still", "--no-progress", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            # SIGINT at its default, as at a terminal, even where this suite runs as a
                            # background job (which inherits it ignored, and Python keeps that)
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        path = proc.stdout.readline().strip()  # alone on the first line, as capture play prints it
        assert path.startswith("/dev/"), path
        lines = []
        while not any("waiting for a program to open" in line for line in lines):
            line = proc.stderr.readline()
            assert line, f"the match ended without waiting: {lines}"
            lines.append(line)
        proc.send_signal(signal.SIGINT)
        code = proc.wait(HANG)
        rest = proc.stderr.read()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert code == 130 and rest.strip().splitlines() == ["robocon: interrupted by SIGINT"]
    assert any(f"vision is attached to {path}:" in line for line in lines)
    end = CaptureReader(out / "capture.rbcap").read_end()
    assert end["reason"] == "stopped" and end["signal"] == "SIGINT" and end["t_ns"] == 0
    with pytest.raises(ProcessLookupError):
        os.killpg(proc.pid, 0)  # the board processes went with it


def test_a_port_that_fails_stops_the_match_as_a_dying_board_with_the_capture_kept(tmp_path, capsys):
    server = socket.create_server(("127.0.0.1", 0))
    port = server.getsockname()[1]
    closed = threading.Event()

    def serve():  # one packet, then the program goes away at once
        server.settimeout(HANG)
        conn, _ = server.accept()
        closed.wait(0.2)  # pyserial's socket:// empties its input when it opens: what came before is lost
        conn.sendall(PACKET)
        conn.close()

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    out = tmp_path / "out"
    code = cli_main(["match", "--duration", "20", "--mode", "inprocess", "--scenario", "still", "--no-progress",
                     "--out", str(out), "--attach", f"vision=socket://127.0.0.1:{port}"])
    thread.join(HANG)
    server.close()
    assert code == 3
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("robocon: board vision failed at ") and "attached port socket://" in err
    end = CaptureReader(out / "capture.rbcap").read_end()
    assert end["reason"] == "board_failure" and end["board"] == "vision" and end["kind"] == "died"
    assert end["t_ns"] < 20 * S and (out / "fault.log").exists()
    # the program's last words reach the capture (and the main board) before the match stops
    assert bytes(r.payload[0] for r in _vision_bytes(out / "capture.rbcap") if not r.flags) == PACKET

"""A board that raises, hangs or dies stops the match with its name, the time and the cause."""

import hashlib
import json
import os
import re
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

from robocon.bus.capture import CaptureReader
from robocon.sim import wiring as wiring_mod

ROOT = Path(__file__).resolve().parents[2]


def _wiring_with(tmp_path: Path, firmware: str) -> Path:
    text = wiring_mod.default_path().read_text()
    data = tomllib.loads(text)
    old = data["boards"]["mech"]["firmware"]
    path = tmp_path / "wiring.toml"
    path.write_text(text.replace(old, firmware))
    return path


def _match(tmp_path: Path, firmware: str, mode: str, *extra) -> subprocess.CompletedProcess:
    wiring = _wiring_with(tmp_path, f"tests.sim.faulty_firmware:{firmware}")
    cmd = [sys.executable, "-m", "robocon.cli", "match", "--duration", "0.5", "--no-progress",
           "--mode", mode, "--wiring", str(wiring), "--out", str(tmp_path / "out"), *extra]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=ROOT, env=env)


def _no_board_processes_left(tmp_path: Path) -> bool:
    out = subprocess.run(["ps", "-eo", "args"], capture_output=True, text=True).stdout
    return str(tmp_path) not in out


@pytest.mark.parametrize("mode", ["multiprocess", "inprocess"])
def test_raising_firmware_stops_the_match_with_its_name_time_and_cause(tmp_path, mode):
    result = _match(tmp_path, "RaisingFirmware", mode)
    assert result.returncode == 3, result.stderr
    line = result.stderr.strip().splitlines()[-1]
    assert "board mech failed at 0.050000 s" in line
    assert "ZeroDivisionError" in line and "Traceback" not in result.stderr
    assert "lift PID" in (tmp_path / "out" / "fault.log").read_text()
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["error"]["board"] == "mech"
    records = list(CaptureReader(tmp_path / "out" / "capture.rbcap"))
    assert records and records[-1].t_ns < 60_000_000  # the capture is kept up to the fault
    assert _no_board_processes_left(tmp_path)


@pytest.mark.parametrize("mode", ["multiprocess", "inprocess"])
def test_firmware_that_never_yields_is_caught_by_the_watchdog(tmp_path, mode):
    result = _match(tmp_path, "SpinningFirmware", mode, "--watchdog", "1")
    assert result.returncode == 3, result.stderr
    line = result.stderr.strip().splitlines()[-1]
    assert "board mech failed at" in line and "wall time" in line
    assert (tmp_path / "out" / "capture.rbcap").exists()
    assert _no_board_processes_left(tmp_path)


def test_killed_board_process_is_reported(tmp_path):
    result = _match(tmp_path, "SuicidalFirmware", "multiprocess")
    assert result.returncode == 3, result.stderr
    line = result.stderr.strip().splitlines()[-1]
    assert "board mech failed at 0.05" in line and "SIGKILL" in line
    assert _no_board_processes_left(tmp_path)


def test_a_motor_box_that_raises_is_reported_like_a_board(tmp_path):
    from robocon.sim.match import Match, MatchConfig
    from robocon.sim.nodes import BoardFault

    match = Match(MatchConfig(duration_s=1, mode="inprocess", out=str(tmp_path)), tmp_path / "c.rbcap")
    match.start()
    box = next(d for d in match.hub.devices if d.name == "motor_left")
    box.host.firmware.world = None  # its link to the motor is gone: the first command raises
    try:
        with pytest.raises(BoardFault, match=r"board motor_left failed at 0\.0\d+ s: firmware raised AttributeError"):
            match.hub.run(1_000_000_000)
    finally:
        match.close()


def _children(pid: int) -> dict:
    """The board processes of the hub ``pid``, by board name (their process names)."""
    out = subprocess.run(["ps", "-o", "pid=,comm=", "--ppid", str(pid)], capture_output=True, text=True).stdout
    return {comm.removeprefix("robocon-"): int(p) for p, comm in (line.split() for line in out.splitlines())}


def _start_match(tmp_path: Path, *extra) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "robocon.cli", "match", "--no-progress", "--out", str(tmp_path / "out"), *extra]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT, env=env)


def _wait_for_boards(proc: subprocess.Popen, names=("gyro", "main", "mech", "nav", "vision")) -> dict:
    for _ in range(200):  # the boards fork within a second or two
        found = _children(proc.pid)
        if all(n in found for n in names):
            return found
        time.sleep(0.05)
    raise AssertionError(f"board processes never appeared: {found}")


def _signal_a_board(tmp_path: Path, board: str, signum: int, after_s: float, timeout_s: float, *extra):
    """Start a match, send ``signum`` to ``board``'s process ``after_s`` of wall time after the
    boards appear, and return the match's exit status and stderr."""
    proc = _start_match(tmp_path, *extra)
    try:
        pid = _wait_for_boards(proc)[board]
        time.sleep(after_s)
        os.kill(pid, signum)
        _, stderr = proc.communicate(timeout=timeout_s)
    finally:
        proc.kill()
        proc.wait()
    return proc.returncode, stderr


def test_an_idle_board_that_dies_stops_the_match_at_once(tmp_path):
    # the vision laptop has nothing to do without camera frames: the hub never grants it
    # a quantum, and used to run on to the end and report it failed at -0.000000 s
    code, stderr = _signal_a_board(tmp_path, "vision", signal.SIGKILL, 1.0, 20, "--duration", "120")
    assert code == 3, stderr
    line = stderr.strip().splitlines()[-1]
    m = re.search(r"board vision failed at (\d+\.\d+) s: its process was killed by signal 9 \(SIGKILL\)", line)
    assert m and 0 < float(m.group(1)) < 60, line
    assert "Traceback" not in stderr
    log = (tmp_path / "out" / "fault.log").read_text()
    assert "vision" in log and "SIGKILL" in log and m.group(1) in log
    assert _no_board_processes_left(tmp_path)


def test_an_idle_board_that_hangs_is_a_board_failure_with_its_log_summary_and_end_record(tmp_path):
    """The mechanism board has nothing to do in a short match (no task asks for the mechanism),
    so the hub grants it no quantum: stopped (SIGSTOP) it hangs unseen, and the first thing it is
    asked for is its report at the end. That must be the match's failure, as a hang in a grant is:
    exit 3, fault.log, summary.json's error, and a capture whose end record says so."""
    # 2.5 s: past the mechanism board's start-up; from then on it waits for a command
    code, stderr = _signal_a_board(tmp_path, "mech", signal.SIGSTOP, 2.5, 60, "--duration", "15", "--watchdog", "1")
    assert code == 3, stderr
    line = stderr.strip().splitlines()[-1]
    assert re.search(r"board mech failed at \d+\.\d+ s: no answer for 1 s of wall time", line), line
    assert "Traceback" not in stderr
    out = tmp_path / "out"
    assert "mech" in (out / "fault.log").read_text()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["error"]["board"] == "mech"
    assert "mech" not in summary["boards"] and "nav" in summary["boards"]  # the others still report
    end = CaptureReader(out / "capture.rbcap").read_end()
    assert end["reason"] == "board_failure" and end["board"] == "mech" and end["kind"] == "hung", end
    assert _no_board_processes_left(tmp_path)


def test_a_start_up_failure_s_summary_names_the_attached_port_as_a_run_s_does(tmp_path):
    result = _match(tmp_path, "BrokenAtBuildFirmware", "inprocess", "--attach", "vision=loop://")
    assert result.returncode == 3, result.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["attached"] == {"vision": "loop://"} and summary["error"]["board"] == "mech"


@pytest.mark.parametrize("mode", ["multiprocess", "inprocess"])
def test_firmware_that_fails_while_its_board_is_built_is_one_line_a_log_and_a_capture(tmp_path, mode):
    result = _match(tmp_path, "BrokenAtBuildFirmware", mode)
    assert result.returncode == 3, result.stderr
    assert "Traceback" not in result.stderr and result.stderr.count("\n") == 1
    assert "board mech failed at 0.000000 s" in result.stderr and "lift table entry 7" in result.stderr
    assert "lift table entry 7" in (tmp_path / "out" / "fault.log").read_text()
    end = CaptureReader(tmp_path / "out" / "capture.rbcap").read_end()
    assert end["reason"] == "board_failure" and end["board"] == "mech" and end["t_ns"] == 0
    # README: after a board failure summary.json holds the error (and no board ran to report)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["error"]["board"] == "mech" and "lift table entry 7" in summary["error"]["cause"]
    assert summary["duration_s"] == 0.0 and summary["boards"] == {}
    assert summary["capture_sha256"] == hashlib.sha256((tmp_path / "out" / "capture.rbcap").read_bytes()).hexdigest()
    replayed = subprocess.run([sys.executable, "-m", "robocon.cli", "replay", str(tmp_path / "out" / "capture.rbcap")],
                              capture_output=True, text=True, timeout=120, cwd=ROOT,
                              env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert replayed.returncode == 0 and "identical" in replayed.stdout, replayed.stderr
    assert _no_board_processes_left(tmp_path)

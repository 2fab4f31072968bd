"""The walking skeleton end to end: it drives, it is deterministic, and it replays."""

import hashlib
import json
import subprocess
import sys
from math import hypot
from pathlib import Path

import pytest

from robocon.bus.capture import CaptureReader, CaptureWriter
from robocon.bus.records import SPI
from robocon.sim.match import MatchConfig, run_match
from robocon.sim.replay import replay
from robocon.sim.worldlog import WorldLogReader
from robocon.units import S
from tests.quick import QUICK_START

ROOT = Path(__file__).resolve().parents[2]


#: the gyro board zeroes for 0.2 s, not a match's 20 s (gyro.zero_cal_s): the drive starts at once
# vision mode on for the whole run: these scenarios hold a route, no tasks to switch it (main.vision_mode)
QUICK_ZERO = {**QUICK_START, "main.vision_mode": "on"}


@pytest.fixture(scope="module")
def skeleton(tmp_path_factory):
    out = tmp_path_factory.mktemp("skeleton")
    summary = run_match(MatchConfig(duration_s=6.0, mode="inprocess", out=str(out), scenario="skeleton",
                                    settings=QUICK_ZERO))
    return out, summary


def test_skeleton_drives_two_metres_straight_and_stops(skeleton):
    _, s = skeleton
    x0, y0, h0 = s["start_pose_true"]
    x1, y1, h1 = s["final_pose_true"]
    travelled = ((x1 - x0) ** 2 + (y1 - y0) ** 2) ** 0.5
    assert 1950 < travelled < 2050
    assert abs(h1 - h0) < 2.0
    ex, ey, eh = s["final_pose_estimated"]
    assert abs(ex - x1) < 30 and abs(ey - y1) < 30 and abs(eh - h1) < 1.0


def test_every_node_the_main_board_asks_answers_it(skeleton):
    # the mechanism board answers its status query; the navigation board takes every speed
    # frame and sends both boxes their commands (5.3); every RESULT packet the vision laptop
    # sent reached the main board whole, but the one still on the line when the match ends
    _, s = skeleton
    main, nav = s["boards"]["main"], s["boards"]["nav"]
    assert main["timeouts"] == 0 and main["replies"] == {"mech": 1}
    assert nav["speed_frames"] >= 290 and nav["speed_errors"] == 0  # 6 s of 20 ms periods
    assert nav["box_commands"] == 2 * nav["speed_frames"]
    # idle, no action yet; the switches (PD4-6, active low): the lift down on its bottom switch,
    # the top one and the jaw's open
    assert main["mech_status"] == [0, 0, 0b110] and s["boards"]["mech"]["state"] == "idle"
    sent = s["boards"]["vision"]["packets"]
    assert sent >= 30 and sent - 1 <= main["vision"]["packets"] <= sent  # 6 s at 166.7 ms a frame: 35
    assert main["vision"]["overruns"] == 0 and main["vision"]["dropped"] == 0
    assert main["nav_frames"] >= 700 and main["nav_errors"] == 0


def test_summary_holds_what_the_issue_names(skeleton):
    out, s = skeleton
    for key in ("seed", "duration_s", "mode", "quantum_us", "wall_s", "startup_s", "realtime_factor",
                "start_pose_true", "final_pose_true", "final_pose_estimated", "capture_sha256"):
        assert key in s
    assert json.loads((out / "summary.json").read_text()) == s


def test_multiprocess_and_inprocess_give_the_same_capture(skeleton, tmp_path):
    summary = run_match(MatchConfig(duration_s=6.0, mode="multiprocess", out=str(tmp_path), scenario="skeleton",
                                    settings=QUICK_ZERO))
    assert summary["capture_sha256"] == skeleton[1]["capture_sha256"]
    assert (tmp_path / "capture.rbcap").read_bytes() == (skeleton[0] / "capture.rbcap").read_bytes()


def test_replay_of_an_unaltered_capture_is_identical(skeleton):
    result = replay(skeleton[0] / "capture.rbcap")
    assert result.identical and result.compared > 10_000


@pytest.mark.parametrize("board", ["nav", "main", "gyro", "mech"])
def test_one_board_replayed_alone_matches_its_recording(skeleton, board):
    result = replay(skeleton[0] / "capture.rbcap", board=board)
    assert result.identical, result.summary_line()
    assert result.compared > 0


def _altered_copy(src: Path, dst: Path, nth_spi: int) -> tuple:
    reader = CaptureReader(src)
    seen = 0
    changed = None
    with CaptureWriter(dst, {k: v for k, v in reader.header.items() if k != "format_version"}) as w:
        for rec in reader:
            if rec.kind == SPI and rec.src == "nav" and not rec.flags:
                seen += 1
                if seen == nth_spi:
                    mosi, miso, slave, bits, mode = rec.payload
                    rec = rec._replace(payload=(mosi ^ 0x0100, miso, slave, bits, mode))
                    changed = rec
            w.write(rec)
    return changed


def test_replay_of_an_altered_capture_reports_the_first_divergence(skeleton, tmp_path):
    changed = _altered_copy(skeleton[0] / "capture.rbcap", tmp_path / "altered.rbcap", 200)
    for board in (None, "nav"):
        result = replay(tmp_path / "altered.rbcap", board=board)
        assert not result.identical
        d = result.divergence
        assert d.t_ns == changed.t_ns and d.link == changed.link
        assert d.expected == changed and d.got.payload[0] == changed.payload[0] ^ 0x0100


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "robocon.cli", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)


def test_cli_replay_exit_codes(skeleton, tmp_path):
    ok = _cli("replay", str(skeleton[0] / "capture.rbcap"), "--board", "nav")
    assert ok.returncode == 0 and "identical" in ok.stdout
    _altered_copy(skeleton[0] / "capture.rbcap", tmp_path / "altered.rbcap", 50)
    bad = _cli("replay", str(tmp_path / "altered.rbcap"), "--board", "nav")
    assert bad.returncode == 1 and "first difference at" in bad.stdout and " on nav_s" in bad.stdout
    data = (skeleton[0] / "capture.rbcap").read_bytes()
    (tmp_path / "cut.rbcap").write_bytes(data[: len(data) // 2])
    cut = _cli("capture", "show", str(tmp_path / "cut.rbcap"))
    assert cut.returncode == 2 and "capture damaged at byte" in cut.stderr and "Traceback" not in cut.stderr


def test_a_reader_that_goes_away_loses_nothing_and_gets_no_traceback(tmp_path):
    """`robocon match ... | true`: the pipe's reader is gone before the last line; the match's
    files are all written, stderr holds no traceback, the status is SIGPIPE's (128 + 13)."""
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "robocon.cli", "match", "--duration", "0.2", "--mode", "inprocess",
                             "--no-progress", "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            cwd=ROOT)
    proc.stdout.close()  # the reader exits at once, as `true` does
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141
    assert "Traceback" not in err and err == ""
    assert sorted(p.name for p in out.iterdir()) == ["capture.rbcap", "summary.json", "trajectory.png", "world.jsonl"]
    assert replay(out / "capture.rbcap").identical


@pytest.mark.parametrize("args, words", [
    (["--quantum-us", "10"], "--quantum-us"),
    (["--mode", "threads"], "--mode"),
    (["--fault", "rs485:ber=lots"], "rs485:ber=lots"),
    (["--fault", "nolink:drop=0.1"], "nolink"),
    (["--wiring", "/nonexistent.toml"], "nonexistent"),
    (["--watchdog", "nan"], "--watchdog"),
    (["--watchdog", "1e7"], "--watchdog"),
    (["--quantum-us", "1000", "--duration", "0.0004"], "shorter than one quantum"),
    (["--quantum-us", "1500"], "lockstep.max_quantum_us = 1400 us: the nav board's gyro read"),
])
def test_bad_match_options_get_one_line_and_exit_2(args, words, tmp_path):
    result = _cli("match", "--duration", "0.1", "--no-progress", "--out", str(tmp_path), *args)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0] and "Traceback" not in result.stderr


def test_the_quick_start_match_stands_for_the_set_up_then_plays_the_strategy(tmp_path):
    """The README's `robocon match --duration 45` as a user types it: five board processes,
    the default scenario (the strategy, scenarios/match.toml), outputs. The robot stands while
    its gyro board zeroes, until the referee's start at 21 s (world.referee.start_s), then runs
    its first task: planned from the start mark to 1.1 m east of white_own_2 (5500, -3500), the
    jaw readied on the way, the last 0.5 m to (6100, -3500), gripped: 2 points; then the next task."""
    result = _cli("match", "--duration", "45", "--out", str(tmp_path))
    assert result.returncode == 0, result.stderr
    assert "\r" not in result.stderr  # stderr is a pipe here: no progress bar (it draws on a terminal only)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["mode"] == "multiprocess" and s["duration_s"] == 45.0 and s["quantum_us"] == 1000
    assert s["referee"]["timeline"][0] == {"t_ns": 21 * S, "event": "match_start"}
    start = [w for w in WorldLogReader(tmp_path / "world.jsonl").world() if w.t_ns <= 21 * S]
    x0, y0, _ = s["start_pose_true"]
    assert all(hypot(w.poses["robot"][0] - x0, w.poses["robot"][1] - y0) < 0.5 for w in start)
    takes = [(e["block"], e["points"]) for e in s["referee"]["timeline"] if e["event"] == "take"]
    assert takes[0] == ("white_own_2", 2) and s["referee"]["score"]["own"] == sum(p for _b, p in takes)
    log = s["boards"]["main"]["tasks"]["log"]
    assert [(name, event) for _t, name, event in log[:3]] == [("white_own_2", "start"), ("white_own_2", "done"),
                                                              ("white_centre_east", "start")]
    ex, ey, _ = s["final_pose_estimated"]
    x1, y1, _ = s["final_pose_true"]
    # mid-task, between line updates: within the jaw's 50 mm (docs/MECHANISM.md), the error a pick-up allows
    assert abs(ex - x1) < 50 and abs(ey - y1) < 50
    assert s["capture_sha256"] == hashlib.sha256((tmp_path / "capture.rbcap").read_bytes()).hexdigest()


def test_the_whole_match_is_the_set_up_time_and_the_contest():
    """What `robocon match` runs without --duration: power-on to the start signal, then the
    contest (21 + 180 s by default), as the run's settings give them."""
    from robocon.sim.match import ConfigError, whole_match_s

    assert whole_match_s(MatchConfig()) == 201.0
    assert whole_match_s(MatchConfig(settings={"world.referee.start_s": 1.5, "world.referee.duration_s": 2.0})) == 3.5
    # 0.3005 + 0.5 s ends inside the 801st 1 ms quantum: the run takes the whole of it, to the match_end
    assert whole_match_s(MatchConfig(settings={"world.referee.start_s": 0.3005,
                                               "world.referee.duration_s": 0.5})) == pytest.approx(0.801)
    with pytest.raises(ConfigError, match="world.referee.start_s"):
        whole_match_s(MatchConfig(settings={"world.referee.start_s": "soon"}))
    with pytest.raises(ConfigError, match="longer than 3600 s; give --duration"):
        whole_match_s(MatchConfig(settings={"world.referee.duration_s": 4000.0}))


def test_without_duration_a_bad_option_is_still_one_line(tmp_path):
    """The whole match's length is worked out from the settings: a bad --quantum-us before it
    is its own error, not a division by zero."""
    result = _cli("match", "--no-progress", "--out", str(tmp_path), "--quantum-us", "0")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "--quantum-us: 0 is outside 50..5000" in lines[0], lines


@pytest.mark.parametrize("name, value, words", [
    ("world.referee.start_s", -0.5, "must be at least 0"),
    ("world.referee.duration_s", 0.0, "must be above 0"),
    ("world.referee.press_s", 0.005, "must be at least 0.05"),  # shorter than the main board's poll
    ("main.accel_max_mm_s2", 0.0, "must be above 0"),
    ("main.arc_lateral_max_mm_s2", -1.0, "must be above 0"),
])
def test_a_setting_below_its_bound_is_one_line_and_exit_2(name, value, words, tmp_path):
    result = _cli("match", "--duration", "0.1", "--no-progress", "--out", str(tmp_path), "--set", f"{name}={value}")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and name in lines[0] and words in lines[0], lines

"""What firmware.py calls: ``RouteRunner(rom["route"], options=build, tracking=...)`` (the build
options and the ROM's chassis track) and,
every 20 ms, ``step(CONTROL_PERIOD_S, fls.pose(), fls.last_len)``: the route runner on the
joined build options and the FLS, as the main board runs it."""

from robocon.mcu_main import motion, route
from robocon.mcu_main.fls import Fls
from robocon.mcu_main.route import RouteRunner

BUILD = {**motion.OPTIONS.defaults, **route.OPTIONS.defaults}  # the board's joined options


def test_no_route_stands_still_and_is_done_after_the_start_delay():
    fls = Fls(7500.0, -4400.0, 90.0)
    runner = RouteRunner([], options=BUILD, tracking=BUILD)
    assert all(runner.step(0.02, fls.pose(), fls.last_len) == (0, 0) for _ in range(40))
    assert runner.state == "done" and runner.path_error_mm == 0.0


def test_a_2_m_line_waits_then_steers_a_robot_left_of_it_back_to_the_right():
    fls = Fls(0.0, 0.0, 0.0)
    runner = RouteRunner([{"kind": "line", "start": [0, 0], "end": [2000, 0]}], options=BUILD, tracking=BUILD)
    assert route.OPTIONS.defaults["start_delay_s"] == 0.5  # the gyro board zeroes meanwhile
    assert all(runner.step(0.02, fls.pose(), fls.last_len) == (0, 0) for _ in range(24))
    assert runner.state == "waiting"  # fls.last_len is None before the first frame: no stall watch
    for _ in range(10):
        runner.step(0.02, fls.pose(), fls.last_len)
    assert runner.state == "running"
    fls.y = 100.0  # 100 mm left of a line along +x, heading along it: e = d = +100
    left, right = runner.step(0.02, fls.pose(), fls.last_len)
    assert left > right and runner.path_error_mm == 100.0  # clockwise, towards the line
    fls.x, fls.y = 1996.0, 0.0  # within done_mm = 5 of the end
    assert runner.step(0.02, fls.pose(), fls.last_len) == (0, 0) and runner.state == "done"


def test_the_main_board_steers_its_arcs_with_the_chassis_track_its_rom_holds(tmp_path):
    """The track is ROM data (sim/rom.py "chassis", the world's nominal chassis): a match with a
    600 mm track records it in the main board's ROM, and the board's arcs steer with it. On the
    circle of an R 1000 left arc, heading along the tangent (e = 0), mid-arc the wheel difference
    is the feed-forward v x track / R: 1000 x 600 / 1000 = 600 mm/s (left 700, right 1300); with
    the unit tests' 500 it would be 500 (750 / 1250)."""
    from math import cos, radians, sin

    from robocon.bus.capture import CaptureReader
    from robocon.sim.harness import BoardHarness
    from robocon.sim.match import MatchConfig, run_match

    run_match(MatchConfig(duration_s=0.002, mode="inprocess", out=str(tmp_path),
                          settings={"world.chassis.drive_track_mm": 600.0}))
    rom = CaptureReader(tmp_path / "capture.rbcap").header["rom"]["main"]
    assert rom["chassis"]["drive_track_mm"] == 600.0
    arc = {"kind": "arc", "start": [0, 0], "end": [1000, 1000], "centre": [0, 1000], "delta_deg": 90,
           "radius_mm": 1000.0, "v_start_mm_s": 1000, "v_max_mm_s": 1000, "v_end_mm_s": 1000}
    h = BoardHarness("main", rom={**rom, "route": [arc]})
    runner = h.firmware.motion
    segment = runner.build(0, 1000.0)
    phi = radians(-90 + 45)
    assert segment.step((1000 * cos(phi), 1000 + 1000 * sin(phi), 45.0)) == (700, 1300)
    # and a turn in place: its first period asks min(180, 3 x 90, 720 x 0.02 = 14.4) deg/s, a wheel
    # difference of 14.4 pi / 180 x 600 = 150.8 mm/s (with 500: 125.7, +-63): +-75 each wheel
    turn = BoardHarness("main", rom={**rom, "route": [{"kind": "turn", "heading_deg": 90.0}]}).firmware.motion
    assert turn.build(0, 0.0).step((0.0, 0.0, 0.0)) == (-75, 75)

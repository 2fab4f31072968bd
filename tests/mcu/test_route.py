"""RouteRunner (pFixedPath, 2.3.3; joins 5.3; stall watch) and the demonstration route of
docs/TRACKING.md on the default field, run in closed loop on the test's unicycle."""

import tomllib
from math import atan2, cos, hypot, radians, sin
from pathlib import Path

import pytest

from robocon.mcu_main.route import OPTIONS, RouteRunner
from robocon.sim.rom import load_scenario
from tests.mcu.test_go_straight_line import STOP_WITHIN_MM, Unicycle

START = (7500.0, -4400.0, 90.0)  # field.toml robots.robot.start
# docs/TRACKING.md "Demonstration route"; the lead copies it into a scenario file
DEMO_ROUTE = load_scenario("demo")["route"]  # robocon/scenarios/demo.toml: the one copy
DEMO_END = (6100.0, -3500.0)  # facing west, the jaw over white_own_2 (docs/MECHANISM.md)


def _no_delay():
    return dict(OPTIONS.defaults, start_delay_s=0.0)


def _points(route, step_mm=10.0):
    """The planned path, sampled."""
    for d in route:
        if d["kind"] == "line":
            (x0, y0), (x1, y1) = d["start"], d["end"]
            n = max(1, int(hypot(x1 - x0, y1 - y0) / step_mm))
            yield from ((x0 + (x1 - x0) * i / n, y0 + (y1 - y0) * i / n) for i in range(n + 1))
        elif d["kind"] == "arc":
            (cx, cy), (sx, sy) = d["centre"], d["start"]
            phi0 = atan2(sy - cy, sx - cx)
            n = max(1, int(radians(abs(d["delta_deg"])) * d["radius_mm"] / step_mm))
            for i in range(n + 1):
                phi = phi0 + radians(d["delta_deg"]) * i / n
                yield cx + d["radius_mm"] * cos(phi), cy + d["radius_mm"] * sin(phi)


def _clearance(p, ob):
    if ob["shape"] == "circle":
        return hypot(p[0] - ob["center"][0], p[1] - ob["center"][1]) - ob["radius"]
    dx = max(0.0, abs(p[0] - ob["center"][0]) - ob["size"][0] / 2)
    dy = max(0.0, abs(p[1] - ob["center"][1]) - ob["size"][1] / 2)
    return hypot(dx, dy)


def test_demo_route_is_joined_10_to_20_m_long_and_clear_of_the_obstacles():
    # length by hand: lines 2650 + 3750 + 500 + 2850 + 750 = 10500; three quarter circles of
    # R 500: 3 * 785.4 = 2356.2; total 12856 mm
    lines = [hypot(d["end"][0] - d["start"][0], d["end"][1] - d["start"][1]) for d in DEMO_ROUTE if d["kind"] == "line"]
    arcs = [radians(abs(d["delta_deg"])) * d["radius_mm"] for d in DEMO_ROUTE if d["kind"] == "arc"]
    assert sum(lines) + sum(arcs) == pytest.approx(12856.2, abs=0.1)
    moving = [d for d in DEMO_ROUTE if d["kind"] in ("line", "arc")]
    assert moving[0]["start"] == list(START[:2])
    for a, b in zip(moving, moving[1:]):
        assert a["end"] == b["start"]  # each segment starts where the last ended
    for d in DEMO_ROUTE:
        if d["kind"] == "arc":
            for p in (d["start"], d["end"]):
                assert hypot(p[0] - d["centre"][0], p[1] - d["centre"][1]) == pytest.approx(d["radius_mm"])
    field = tomllib.loads((Path(__file__).parents[2] / "robocon/field/field.toml").read_text())
    area = field["area"]
    for p in _points(DEMO_ROUTE):
        for ob in field["obstacles"]:
            assert _clearance(p, ob) >= 400.0, (p, ob["name"])
        for blk in field["blocks"]:
            if blk["on"] == "floor":  # the blocks on the floor, half a 150 mm block plus 400
                assert hypot(p[0] - blk["center"][0], p[1] - blk["center"][1]) >= 400.0 + blk["size"] / 2
        assert area["x_min"] + 300 <= p[0] <= area["x_max"] - 300  # the 600 mm body inside the fence
        assert area["y_min"] + 300 <= p[1] <= area["y_max"] - 300


def _run(route, bot, periods=2500, **kw):
    runner = RouteRunner(route, **kw)
    trace = []  # (segment, path error, mean wheel speed, x, y)
    for _ in range(periods):
        left, right = runner.step(0.02, bot.pose(), bot.mileage)
        if runner.state == "running":
            trace.append((runner.index, runner.path_error_mm, (bot.vl + bot.vr) / 2, bot.x, bot.y))
        if runner.state in ("done", "stalled"):
            break
        if runner.state == "working":  # the mechanism board's part (docs/MECHANISM.md): done at once here
            runner.WorkDone(True)
        bot.run(left, right)
    for _ in range(25):
        bot.run(0, 0)
    return runner, trace


def test_demo_route_closed_loop_keeps_moving_through_its_joins_and_stops_at_its_end():
    bot = Unicycle(*START)
    runner, trace = _run(DEMO_ROUTE, bot)
    assert runner.state == "done"
    assert hypot(bot.x - DEMO_END[0], bot.y - DEMO_END[1]) < STOP_WITHIN_MM
    assert {s for s, *_ in trace} == {i for i, d in enumerate(DEMO_ROUTE) if d["kind"] != "work"}
    # segments 1..5 are entered at speed through dead zones: no stop between 0's end and 6
    joined = [v for s, _, v, *_ in trace if 1 <= s <= 5]
    assert min(joined) > 600.0
    # tracking: within 50 mm of the planned path all along (Table 5.1 reports a 39 / 55 mm mean)
    assert max(e for _, e, *_ in trace) < 50.0


def test_join_dead_zone_switches_before_the_end_without_stopping():
    # two collinear lines along +x, the first ending at 800 mm/s: the runner switches 100 mm
    # (join_zone_mm) before x = 1000 and the robot never slows below 700 on the way
    route = [{"kind": "line", "start": [0, 0], "end": [1000, 0], "v_start_mm_s": 800, "v_max_mm_s": 800,
              "v_end_mm_s": 800, "accel_mm": 0, "decel_mm": 500},
             {"kind": "line", "start": [1000, 0], "end": [2000, 0], "v_max_mm_s": 800, "v_end_mm_s": 0,
              "accel_mm": 300, "decel_mm": 500}]
    bot = Unicycle(0.0, 0.0, 0.0)
    bot.vl = bot.vr = 800.0
    runner, trace = _run(route, bot, options=_no_delay())
    switch_x = next(x for s, _, _, x, _ in trace if s == 1)
    assert 880.0 <= switch_x <= 920.0  # 900 mm, within one period at 800 mm/s (16 mm)
    assert min(v for _, _, v, x, _ in trace if 500 <= x <= 1500) > 700.0
    # the same route with the first line ending in a stop does stop at the join
    route[0]["v_end_mm_s"] = 0
    bot = Unicycle(0.0, 0.0, 0.0)
    bot.vl = bot.vr = 800.0
    runner, trace = _run(route, bot, options=_no_delay())
    assert min(v for _, _, v, x, _ in trace if 500 <= x <= 1500) < 100.0


def test_a_corner_or_a_turn_in_place_forces_a_stop_whatever_v_end_says():
    line = {"kind": "line", "start": [0, 0], "end": [1000, 0], "v_end_mm_s": 800}
    up = {"kind": "line", "start": [1000, 0], "end": [1000, 1000]}  # 90 deg > turn_first_deg 20
    on = {"kind": "line", "start": [1000, 0], "end": [2000, 10]}  # 0.6 deg: continues
    assert RouteRunner([line, up]).ends_in_stop(0)
    assert not RouteRunner([line, on]).ends_in_stop(0)
    assert RouteRunner([line, {"kind": "turn", "heading_deg": 90}]).ends_in_stop(0)
    assert RouteRunner([line]).ends_in_stop(0)  # the last segment


def test_waits_for_the_gyro_then_a_blocked_robot_is_reported_stalled_with_its_pose():
    route = [{"kind": "line", "start": [0, 0], "end": [2000, 0], "v_max_mm_s": 1000}]
    runner = RouteRunner(route)
    pose, mileage = (0.0, 0.0, 0.0), 1234.0  # against a wall: neither moves
    out = []
    for i in range(100):
        out.append(runner.step(0.02, pose, mileage))
        if runner.state == "stalled":
            break
    # 25 periods waiting (0.5 s), then commands (50 mm/s creep >= stall_min 40) for stall_time_s
    # 0.5 s = 25 more periods without 10 mm of mileage: stalled at about t = 1.0 s
    assert all(w == (0, 0) for w in out[:24]) and out[26] != (0, 0)
    assert runner.state == "stalled" and 48 <= i <= 52
    assert runner.stall_pose == pose and runner.step(0.02, pose, mileage) == (0, 0)
    # a robot that moves is not stalled, nor one the runner does not tell the mileage
    runner, _ = _run(route, Unicycle(0.0, 0.0, 0.0))
    assert runner.state == "done"
    runner = RouteRunner(route)
    for _ in range(100):
        runner.step(0.02, pose, None)
    assert runner.state == "running"


def test_a_blocked_turn_in_place_is_a_stall_too():
    runner = RouteRunner([{"kind": "turn", "heading_deg": 90, "rate_deg_s": 180}], options=_no_delay())
    for i in range(60):
        runner.step(0.02, (0.0, 0.0, 0.0), 0.0)
        if runner.state == "stalled":
            break
    assert runner.state == "stalled" and 24 <= i <= 28


def test_debug_data_for_table_5_1():
    runner = RouteRunner([{"kind": "line", "start": [0, 0], "end": [2000, 0]}], options=_no_delay())
    runner.step(0.02, (500.0, -30.0, 0.0), 0.0)
    dbg = runner.debug()
    assert dbg["segment"] == 0 and dbg["kind"] == "line" and dbg["state"] == "running"
    assert dbg["path_error_mm"] == pytest.approx(30.0) and dbg["remaining_mm"] == pytest.approx(1500.0)
    assert dbg["e"] == pytest.approx(-30.0)


def test_route_speed_sets_every_line_and_arc_top_speed_and_caps_the_joins():
    runner = RouteRunner(DEMO_ROUTE, dict(_no_delay(), route_speed_mm_s=500.0))
    segments = [i for i, d in enumerate(DEMO_ROUTE) if d["kind"] != "work"]  # the work steps drive nothing
    built = [runner.build(i, 0.0) for i in segments]
    moving = [seg for seg, i in zip(built, segments) if DEMO_ROUTE[i]["kind"] != "turn"]
    assert all(seg.v_max == 500.0 and seg.v_end <= 500.0 for seg in moving)

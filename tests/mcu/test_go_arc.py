"""GoArc (thesis 5.2.3): e = dR + k dtheta in both turning directions, the ramped
feed-forward difference, and a closed loop that follows the arc and stops at its end."""

from math import cos, exp, hypot, pi, radians, sin

import pytest

from robocon.mcu_main.motion import DRIVE_TRACK_MM, GoArc
from tests.mcu.test_go_straight_line import LOOK_AHEAD_MM, STOP_WITHIN_MM, Unicycle

R = 1000.0
# A left (counter-clockwise) arc: centre (0, 1000), from (0, 0) heading 0 round to (1000, 1000)
# heading 90; a right arc mirrored in the x axis: centre (0, -1000), to (1000, -1000), heading -90.
LEFT = ((0, 0), (1000, 1000), (0, 1000), 90)
RIGHT = ((0, 0), (1000, -1000), (0, -1000), -90)


def _arc(spec, **kw):
    start, end, centre, delta = spec
    kw.setdefault("v_start_mm_s", 1000)
    kw.setdefault("v_end_mm_s", 1000)
    return GoArc(start, end, centre, delta, R, **kw)


def test_errors_by_hand_for_a_left_arc():
    # 45 deg round (phi = -45 from the centre), 100 mm outside: (1100 cos 45, 1000 - 1100 sin 45)
    # = (777.8, 222.2); the tangent there is phi + 90 = 45. Heading 45: dR = +100, dtheta = 0,
    # e = +100 (turn left, towards the centre); heading 46 (already turning in): dtheta = -1 deg,
    # -10 in the firmware's 0.1 deg, e = 100 - 3 * 10 = 70; 45 of 90 deg to go: 45 pi/180 * 1000 = 785.4 mm
    p = (1100 * cos(radians(45)), 1000 - 1100 * sin(radians(45)))
    for heading, e in ((45, 100.0), (46, 70.0), (44, 130.0)):
        arc = _arc(LEFT)
        arc.step((*p, heading))
        assert arc.e == pytest.approx(e, abs=0.01)
        assert arc.remaining_mm == pytest.approx(785.40, abs=0.01)
        assert arc.path_error_mm == pytest.approx(100.0, abs=0.01)


def test_errors_by_hand_for_a_right_arc():
    # mirrored: (777.8, -222.2), tangent phi - 90 = 45 - 90 = -45, 100 mm outside. Outside a right
    # arc is to the robot's left, so it must turn right: e = -dR + k dtheta = -100 (e < 0: turn right);
    # heading -46 (turned in): dtheta = -45 - (-46) = +1 deg, 10 in 0.1 deg, e = -100 + 3 * 10 = -70
    p = (1100 * cos(radians(45)), -1000 + 1100 * sin(radians(45)))
    for heading, e in ((-45, -100.0), (-46, -70.0)):
        arc = _arc(RIGHT)
        arc.step((*p, heading))
        assert arc.e == pytest.approx(e, abs=0.01)


def test_feed_forward_difference_ramps_in_and_is_v_track_over_r_mid_arc():
    # on the circle, heading along the tangent: e = 0, so only the feed-forward: v * track / R
    # = 1000 * 500 / 1000 = 500 mm/s mid-arc (left 750, right 1250 turning left); at 5 deg round,
    # half the 10 deg ramp: 250 (875 / 1125); at the very start nothing (1000 / 1000)
    assert DRIVE_TRACK_MM == 500.0  # the unit tests' track (a match's comes from the main board's ROM)
    for swept, wheels in ((45, (750, 1250)), (5, (875, 1125)), (0, (1000, 1000))):
        phi = radians(-90 + swept)
        p = (R * cos(phi), R + R * sin(phi))
        assert _arc(LEFT).step((*p, swept)) == wheels
        q = (p[0], -p[1])  # the right arc, mirrored: the right wheel slower
        assert _arc(RIGHT).step((*q, -swept)) == wheels[::-1]


def test_before_its_start_it_follows_the_start_tangent():
    # a join hands over early (route.py): 100 mm before the start, 50 mm left of the start
    # tangent (the x axis) heading along it: the line's e = 50 + 0, turned to the arc's sign: -50
    arc = _arc(LEFT)
    arc.step((-100.0, 50.0, 0.0))
    assert arc.e == pytest.approx(-50.0) and arc.path_error_mm == pytest.approx(50.0)


@pytest.mark.parametrize("spec", [LEFT, RIGHT], ids=["left", "right"])
def test_closed_loop_follows_the_arc_and_stops_at_its_end(spec):
    start, end, centre, delta = spec
    bot = Unicycle(0.0, -50.0 if delta > 0 else 50.0, 0.0)  # 50 mm outside the circle
    errors = bot.drive(GoArc(start, end, centre, delta, R, 0, 1000, 0, 300, 500))
    assert errors[0][1] == pytest.approx(50.0)
    # e = dR + k dtheta held near 0 makes dR decay as on a line (test_go_straight_line):
    # 50 exp(-s / 1719 mm) by hand, 20 mm at the arc's end (1571 mm)
    for along, e in errors:
        if along > 300:
            assert e == pytest.approx(50 * exp(-along / LOOK_AHEAD_MM), abs=6.0)
    lateral = 50 * exp(-pi / 2 * R / LOOK_AHEAD_MM)
    assert hypot(bot.x - end[0], bot.y - end[1]) < hypot(lateral, STOP_WITHIN_MM)
    assert abs(bot.h - (90 if delta > 0 else -90)) < 3.0


def test_an_arc_and_the_line_before_it_keep_under_the_lateral_limit():
    """Table 5.1's 2 m/s on an R 750 arc would ask 2000^2 / 750 = 5.3 m/s^2 sideways, more
    than the chassis holds; at arc_lateral_max_mm_s2 = 3500 the arc runs at most
    sqrt(3500 * 750) = 1620.2 mm/s, and the line handing over to it ends at that too."""
    from robocon.mcu_main.motion import OPTIONS, ArcSpeedLimit
    from robocon.mcu_main.route import RouteRunner

    assert OPTIONS.defaults["arc_lateral_max_mm_s2"] == 3500.0
    assert ArcSpeedLimit(750.0) == pytest.approx(1620.2, abs=0.1)
    arc = GoArc((0, 0), (750, 750), (0, 750), 90, 750.0, v_start_mm_s=2000, v_max_mm_s=2000, v_end_mm_s=2000)
    assert (arc.v_start, arc.v_max, arc.v_end) == pytest.approx((1620.2, 1620.2, 1620.2), abs=0.1)
    route = [{"kind": "line", "start": [-2000, 0], "end": [0, 0], "v_max_mm_s": 2000, "v_end_mm_s": 2000},
             {"kind": "arc", "start": [0, 0], "end": [750, 750], "centre": [0, 750], "delta_deg": 90,
              "radius_mm": 750.0, "v_max_mm_s": 2000, "v_end_mm_s": 2000}]
    assert RouteRunner(route).build(0, 0.0).v_end == pytest.approx(1620.2, abs=0.1)
    assert ArcSpeedLimit(500.0) > 1000.0  # the demonstration route's R 500 arcs at 1 m/s are untouched

"""GoStraightLine (thesis 5.2.2) with the terminal stop (5.2.4): signs in all four
directions, the speed profile and the stop worked by hand, and a closed loop with a
tiny unicycle model (written here) that converges onto the line and stops at its end."""

from math import cos, degrees, exp, hypot, pi, radians, sin

import pytest

from robocon.mcu_main.motion import OPTIONS, GoStraightLine

LOOK_AHEAD_MM = 3.0 * 10 * 180 / pi  # k in mm per radian: 3 mm per 0.1 deg = 1718.9 mm
K = 3.0  # 5.2.2: "加权系数 ... 为: 3", mm per 0.1 degree (the firmware's angle unit, Appendix D)
STOP_WITHIN_MM = 10.0  # documented in docs/TRACKING.md: a stop segment ends within 10 mm of its end


class Unicycle:
    """A differential drive: wheel speeds follow their set-points with a first-order lag
    (tau 50 ms, slower than the motor box's ~30 ms loop), integrated at 1 ms inside each
    20 ms control period; track 500 mm. Pose in mm and degrees; mileage the mean of the
    wheels' travel (what the measuring wheels report)."""

    def __init__(self, x, y, heading, tau_s=0.05, track_mm=500.0):
        self.x, self.y, self.h = x, y, heading
        self.vl = self.vr = 0.0
        self.tau, self.track, self.mileage = tau_s, track_mm, 0.0

    def run(self, left, right, period_s=0.02, sub=20):
        dt = period_s / sub
        for _ in range(sub):
            self.vl += (left - self.vl) * dt / self.tau
            self.vr += (right - self.vr) * dt / self.tau
            v, w = (self.vl + self.vr) / 2, (self.vr - self.vl) / self.track
            self.x += v * cos(radians(self.h)) * dt
            self.y += v * sin(radians(self.h)) * dt
            self.h += degrees(w * dt)
            self.mileage += v * dt

    def pose(self):
        return self.x, self.y, self.h

    def drive(self, segment, periods=2000):
        """Run ``segment`` until done, then let the wheels spin down; the (distance along the
        segment, path error) seen each period."""
        errors = []
        for _ in range(periods):
            left, right = segment.step(self.pose(), 0.02)
            errors.append((segment.along_mm, segment.path_error_mm))
            if segment.state == "done":
                break
            self.run(left, right)
        for _ in range(25):
            self.run(0, 0)
        return errors


# Lines along +x, +y, -x, -y and a diagonal, each with a point 100 mm LEFT of it (left of
# the direction of travel) worked out by hand: +x: left is +y; +y: left is -x;
# -x: left is -y; -y: left is +x; 45 deg: left is (-1, 1)/sqrt 2, and (400, 600) is
# (-400 + 600)/sqrt 2 = 141.42 mm left of the line through the origin.
LINES = {
    "+x": ((0, 0), (1000, 0), 0.0, (500, 100), 100.0),
    "+y": ((1000, 2000), (1000, 5000), 90.0, (900, 2500), 100.0),
    "-x": ((5000, -1000), (1000, -1000), 180.0, (3000, -1100), 100.0),
    "-y": ((2000, 0), (2000, -3000), -90.0, (2100, -1000), 100.0),
    "45": ((0, 0), (1000, 1000), 45.0, (400, 600), 141.42),
}


def _mirror(start, end, p):
    """The point as far right of the line as p is left of it."""
    (x0, y0), (x1, y1) = start, end
    n = hypot(x1 - x0, y1 - y0)
    ux, uy = (x1 - x0) / n, (y1 - y0) / n
    d = -(p[0] - x0) * uy + (p[1] - y0) * ux
    return p[0] + 2 * d * uy, p[1] - 2 * d * ux


@pytest.mark.parametrize("name", LINES)
def test_error_sign_left_right_towards_away_in_every_direction(name):
    start, end, beta, left_point, d = LINES[name]
    right_point = _mirror(start, end, left_point)
    # (point, heading, e by hand: d positive left, theta = alpha - beta in 0.1 deg, e = d + 3 theta;
    # 1 deg off is theta = 10)
    cases = [
        (left_point, beta, d),
        (left_point, beta + 1, d + K * 10),  # left of it and turned left: away from it
        (left_point, beta - 1, d - K * 10),  # turned right: towards it
        (right_point, beta, -d),
        (right_point, beta - 1, -d - K * 10),  # right of it, turned right: away
        (right_point, beta + 1, -d + K * 10),  # towards
    ]
    for point, heading, e in cases:
        line = GoStraightLine(start, end, 0, 1000, 0, 300, 500)
        line.step((point[0], point[1], heading))
        assert line.e == pytest.approx(e, abs=0.01)
        assert line.path_error_mm == pytest.approx(d, abs=0.01)  # as far right as left
    # the steering: left of the line, heading along it -> the left wheel faster (clockwise, back to it)
    left, right = GoStraightLine(start, end).step((*left_point, beta))
    assert left > right
    left, right = GoStraightLine(start, end).step((*right_point, beta))
    assert right > left


def test_first_step_wheel_speeds_by_hand():
    # line along +x, robot 100 mm left, heading 0: e = 100; the mean speed is the creep
    # 50 mm/s (v_start 0, nothing travelled); u = Kp e = 4 * 100 = 400, bounded by
    # max(steer_min 200, 1.0 * 50) = 200: left = 50 + 100 = 150, right = 50 - 100 = -50
    assert GoStraightLine((0, 0), (1000, 0)).step((0, 100, 0)) == (150, -50)


def test_heading_error_wraps_at_180():
    # a line along -x (beta 180), robot on it heading -179: theta = -179 - 180 = -359 -> +1 deg,
    # 10 in 0.1 deg, e = 30
    line = GoStraightLine((1000, 0), (0, 0))
    line.step((500, 0, -179.0))
    assert line.e == pytest.approx(30.0)


def test_speed_profile_by_hand():
    # v_start 0, v_max 1000, v_end 400, accel 300 mm, decel 500 mm (constant acceleration over a distance):
    # travelled 75: sqrt(0 + 1000^2 * 75/300) = 500; 125 to go: sqrt(400^2 + (1000^2 - 400^2) * 125/500)
    # = sqrt(160000 + 210000) = 608.3; mid-way: 1000. On the line heading along it e = 0: left = right.
    for along, v in ((75, 500), (1000, 1000), (1875, 608)):
        line = GoStraightLine((0, 0), (2000, 0), 0, 1000, 400, 300, 500)
        assert line.step((along, 0, 0)) == (v, v)


def test_a_profile_never_asks_for_more_than_accel_max():
    # 3 m/s from rest to rest on a 6 m line with the route's 1000 mm distances: at 2.5 m/s^2
    # (accel_max_mm_s2) each needs 3000^2 / (2 * 2500) = 1800 mm. Travelled 450: sqrt(2 a s) =
    # sqrt(5000 * 450) = 1500; 1000 mm to go (above the 500 mm stop zone): sqrt(5000 * 1000) = 2236.
    assert OPTIONS.defaults["accel_max_mm_s2"] == 2500.0
    for along, v in ((450, 1500), (3000, 3000), (5000, 2236)):
        line = GoStraightLine((0, 0), (6000, 0), 0, 3000, 0, 1000, 1000)
        assert line.step((along, 0, 0)) == (v, v)


def test_terminal_stop_closes_the_loop_on_the_distance_to_go():
    line = GoStraightLine((0, 0), (2000, 0), 1000, 1000, 0, 300, 500)
    # 300 mm to go: the profile says 1000 sqrt(300/500) = 774.6; the stop PID starts at
    # Kp * 300 = 600 and the smaller wins; 10 mm on, du = 2 (290 - 300) = -20: 580
    assert line.step((1700, 0, 0)) == (600, 600)
    assert line.step((1710, 0, 0)) == (580, 580)
    assert line.step((1990, 0, 0)) == (50, 50)  # 2 * 10 = 20 < the creep speed 50
    assert line.step((1996, 0, 0)) == (0, 0) and line.state == "done"  # within done_mm = 5
    assert line.step((1900, 0, 0)) == (0, 0)  # done stays done


def test_turns_in_place_first_when_far_off_the_line():
    # heading 90 for a line along +x: 90 > turn_first_deg 20. The turn rate ramps from 0:
    # min(180, 3 * 90, 720 * 0.02 = 14.4) = 14.4 deg/s -> difference 14.4 pi/180 * 500 = 125.7 mm/s,
    # clockwise (towards 0): left +62.8, right -62.8
    assert OPTIONS.defaults["turn_first_deg"] == 20.0
    assert GoStraightLine((0, 0), (1000, 0)).step((0, 0, 90.0)) == (63, -63)
    left, right = GoStraightLine((0, 0), (1000, 0)).step((0, 0, 19.0))  # within 20: drives off at once
    assert left + right > 0


@pytest.mark.parametrize("name", LINES)
def test_closed_loop_converges_onto_the_line_and_stops_at_its_end(name):
    """Once the PID holds e = d + k theta near 0, theta = -d / L with L = k in mm per radian
    (1719 mm), and d' = v theta makes d decay with the distance travelled, by hand
    d(s) = d0 exp(-s / L) whatever the speed: 100 mm off is 31 mm after 2 m, 10 mm after 4 m."""
    start, _, beta, _, _ = LINES[name]
    b = radians(beta)
    end = (start[0] + 4000 * cos(b), start[1] + 4000 * sin(b))
    # start 100 mm to the right of the line's start, heading along it (so the hand model holds
    # from the start: a robot turned away first swings out, and its decay starts from there)
    bot = Unicycle(start[0] + 100 * sin(b), start[1] - 100 * cos(b), beta)
    errors = bot.drive(GoStraightLine(start, end, 0, 1000, 0, 300, 1000))
    assert errors[0][1] == pytest.approx(100.0)  # it did start off the line
    for along, e in errors:
        if along > 500:  # the PID has brought e near 0
            assert e == pytest.approx(100 * exp(-along / LOOK_AHEAD_MM), abs=4.0)
    lateral = 100 * exp(-4000 / LOOK_AHEAD_MM)  # 9.8 mm
    assert hypot(bot.x - end[0], bot.y - end[1]) < hypot(lateral, STOP_WITHIN_MM)


def test_the_pid_runs_at_the_control_period_it_is_given():
    # formula 5.3's B = Kp T / Ti and C = Kp Td / T: with Kp 16, Ti 1 s, Td 0.01 s at the PWM
    # link's T = 5 ms, B = 0.08 and C = 32; at the serial link's 20 ms, B = 0.32 and C = 8
    o = {**OPTIONS.defaults, "line_kp_per_s": 16.0, "line_ti_s": 1.0, "line_td_s": 0.01}
    fast = GoStraightLine((0, 0), (1000, 0), options=o, period_s=0.005)
    slow = GoStraightLine((0, 0), (1000, 0), options=o)
    assert (fast.steer.b, fast.steer.c) == pytest.approx((0.08, 32.0))
    assert (slow.steer.b, slow.steer.c) == pytest.approx((0.32, 8.0))


@pytest.mark.parametrize("name", LINES)
@pytest.mark.parametrize("off_deg", [10.0, -10.0])
def test_a_start_10_degrees_off_the_line_swings_out_less_than_k_theta_and_converges(name, off_deg):
    """On the line's start, heading 10 deg off it (under turn_first_deg, so it drives off at
    once): e = d + k theta starts at k theta0 = 3 x 100 = 300 mm, and the PID takes |e| down,
    so the swing out (theta back through 0, where e = d) stays under 300 mm. By hand, once e is held near 0 (by 1 m along the line) d decays as
    exp(-s / 1719 mm): from under 300 mm at 1 m to under 300 exp(-3000 / 1719) = 52.3 mm at
    the 4 m line's end, where the robot stops."""
    start, _, beta, _, _ = LINES[name]
    b = radians(beta)
    end = (start[0] + 4000 * cos(b), start[1] + 4000 * sin(b))
    bot = Unicycle(start[0], start[1], beta + off_deg)
    errors = bot.drive(GoStraightLine(start, end, 0, 1000, 0, 300, 1000))
    swing = max(e for _along, e in errors)  # path_error_mm: the distance from the line
    assert 0 < swing < K * 10 * abs(off_deg)
    assert max(abs(e) for along, e in errors if along > 1000) < K * 10 * abs(off_deg)
    assert hypot(bot.x - end[0], bot.y - end[1]) < hypot(300 * exp(-3000 / LOOK_AHEAD_MM), STOP_WITHIN_MM)


def test_backward_steers_back_onto_its_line_as_a_robot_turned_round():
    """Backward(2000, 500) from (0, 0) facing +y backs along x = 0 towards -y. Knocked 50 mm to
    +x after its first step, it comes back: the virtual robot facing -y sees the line 50 mm to
    its right and GoStraightLine's decay d(s) = d0 exp(-s / 1719) holds, here backing (1.5 m:
    50 exp(-1500 / 1719) = 20.9 mm). With its wheels not swapped and negated it would diverge."""
    from robocon.mcu_main.motion import Backward

    seg = Backward(2000.0, 500.0)
    bot = Unicycle(0.0, 0.0, 90.0)
    bot.run(*seg.step(bot.pose()))
    bot.x += 50.0
    start_y = bot.y
    for _ in range(400):  # 8 s: 1.5 m at 500 mm/s takes 3
        if start_y - bot.y >= 1500.0:
            break
        left, right = seg.step(bot.pose())
        assert left < 0 and right < 0  # backing all the way
        bot.run(left, right)
    assert start_y - bot.y >= 1500.0
    assert bot.x == pytest.approx(50.0 * exp(-1500.0 / LOOK_AHEAD_MM), abs=8.0)
    assert abs(bot.h - 90.0) < 3.0  # never turned round


def test_backward_goes_no_further_than_its_limit_allows():
    from robocon.mcu_main.motion import Backward

    seg = Backward(1000.0, 500.0, limit=lambda pose, d: 300.0)
    bot = Unicycle(0.0, 0.0, 0.0)
    for _ in range(500):
        left, right = seg.step(bot.pose())
        if seg.state == "done":
            break
        bot.run(left, right)
    assert bot.x == pytest.approx(-300.0, abs=STOP_WITHIN_MM)


def test_p2p_forward_runs_from_where_the_robot_is():
    from robocon.mcu_main.motion import P2PForward

    seg = P2PForward(800.0, (2000.0, 1000.0))
    bot = Unicycle(1000.0, 0.0, 45.0)
    for _ in range(500):
        left, right = seg.step(bot.pose())
        if seg.state == "done":
            break
        bot.run(left, right)
    assert hypot(bot.x - 2000.0, bot.y - 1000.0) < STOP_WITHIN_MM

"""Trajectory tracking of thesis chapter 5: GoStraightLine (5.2.2), GoArc (5.2.3), the
terminal stop (5.2.4) and TurnAngle, the turn in place of Appendix D.

Each class is what the C function of its name computes once a control period
(6.5: "走直线函数, 输入为起始点, 终止点, 输出电机差速"): build it with its segment,
call ``step(pose)`` every 20 ms (5.3) with the FLS pose (x mm, y mm, heading deg) and
send the (left, right) wheel speeds (int, mm/s) it returns. ``route.py`` strings
them together (5.3 joins) and watches for a stall. Options: ``OPTIONS`` below.

Angles are from the x axis, counter-clockwise positive (the FLS convention, 4.2.2).

Straight line (5.2.2). alpha the robot heading, beta the line direction,
theta = alpha - beta (5.4) wrapped to +-180, and

    d = -(x - x0) sin(beta) + (y - y0) cos(beta)     (distance across the line, positive LEFT)
    e = d + k * theta,  k = 3 mm per 0.1 degree ("found by test")      (5.6)

The firmware's angles are in 0.1 degree (Appendix D: ``TurnAngle(TURN_ANGLE(-900,
robotState.CurrentAngle), 100)`` is the quarter turn before ``P2PForward``), so theta
enters e in those units: k = 3 is 30 mm per degree, a look-ahead of 30 x 57.3 = 1719 mm
("在 δ 时间内角度偏差引起的位置偏差": the distance an angle error carries the robot
sideways in the time delta). Read as 3 mm per degree (172 mm) the line loop rings and
diverges at 2 m/s behind the 20 ms period (docs/TRACKING.md, "k and its units").

The thesis prints (5.5) d = (x - x0) cos(beta) - (y - y0) sin(beta), "left negative".
For beta = 0 that is the distance along the line, not across it; for any other beta
it is neither (it is the component along -beta, the line's direction mirrored in the
x axis), so it cannot be the thesis's lateral error in its own convention. And with
left negative the sum d + k*theta would fight itself: a robot left of the line and
turned towards it would be told to turn further. The thesis says k*theta "contains
a derivative sense" (5.6): for a robot at speed v, d' = v sin(theta), so theta must
count positive where d grows, which with theta = alpha - beta is d positive left.
We keep e = d + k*theta with that d (docs/TRACKING.md, docs/FIDELITY.md).

Worked example: line (0, 0) -> (1000, 0), robot at (500, 100) heading 1 deg:
d = +100 (left), theta = +10 (0.1 deg: turned left, away), e = 100 + 3 * 10 = 130 > 0,
and e > 0 turns the robot clockwise (left wheel faster): back towards the line. At the
same point heading -3.33 deg, e = 0: it is already closing in as fast as k asks.

Arc (5.2.3). dR = distance to the centre - radius, dtheta = tangent heading at the
robot's position - heading (wrapped). For a left (counter-clockwise, delta > 0) arc
e = dR + k * dtheta (5.7); for a right arc dR changes sign (e = -dR + k * dtheta), by
the same derivative argument (dR' = s v sin(dtheta), s = +1 left, -1 right). e > 0
turns the robot counter-clockwise. The wheel-speed difference is the feed-forward
v * track / R, ramped up over the first and down over the last ``arc_ramp_deg`` of
the arc ("逐渐增大两轮的差速 ... 减小两轮的差速"), plus the PID's correction.
"""

from math import atan2, cos, degrees, hypot, radians, sin, sqrt

from robocon.angles import heading_deg, wrap180
from robocon.mcu_main.motor_link import SERIAL_PERIOD_S
from robocon.mcu_main.pid import INT16_MAX, Pid
from robocon.settings import Above, Section, at_least

#: The firmware's unit of angle in tracking, per degree: 0.1 deg (Appendix D's TurnAngle(-900)).
ANGLE_UNITS_PER_DEG = 10.0

#: The drive track a segment steers with when its options carry none (``drive_track_mm``):
#: the unit tests' unicycle. A match's comes from the main board's ROM (sim/rom.py "chassis":
#: the world's nominal chassis, as the team measured theirs).
DRIVE_TRACK_MM = 500.0


def _track(o: dict) -> float:
    return o.get("drive_track_mm", DRIVE_TRACK_MM)

OPTIONS = Section("", {
    "k_theta": (3.0, "mm/(0.1 deg)", "5.2.2: k = 3, found by test, on the firmware's angles in 0.1 deg "
                                     "(Appendix D: TurnAngle(-900) is a quarter turn): 30 mm per degree",
                                     at_least(0.0)),
    "line_kp_per_s": (4.0, "1/s", "ours: 5.2.2 line PID Kp, mm/s of wheel difference per mm of e (docs/TRACKING.md, Gains)",
                      at_least(0.0)),
    "line_ti_s": (0.0, "s", "ours: 5.2.2 line PID Ti, 0 = none (an integral leaves a tail of seconds)", at_least(0.0)),
    "line_td_s": (0.0, "s", "ours: 5.2.2 line PID Td (a D on e, which holds k*theta, destabilises)", at_least(0.0)),
    "arc_kp_per_s": (4.0, "1/s", "ours: 5.2.3 arc PID Kp (docs/TRACKING.md, Gains)", at_least(0.0)),
    "arc_ti_s": (0.0, "s", "ours: 5.2.3 arc PID Ti, 0 = none", at_least(0.0)),
    "arc_td_s": (0.0, "s", "ours: 5.2.3 arc PID Td", at_least(0.0)),
    "steer_ratio": (1.0, "", "ours: PIDControl's MotorSpeed bound, |left - right| <= ratio * mean speed", Above(0.0)),
    "steer_min_mm_s": (200.0, "mm/s", "ours: the least bound of the wheel difference (steering at low speed)",
                       at_least(0.0)),
    "steer_max_mm_s": (3000.0, "mm/s", "ours: the PID accumulator's clamp (anti-windup), the drive's top speed",
                       Above(0.0)),
    "v_creep_mm_s": (50.0, "mm/s", "ours: least mean speed while a segment has distance to go", Above(0.0)),
    "accel_mm": (300.0, "mm", "5.2.2 acceleration distance, when a segment gives none", at_least(0.0)),
    "decel_mm": (500.0, "mm", "5.2.2 deceleration distance, when a segment gives none", at_least(0.0)),
    "accel_max_mm_s2": (2500.0, "mm/s^2", "ours: the most a segment's speed profile speeds up or slows down; "
                                          "shorter distances are lengthened to it (a route run faster than "
                                          "planned, Table 4.4's 3 m/s, would otherwise brake harder than the "
                                          "drive can: the boxes' current limit over the chassis mass, "
                                          "world.motor_box.f_max_n, less the steering's share)", Above(0.0)),
    "stop_zone_mm": (500.0, "mm", "5.2.4: closed-loop stop from about 500 mm before the end", at_least(0.0)),
    "stop_kp_per_s": (2.0, "1/s", "ours: 5.2.4 mean-speed PID Kp, mm/s per mm to go", at_least(0.0)),
    "stop_ti_s": (0.0, "s", "ours: 5.2.4 Ti, 0 = none (an integral overshoots the end point)", at_least(0.0)),
    "done_mm": (5.0, "mm", "ours: a stop segment is done this close to its end", at_least(0.0)),
    "turn_first_deg": (20.0, "deg", "5.2.2: turn in place first when this far off the path's direction", at_least(0.0)),
    "turn_done_deg": (2.0, "deg", "ours: a turn in place is done this close to its heading", at_least(0.0)),
    "turn_gain_per_s": (3.0, "1/s", "ours: turn rate per degree of heading still to turn", at_least(0.0)),
    "turn_accel_deg_s2": (720.0, "deg/s^2", "ours: ramp of the turn rate", Above(0.0)),
    "turn_creep_deg_s": (10.0, "deg/s", "ours: least turn rate while turning", Above(0.0)),
    "turn_rate_deg_s": (180.0, "deg/s", "ours: turn rate of a turn-first", Above(0.0)),
    "arc_ramp_deg": (10.0, "deg", "5.2.3: ramp of the feed-forward difference at an arc's ends", at_least(0.0)),
    "arc_lateral_max_mm_s2": (3500.0, "mm/s^2", "ours: an arc's speed is at most sqrt(this x R), and so is the "
                                                "speed a segment hands over to an arc: the driven wheels' grip "
                                                "sideways (world.chassis.drive_load_share x mu_kinetic x g, the "
                                                "castor gives none) before the chassis slides wide, less a margin "
                                                "for the steering", Above(0.0)),
})



class TurnAngle:
    """Turn in place to ``heading_deg`` (Appendix D ``TurnAngle(angle, speed)``; the
    rate ramps up, then falls with the angle still to turn)."""

    kind = "turn"

    def __init__(self, heading_deg: float, rate_deg_s: float, options: dict | None = None):
        self.o = options or OPTIONS.defaults
        self.track = _track(self.o)
        self.heading = heading_deg
        self.rate = rate_deg_s
        self.rate_now = 0.0
        self.state = "running"
        self.v_end = 0.0
        self.e = self.remaining_mm = self.path_error_mm = 0.0
        self.at = None  # the point it turns on: its planned path

    def step(self, pose, period_s: float = 0.02) -> tuple[int, int]:
        o = self.o
        x, y, heading = pose
        if self.at is None:
            self.at = (x, y)
        self.path_error_mm = hypot(x - self.at[0], y - self.at[1])
        self.e = err = wrap180(self.heading - heading)
        if self.state == "done" or abs(err) <= o["turn_done_deg"]:
            self.state = "done"
            return 0, 0
        self.rate_now = min(self.rate, o["turn_gain_per_s"] * abs(err), self.rate_now + o["turn_accel_deg_s2"] * period_s)
        self.rate_now = max(self.rate_now, o["turn_creep_deg_s"])
        diff = radians(self.rate_now) * self.track  # right - left, mm/s
        if err < 0:
            diff = -diff
        return round(-diff / 2), round(diff / 2)


class _Track:
    """What GoStraightLine and GoArc share: turn-first, the speed profile of the segment
    (start, maximum, end speed; acceleration and deceleration distances), the terminal
    stop of 5.2.4 and the wheel speeds. A subclass's ``measure`` sets e, along_mm,
    remaining_mm, path_error_mm and returns the path's heading at the robot (deg)."""

    def __init__(self, v_start, v_max, v_end, accel_mm, decel_mm, gains, options, period_s):
        o = self.o = options or OPTIONS.defaults
        self.track = _track(o)
        self.v_start, self.v_max, self.v_end = float(v_start), float(v_max), float(v_end)
        # the distances, lengthened where they would ask for more than accel_max_mm_s2
        two_a = 2.0 * o["accel_max_mm_s2"]
        vs, vm, ve = self.v_start, self.v_max, self.v_end
        self.accel_mm = max(o["accel_mm"] if accel_mm is None else accel_mm, (vm * vm - vs * vs) / two_a)
        self.decel_mm = max(o["decel_mm"] if decel_mm is None else decel_mm, (vm * vm - ve * ve) / two_a)
        kp, ti, td = (o[f"{gains}_{k}"] for k in ("kp_per_s", "ti_s", "td_s"))
        self.steer = Pid(kp, ti, td, o["steer_ratio"], o["steer_min_mm_s"], o["steer_max_mm_s"], period_s=period_s)
        self.stop = Pid(o["stop_kp_per_s"], o["stop_ti_s"], 0.0, 1.0, 0.0, INT16_MAX, period_s=period_s)  # <= v_max
        self.stopping = False
        self.along0 = None  # where along the segment the robot began it (profile)
        self.turn = None  # the turn in place first, if any
        self.started = False
        self.state = "running"
        self.v = 0.0  # mean speed set-point, mm/s
        self.e = self.along_mm = self.remaining_mm = self.path_error_mm = 0.0

    def profile(self) -> float:
        """Mean speed of the trapezoid at the robot's place (constant acceleration over the distances),
        the acceleration counted from where the robot began the segment (a robot behind a line's
        start, as after ErrorProcess's Backward, speeds up from there, not from the start)."""
        vs, vm, ve = self.v_start, self.v_max, self.v_end
        if self.along0 is None:
            self.along0 = min(0.0, self.along_mm)
        s, r = max(0.0, self.along_mm - self.along0), max(0.0, self.remaining_mm)
        up = sqrt(vs * vs + (vm * vm - vs * vs) * min(1.0, s / self.accel_mm)) if self.accel_mm > 0 else vm
        down = sqrt(ve * ve + (vm * vm - ve * ve) * min(1.0, r / self.decel_mm)) if self.decel_mm > 0 else vm
        return max(self.o["v_creep_mm_s"], min(up, down, vm))

    def step(self, pose, period_s: float = 0.02) -> tuple[int, int]:
        o = self.o
        x, y, heading = pose
        path_heading = self.measure(x, y, heading)
        if self.state == "done":
            return 0, 0
        if not self.started:  # 5.2.2: "选择是否需要首先原地转过一定的角度"
            self.started = True
            if abs(wrap180(path_heading - heading)) > o["turn_first_deg"]:
                self.turn = TurnAngle(path_heading, o["turn_rate_deg_s"], o)
        if self.turn is not None and self.turn.state != "done":
            self.turn.heading = path_heading
            wheels = self.turn.step(pose, period_s)
            if self.turn.state != "done":
                return wheels
        r = self.remaining_mm
        if r <= (o["done_mm"] if self.v_end == 0 else 0.0):
            self.state = "done"
            return 0, 0
        v = self.profile()
        if self.v_end == 0 and r < o["stop_zone_mm"]:  # 5.2.4: the mean speed closed-loop too
            if not self.stopping:
                self.stopping = True
                self.stop.reset(u=o["stop_kp_per_s"] * r, e=r)  # the loop's own speed for r: no jump
            v = max(o["v_creep_mm_s"], min(v, self.stop.PIDControl(r, round(self.v_max))))
        self.v = v
        return self.wheels(v)


class GoStraightLine(_Track):
    """``int32 GoStraightLine(struct CPoint startPoint, struct CPoint endPoint)`` (5.2.2)."""

    kind = "line"

    def __init__(self, startPoint, endPoint, v_start_mm_s=0.0, v_max_mm_s=1000.0, v_end_mm_s=0.0,
                 accel_mm=None, decel_mm=None, options=None, period_s=SERIAL_PERIOD_S):
        super().__init__(v_start_mm_s, v_max_mm_s, v_end_mm_s, accel_mm, decel_mm, "line", options, period_s)
        (self.x0, self.y0), (x1, y1) = startPoint, endPoint
        self.length = hypot(x1 - self.x0, y1 - self.y0)
        self.beta = heading_deg(startPoint, endPoint)

    def measure(self, x, y, alpha):
        b = radians(self.beta)
        dx, dy = x - self.x0, y - self.y0
        self.along_mm = dx * cos(b) + dy * sin(b)
        d = -dx * sin(b) + dy * cos(b)  # positive left (module docstring)
        theta = wrap180(alpha - self.beta) * ANGLE_UNITS_PER_DEG  # (5.4), in 0.1 deg
        self.e = d + self.o["k_theta"] * theta  # (5.6)
        self.remaining_mm = self.length - self.along_mm
        self.path_error_mm = abs(d)  # distance from the planned path (before the start: the join's)
        return self.beta

    def wheels(self, v):
        u = self.steer.PIDControl(self.e, round(v))  # e > 0: turn clockwise
        return round(v + u / 2), round(v - u / 2)


def ArcSpeedLimit(radius_mm: float, options=None) -> float:
    """The most an arc of this radius is driven at (mm/s): sqrt(arc_lateral_max_mm_s2 x R)."""
    o = options or OPTIONS.defaults
    return sqrt(o["arc_lateral_max_mm_s2"] * abs(radius_mm))


class GoArc(_Track):
    """``int32 GoArc(struct CPoint startPoint, struct CPoint endPoint, struct CPoint arcCentre,
    int32 deltaDegAngle, int32 arcRadius)`` (5.2.3); deltaDegAngle > 0 turns left. Its speeds
    are held under ``ArcSpeedLimit``."""

    kind = "arc"

    def __init__(self, startPoint, endPoint, arcCentre, deltaDegAngle, arcRadius, v_start_mm_s=0.0,
                 v_max_mm_s=1000.0, v_end_mm_s=0.0, accel_mm=None, decel_mm=None, options=None,
                 period_s=SERIAL_PERIOD_S):
        limit = ArcSpeedLimit(arcRadius, options)
        v_start_mm_s, v_max_mm_s, v_end_mm_s = (min(v, limit) for v in (v_start_mm_s, v_max_mm_s, v_end_mm_s))
        super().__init__(v_start_mm_s, v_max_mm_s, v_end_mm_s, accel_mm, decel_mm, "arc", options, period_s)
        self.cx, self.cy = arcCentre
        self.delta, self.radius = float(deltaDegAngle), float(arcRadius)
        self.s = 1.0 if self.delta > 0 else -1.0
        self.x0, self.y0 = startPoint
        self.phi = degrees(atan2(startPoint[1] - self.cy, startPoint[0] - self.cx))
        self.heading_start = wrap180(self.phi + self.s * 90.0)
        self.swept = 0.0  # degrees turned about the centre so far, along delta's direction

    def measure(self, x, y, alpha):
        phi = degrees(atan2(y - self.cy, x - self.cx))
        self.swept += self.s * wrap180(phi - self.phi)
        self.phi = phi
        k = self.o["k_theta"] * ANGLE_UNITS_PER_DEG  # mm per degree
        self.along_mm = radians(self.swept) * self.radius
        self.remaining_mm = radians(abs(self.delta) - self.swept) * self.radius
        if self.swept < 0:  # not yet at the start (a join hands over early): follow the start tangent
            b = self.heading_start
            br = radians(b)
            d = -(x - self.x0) * sin(br) + (y - self.y0) * cos(br)  # positive left, as for a line
            self.e = -(d + k * wrap180(alpha - b))  # the line's e, turned to the arc's sign
            self.path_error_mm = abs(d)
            return b
        d_r = hypot(x - self.cx, y - self.cy) - self.radius
        tangent = phi + self.s * 90.0
        d_theta = wrap180(tangent - alpha)
        self.e = self.s * d_r + k * d_theta  # (5.7), e > 0: turn left
        self.path_error_mm = abs(d_r)
        return tangent

    def wheels(self, v):
        ramp_deg = self.o["arc_ramp_deg"]
        to_go = abs(self.delta) - self.swept
        ramp = max(0.0, min(1.0, self.swept / ramp_deg, to_go / ramp_deg)) if ramp_deg > 0 else 1.0
        u = self.steer.PIDControl(self.e, round(v))
        diff = self.s * ramp * v * self.track / self.radius + u  # right - left
        return round(v - diff / 2), round(v + diff / 2)



class _FromHere:
    """A segment that starts where the robot is when it starts (Appendix D's motions take
    ``robotState.CurrentPoint``): ``build(pose)`` makes the segment at the first step."""

    def __init__(self):
        self.seg = None
        self.state = "running"
        self.v_end = 0.0
        self.e = self.remaining_mm = self.path_error_mm = 0.0  # the segment's, from the first step

    def step(self, pose, period_s: float = 0.02) -> tuple[int, int]:
        if self.seg is None:
            self.seg = self.build(pose)
        wheels = self.drive(pose, period_s)
        s = self.seg
        self.state, self.e, self.remaining_mm, self.path_error_mm = s.state, s.e, s.remaining_mm, s.path_error_mm
        return wheels

    def drive(self, pose, period_s):
        return self.seg.step(pose, period_s)


class P2PForward(_FromHere):
    """Appendix D ``P2PForward(speed, robotState.CurrentPoint, target)``: a straight line
    from where the robot is to ``target`` at ``speed`` mm/s, stopping there."""

    kind = "line"

    def __init__(self, speed_mm_s: float, target, options=None, period_s=SERIAL_PERIOD_S):
        super().__init__()
        self.args = (speed_mm_s, tuple(target), options, period_s)

    def build(self, pose):
        speed, target, options, period_s = self.args
        return GoStraightLine(pose[:2], target, 0.0, speed, 0.0, options=options, period_s=period_s)


class Backward(_FromHere):
    """Appendix D ``Backward(distance, speed, robotState.CurrentAngle, task)`` (our reading of
    its arguments, docs/TASKS.md): straight back along the heading it starts with,
    ``distance_mm`` at ``speed_mm_s``, stopping there. Steered as GoStraightLine steers a robot
    turned round: the same errors with the heading reversed, and the wheels' roles swapped
    (a robot backing is a robot driving forward with its left and right exchanged)."""

    kind = "back"

    def __init__(self, distance_mm: float, speed_mm_s: float, options=None, period_s=SERIAL_PERIOD_S, limit=None):
        """``limit(pose, distance)``: how far the robot may back from ``pose`` (the planner's map)."""
        super().__init__()
        self.args = (distance_mm, speed_mm_s, options, period_s)
        self.limit = limit

    def build(self, pose):
        distance, speed, options, period_s = self.args
        if self.limit is not None:
            distance = self.limit(pose, distance)
        x, y, heading = pose
        b = radians(heading + 180.0)
        o = {**(options or OPTIONS.defaults), "turn_first_deg": 180.0}  # never turn round to back up
        # at its speed at once, as a C loop setting both wheels back would (the boxes' current limit
        # makes the ramp): a robot pressed against what stopped it gets clear in the first periods
        return GoStraightLine((x, y), (x + distance * cos(b), y + distance * sin(b)), speed, speed, 0.0,
                              accel_mm=0.0, options=o, period_s=period_s)

    def drive(self, pose, period_s):
        x, y, heading = pose
        left, right = self.seg.step((x, y, wrap180(heading + 180.0)), period_s)
        return -right, -left

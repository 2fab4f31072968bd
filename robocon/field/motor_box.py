"""A drive motor control box: speed loop or PWM on a 24 V DC motor (thesis 5.2.1, 5.3).

Units at the wheel rim: speed in mm/s, force in N. The DC motor is "a second-order
inertia link with a very small lag" (5.2.1): the rim inertia (the chassis it pushes
and the reflected rotor) is one order, the electrical lag ``tau_e`` the other.

Set-point modes (thesis 5.3):
  "speed"  the box's own PI speed loop tracks a rim speed set-point (mm/s); the
           serial-command mode of the first robot.
  "duty"   the set-point is a PWM duty (-1..1) applied as duty * 24 V; the later
           5 ms PWM mode.
Both end in a terminal voltage; the motor gives F = F_stall * (u/U - v/v_noload),
limited by the box's current limit ``f_max`` (the acceleration limit). A blocked
wheel (v = 0) therefore gets exactly ``f_max``: the box keeps pushing, the wheel stays.
"""

from math import exp

from robocon.settings import Above, Section, at_least

#: Defaults, all assumed but the supply (the thesis gives only 24 V and the 3 m/s top
#: speed of Table 4.4); see docs/FIELD.md "Motor boxes".
SECTION = Section("world.motor_box", {
    "supply_v": (24.0, "V", "thesis 2.3.2: 24 V Li battery, 24 V motor boxes", Above(0.0)),
    "v_noload_mm_s": (4000.0, "mm/s", "assumed: rim speed at 24 V with no load, above the 3 m/s of Table 4.4",
                      Above(0.0)),
    "f_stall_n": (400.0, "N", "assumed: rim force at 24 V with the wheel held, before the current limit", Above(0.0)),
    "f_max_n": (60.0, "N", "assumed: the box's current limit at the rim, ~4 m/s^2 for the 30 kg chassis", Above(0.0)),
    "tau_e_s": (0.002, "s", "assumed: the electrical lag, 'very small' (5.2.1: second-order inertia with a small lag)",
                Above(0.0)),
    "kp_v_per_mm_s": (0.03, "V/(mm/s)", "assumed: P gain of the box's speed loop (~30 ms closed loop)", Above(0.0)),
    "ti_s": (0.05, "s", "assumed: integral time of the box's speed loop", at_least(0.0)),
})
MOTOR_BOX_DEFAULTS = SECTION.defaults


class MotorBox:
    """One box. ``force(v_rim)`` advances it a physics step and returns the rim force."""

    __slots__ = ("mode", "setpoint", "_integ", "_f", "_u_max", "_k_u", "_k_v", "_f_max", "_a_e", "_kp", "_ki_dt")

    def __init__(self, params: dict, dt: float):
        p = params
        self.mode = "speed"
        self.setpoint = 0.0
        self._integ = 0.0
        self._f = 0.0
        self._u_max = p["supply_v"]
        self._k_u = p["f_stall_n"] / p["supply_v"]
        self._k_v = p["f_stall_n"] / p["v_noload_mm_s"]
        self._f_max = p["f_max_n"]
        # exact first-order lag over one step
        self._a_e = 1.0 - exp(-dt / p["tau_e_s"])
        self._kp = p["kp_v_per_mm_s"]
        self._ki_dt = p["kp_v_per_mm_s"] * dt / p["ti_s"]

    def command_speed(self, mm_s: float) -> None:
        if self.mode != "speed":
            self._integ = 0.0
        self.mode = "speed"
        self.setpoint = mm_s

    def command_duty(self, duty: float) -> None:
        self.mode = "duty"
        self.setpoint = -1.0 if duty < -1.0 else 1.0 if duty > 1.0 else duty

    def force(self, v_rim: float) -> float:
        u_max = self._u_max
        if self.mode == "speed":
            e = self.setpoint - v_rim
            u = self._kp * e + self._integ + self._ki_dt * e
            if u > u_max:
                u = u_max
            elif u < -u_max:
                u = -u_max
            else:
                self._integ += self._ki_dt * e  # integrate only when not saturated (anti-windup)
        else:
            u = self.setpoint * u_max
        f = self._k_u * u - self._k_v * v_rim
        fm = self._f_max
        if f > fm:
            f = fm
        elif f < -fm:
            f = -fm
        self._f += self._a_e * (f - self._f)
        return self._f

"""FLS dead reckoning on the main board: formulas (4.5) and (4.6) of thesis 4.2.2.

Each navigation frame brings the gyro angle and the two measuring wheels'
mileage. With ``delta_len`` the change of the mean mileage since the previous
frame and the angle taken as exact (4.2.2),

    x' = x + delta_len * cos((last_angle + rob_angle) / 2)      (4.5)
    y' = y + delta_len * sin((last_angle + rob_angle) / 2)      (4.6)

Angles from the x axis, counter-clockwise positive; the gyro angle is relative
to the heading the robot had when the gyro board zeroed, i.e. the start heading.
"""

from math import cos, radians, sin

from robocon.protocols import nav_frame


class Fls:
    def __init__(self, x_mm: float, y_mm: float, heading_deg: float):
        self.x = float(x_mm)
        self.y = float(y_mm)
        self.heading0 = float(heading_deg)
        self.rob_angle = self.heading0
        self.last_angle = self.heading0
        self.last_len = None
        self.updates = 0

    def update(self, angle: int, mileage_left: int, mileage_right: int) -> None:
        """One navigation frame, in the frame's units (0.001 deg, 0.01 mm)."""
        rob_angle = self.heading0 + angle * nav_frame.ANGLE_UNIT_DEG
        length = (mileage_left + mileage_right) * (nav_frame.MILEAGE_UNIT_MM / 2)
        if self.last_len is not None:
            delta_len = length - self.last_len
            mid = radians((self.last_angle + rob_angle) / 2)
            self.x += delta_len * cos(mid)
            self.y += delta_len * sin(mid)
            self.updates += 1
        self.last_len = length
        self.last_angle = rob_angle
        self.rob_angle = rob_angle

    def pose(self) -> tuple[float, float, float]:
        return self.x, self.y, self.rob_angle

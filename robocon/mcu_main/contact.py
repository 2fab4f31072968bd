"""Correcting the FLS where the robot touches a pillar (thesis 4.2.2).

"The correction determines the distance between the robot and the pillar's centre
exactly, but not the robot's angle": the angle is the gyro's (taken as exact), and
the touch gives the position along the pillar face's normal. With h the heading and
``reach`` the switch tip's distance ahead of the rotation centre (the body's front
plus the lever, ROM ``contact``), the tip at the first closure lies on the pillar's
outline:

- a square bridge pillar: the face nearest the tip's estimated position; a face
  normal to x gives x = face_x - reach * cos(h), one normal to y gives
  y = face_y - reach * sin(h); the coordinate along the face keeps its estimate;
- a round pillar: the tip is on the circle, on the line from the centre to the
  estimated tip: the robot is put ``radius`` from the centre along that line, less
  the reach along the heading.

A touch whose estimated tip is farther than ``contact_tolerance_mm`` from every pillar in ROM
is not a pillar (another robot, the fence) and corrects nothing. The switch is
polled once per control period: while the robot presses, it stays closed, and only
the first period of a closure corrects.
"""

from math import cos, hypot, radians, sin

from robocon.settings import Section, at_least

OPTIONS = Section("", {
    "contact_correction": (True, "", "4.2.2: the FLS corrected at a touch of a bridge pillar"),
    "contact_tolerance_mm": (150.0, "mm",
                             "our choice: well above the FLS's drift between corrections (tens of mm, Table 4.5), "
                             "well below the 1.5 m between bridge pillars; a touch farther from every pillar "
                             "is not one", at_least(0.0)),
})


class PillarCorrection:
    def __init__(self, pillars: list, reach_mm: float, tolerance_mm: float):
        self.pillars = pillars  # ROM: {"shape": "rect", "center", "size"} or {"shape": "circle", "center", "radius"}
        self.reach = reach_mm
        self.tolerance = tolerance_mm
        self.pressed = False
        self.corrections = 0
        self.refused = 0

    def poll(self, fls, level: int) -> bool:
        """The switch's level this period; corrects ``fls`` on a new closure near a pillar."""
        new = level and not self.pressed
        self.pressed = bool(level)
        if not new:
            return False
        h = radians(fls.rob_angle)
        c, s = cos(h), sin(h)
        tx, ty = fls.x + self.reach * c, fls.y + self.reach * s
        best = min(((self._distance(p, tx, ty), p) for p in self.pillars), default=None, key=lambda d: d[0])
        if best is None or best[0] > self.tolerance:
            self.refused += 1
            return False
        p = best[1]
        cx, cy = p["center"]
        if p["shape"] == "circle":
            d = hypot(tx - cx, ty - cy) or 1.0
            tx, ty = cx + p["radius"] * (tx - cx) / d, cy + p["radius"] * (ty - cy) / d
            fls.x, fls.y = tx - self.reach * c, ty - self.reach * s
        else:
            w, hh = p["size"][0] / 2, p["size"][1] / 2
            faces = [(abs(tx - (cx - w)), "x", cx - w), (abs(tx - (cx + w)), "x", cx + w),
                     (abs(ty - (cy - hh)), "y", cy - hh), (abs(ty - (cy + hh)), "y", cy + hh)]
            _, axis, at = min(faces)
            if axis == "x":
                fls.x = at - self.reach * c
            else:
                fls.y = at - self.reach * s
        self.corrections += 1
        return True

    @staticmethod
    def _distance(p: dict, x: float, y: float) -> float:
        """Distance from (x, y) to the pillar's outline (0 inside)."""
        cx, cy = p["center"]
        if p["shape"] == "circle":
            return max(hypot(x - cx, y - cy) - p["radius"], 0.0)
        dx = max(abs(x - cx) - p["size"][0] / 2, 0.0)
        dy = max(abs(y - cy) - p["size"][1] / 2, 0.0)
        return hypot(dx, dy)

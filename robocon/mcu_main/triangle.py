"""The triangle update of thesis 4.3.5, and the build option that picks the line update.

Three sensors at the corners of an equilateral triangle (1 front, 2 left wheel, 3 right
wheel). The heading, normalised to [0, 360), picks one of twelve 30-degree sectors;
in each, the edge of the triangle at the smallest angle to a horizontal line
(``horizontalTable``) and to a vertical one (``verticalTable``) are the two pairs of
sensors that must both be on for "on a horizontal (vertical) line"; if either is off,
not (4.3.5: "只要两个传感器中有一个不在线，则认为不在线"). The sensors weigh 1, 2, 4, so
the state of the three is a number 0..7; ``horizontalNodTable``/``verticalNodTable`` are
the tables' pairs as weights and ``edgeTable`` maps a state back to its edge (300: none,
123: all three). All three on is a crossing: on a single 30 mm line at most two can be
(4.3.5, the side's lower limit sqrt(3)/2 L >= D), and in every sector the horizontal and
the vertical pair together are all three sensors.

On a horizontal line Y goes to the nearest horizontal line, on a vertical one X to the
nearest vertical line, at a crossing both (4.3.5). The check runs at each change of the
sensors' state (each edge, in the order they came), so an update happens when the
second sensor of a pair enters: Table 4.3 (``ENTRY_ORDER``) lists, for a robot advancing
in each sector, which sensor of the pair enters first. An update needs the nearest line
within ``triangle_tolerance_mm``: 250, half the spacing, so it never refuses, and an
estimate off by more snaps to the neighbouring line (4.3.5: "容错量可以达到 250mm").

As printed, the robot's own coordinate (the rotation centre) is put on the line
(``triangle_snap = "centre"``). ``"edge"`` (ours) puts the midpoint of the pair that is
on the line there and moves the centre with it, as 4.3.4's voting sensors are mapped to
the rotation centre; at a crossing the triangle's centroid goes onto the crossing.
"""

from math import cos, fmod, radians, sin

from robocon.mcu_main.fibre_inputs import NearestLine
from robocon.settings import Section, at_least

OPTIONS = Section("", {
    "localisation": ("triangle", "", "4.3.5 triangle update; 4.3.4 single basis (one sensor); its three-sensor "
                     "voting variant; none: FLS alone (Table 4.5)", ("triangle", "single", "single_vote", "none")),
    "triangle_tolerance_mm": (250.0, "mm", "4.3.5 容错量 250 mm: an update needs the nearest line this close",
                              at_least(0.0)),
    "triangle_snap": ("centre", "", "4.3.5 as printed: the rotation centre onto the line; edge (ours): the "
                      "on-line pair's midpoint onto it", ("centre", "edge")),
})

# 4.3.5, as printed (sensor numbers 1-based, sector index 0..11)
horizontalTable = (12, 12, 23, 23, 13, 13, 12, 12, 23, 23, 13, 13)
verticalTable = (23, 13, 13, 12, 12, 23, 23, 13, 13, 12, 12, 23)
horizontalNodTable = (3, 3, 6, 6, 5, 5, 3, 3, 6, 6, 5, 5)
verticalNodTable = (6, 5, 5, 3, 3, 6, 6, 5, 5, 3, 3, 6)
edgeTable = (300, 300, 300, 12, 300, 13, 23, 123)
SENSOR_WEIGHT = (1, 2, 4)
NO_EDGE, ALL_THREE = 300, 123
# Table 4.3: per sector, the order in which the sensors of the pair enter (horizontal, vertical)
ENTRY_ORDER = (((2, 1), (3, 2)), ((1, 2), (1, 3)), ((2, 3), (3, 1)), ((3, 2), (2, 1)),
               ((1, 3), (1, 2)), ((3, 1), (2, 3)), ((2, 1), (3, 2)), ((1, 2), (1, 3)),
               ((2, 3), (3, 1)), ((3, 2), (2, 1)), ((1, 3), (1, 2)), ((3, 1), (2, 3)))
HORIZONTAL, VERTICAL, CROSSING = "horizontal", "vertical", "crossing"


def Sector(heading_deg: float) -> int:
    """The heading normalised to [0, 360), in 30-degree sectors 0..11."""
    a = fmod(heading_deg, 360.0)
    if a < 0.0:
        a += 360.0
    return min(int(a // 30.0), 11)  # a -0.0000001 normalises to 360.0 in floating point


def Classify(state: int, sector: int):
    """What the sensors' state (weights 1/2/4 of those on) means in this sector."""
    if edgeTable[state] == ALL_THREE:
        return CROSSING
    if state == horizontalNodTable[sector]:  # edgeTable[state] == horizontalTable[sector]
        return HORIZONTAL
    if state == verticalNodTable[sector]:
        return VERTICAL
    return None


class TriangleUpdate:
    """Call ``Update(fls, edges)`` on every navigation frame, after the FLS step, with the
    fibre edges queued since the last frame (``FibreInputs.Take()``)."""

    def __init__(self, rom: dict, options: dict | None = None):
        opt = OPTIONS.resolve(options)
        self.xs = sorted(rom["lines"]["x"])  # vertical lines
        self.ys = sorted(rom["lines"]["y"])  # horizontal lines
        self.tolerance = opt["triangle_tolerance_mm"]
        self.at_edge = opt["triangle_snap"] == "edge"
        self.offsets = [tuple(p) for p in rom["fibre"]["sensors_mm"]]
        self.centroid = tuple(rom["fibre"]["centroid_mm"])
        self.state = 0
        self.counts = {HORIZONTAL: 0, VERTICAL: 0, CROSSING: 0, "refused": 0}

    def Update(self, fls, edges) -> None:
        for _ticks, sensor, level in edges:
            self.Edge(fls, sensor, level)

    def Edge(self, fls, sensor: int, level: int) -> None:
        bit = SENSOR_WEIGHT[sensor]
        state = self.state | bit if level else self.state & ~bit
        if state == self.state:
            return
        self.state = state
        kind = Classify(state, Sector(fls.rob_angle))
        if kind is not None:
            self.counts[kind] += 1
            self.Snap(fls, kind, state)

    def _Point(self, fls, state: int):
        """World offset from the rotation centre of the point that goes onto the line."""
        if not self.at_edge:
            return 0.0, 0.0
        if state == 7:
            bx, by = self.centroid
        else:
            on = [self.offsets[i] for i in range(3) if state & SENSOR_WEIGHT[i]]
            bx, by = (on[0][0] + on[1][0]) / 2, (on[0][1] + on[1][1]) / 2
        c, s = cos(radians(fls.rob_angle)), sin(radians(fls.rob_angle))
        return bx * c - by * s, bx * s + by * c

    def Snap(self, fls, kind: str, state: int) -> None:
        ox, oy = self._Point(fls, state)
        x = y = None
        if kind != HORIZONTAL:
            line = NearestLine(self.xs, fls.x + ox)
            if abs(line - (fls.x + ox)) <= self.tolerance:
                x = line - ox
        if kind != VERTICAL:
            line = NearestLine(self.ys, fls.y + oy)
            if abs(line - (fls.y + oy)) <= self.tolerance:
                y = line - oy
        if x is None and y is None:
            self.counts["refused"] += 1
        fls.snap(x, y)


def MakeLineUpdate(rom: dict, options: dict | None = None):
    """The line update the build option ``localisation`` names (None: the FLS alone);
    ``options`` may hold every module's keys, each class takes its own."""
    from robocon.mcu_main import single_basis

    options = options or {}
    mine = {k: v for k, v in options.items() if k in OPTIONS.settings}
    which = OPTIONS.resolve(mine)["localisation"]
    if which == "none":
        return None
    if which == "triangle":
        return TriangleUpdate(rom, mine)
    theirs = {k: v for k, v in options.items() if k in single_basis.OPTIONS.settings}
    return single_basis.SingleBasisUpdate(rom, theirs, vote=which == "single_vote")

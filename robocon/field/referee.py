"""The referee: match clock, scoring of blocks taken and placed, retries, timeline.

Scoring (thesis 2.1.3, 7.2.1): the yellow butter block 12 points, white blocks on
the central pillars 6; the other blocks carry the points the field file gives
them (assumed). A block scores for a side when a robot of that side takes it from
its place; putting it down in one of the side's basket zones scores
``place_points`` more (assumed 0: the thesis scores the taking). A retry
(6.4.1) is an event the operator's side reports with ``retry()``.

The clock: power-on is time 0; the teams set up (the robot is placed, its gyro board
zeroes, 3.5.3) until the referee's start signal at ``start_s``, when each team's
operator presses its robot's start button (the world's ``start`` level, held
``press_s``) and the other robots' scripts begin. The contest lasts ``duration_s`` from
there (3 minutes, assumed: the gyro's drift spec is quoted over 3 minutes). Nothing
taken before the start scores.
"""

from robocon.settings import Above, Section, at_least
from robocon.units import S

#: the shortest press the main board cannot miss: two of its slowest polls (its debounce,
#: mcu_main/firmware.py START_POLLS), the serial link's 20 ms control period, with a margin
MIN_PRESS_S = 0.05

SECTION = Section("world.referee", {
    "start_s": (21.0, "s", "ours, the thesis is silent: the set-up time from power-on to the referee's start "
                           "signal; the gyro board's zeroing (gyro.zero_cal_s) fits in it with a second to "
                           "spare. A robot whose zeroing is longer starts late, as it would on the field",
                at_least(0.0)),
    "duration_s": (180.0, "s", "assumed: 3 minutes, the span the gyro's drift spec is quoted over (3.5.3)",
                   Above(0.0)),
    "press_s": (0.25, "s", "assumed: how long the operator holds the start button; at least MIN_PRESS_S "
                           "(50 ms), more than the main board's control period it is polled at",
                at_least(MIN_PRESS_S)),
    "place_points": (0, "points", "assumed: the thesis scores a block when it is taken (2.1.3, 7.2.1)", at_least(0.0)),
    "end_after_takes": (0, "blocks", "ours: a run ends once the referee has seen our robot take this many "
                                     "blocks (a pick-up trial's outcome is then decided, Table 5.2); 0: it "
                                     "lasts its duration", at_least(0)),
})
REFEREE_DEFAULTS = SECTION.defaults


def start_ns(cfg: dict) -> int:
    """The referee's start signal (virtual ns) of a ``world.referee`` configuration."""
    return round(cfg["start_s"] * S)


class Referee:
    def __init__(self, field, config: dict | None = None):
        cfg = dict(REFEREE_DEFAULTS)
        for k, v in (config or {}).items():
            if k not in cfg:
                raise KeyError(f"unknown referee config key {k!r}")
            cfg[k] = v
        self.field = field
        self.config = cfg
        self.start_ns = start_ns(cfg)
        self.end_ns = self.start_ns + round(cfg["duration_s"] * S)
        self._started = False
        self._events: list[dict] = []
        self._score = {"own": 0, "rival": 0}
        self._seen = 0  # world.block_log entries already judged
        self._retries_seen = 0  # world.retries already logged
        self._scored: set[str] = set()
        self._ended = False
        self._own_taken: set[str] = set()  # the blocks our robot has taken
        self.decided_ns = None  # when our robot's end_after_takes-th block's take was judged, if it was
        self._points = {b.name: b.points for b in field.blocks}

    def side_of(self, world, robot: str) -> str:
        if robot == "robot":
            return "own"
        return world.others[robot].side

    def update(self, t_ns: int, world) -> list[dict]:
        """Judge the world's take/place events since the last call and the clock at t_ns;
        returns the new timeline events."""
        first = len(self._events)
        if not self._started and t_ns >= self.start_ns:
            self._started = True
            self._events.append({"t_ns": self.start_ns, "event": "match_start"})
        log = world.block_log
        while self._seen < len(log):
            e = log[self._seen]
            self._seen += 1
            if not self.start_ns <= e["t_ns"] <= self.end_ns:
                continue
            side = self.side_of(world, e["robot"])
            pts = 0
            zone = None  # the side's basket zone a block is put down in
            if e["event"] == "take":
                if e["block"] not in self._scored:
                    self._scored.add(e["block"])
                    pts = self._points[e["block"]]
                if e["robot"] == "robot" and e["block"] not in self._own_taken:
                    self._own_taken.add(e["block"])
                    if len(self._own_taken) == self.config["end_after_takes"]:
                        self.decided_ns = t_ns
            elif e["event"] == "place":
                x, y = e["at"]
                zone = next((z.name for z in self.field.zones if z.kind == "basket" and z.owner == side and z.contains(x, y)), None)
                if zone is not None:
                    pts = self.config["place_points"]
            self._score[side] += pts
            ev = {"t_ns": e["t_ns"], "event": e["event"], "side": side, "robot": e["robot"], "block": e["block"], "points": pts}
            if zone is not None:
                ev["zone"] = zone
            self._events.append(ev)
        while self._retries_seen < len(world.retries):
            e = world.retries[self._retries_seen]
            self._retries_seen += 1
            self.retry(e["t_ns"], "own", reason=f"operator's entry {e['retry']}")
        if not self._ended and t_ns >= self.end_ns:
            self._ended = True
            self._events.append({"t_ns": self.end_ns, "event": "match_end", "score": dict(self._score)})
        return self._events[first:]

    def retry(self, t_ns: int, side: str, robot: str = "robot", reason: str = "") -> None:
        self._events.append({"t_ns": t_ns, "event": "retry", "side": side, "robot": robot, "reason": reason})

    @property
    def over(self) -> bool:
        return self._ended

    def events(self) -> list[dict]:
        return sorted(self._events, key=lambda e: e["t_ns"])

    def score(self) -> dict:
        return dict(self._score)

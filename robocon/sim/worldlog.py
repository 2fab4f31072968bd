"""The world log: the field as it was, sampled on virtual time and streamed to ``world.jsonl``.

The capture holds what crossed a board boundary; the world log holds what the
boards never see and the pictures need: every robot's true pose, the blocks, the
boards' traces (the main board's dead-reckoning pose, sampled by the board host
without touching its timing) and the referee's events. The match writes it as it
runs, one JSON object a line, and readers stream it: nothing holds the whole log.
The format is documented in docs/CAPTURE.md ("World log"); this module is its
one source of truth.
"""

import json
from dataclasses import dataclass
from pathlib import Path

from robocon.units import MS

WORLDLOG_NAME = "world.jsonl"
FORMAT = "robocon-worldlog"
VERSION = 1
#: Target sampling period: the main board's control period (thesis 5.3), one sample per motion step.
PERIOD_NS = 20 * MS
DECIMALS = 3  # mm and degrees: a micrometre, as the summary's poses
ESTIMATOR_BOARD = "main"  # whose trace is our robot's estimated pose (the FLS dead reckoning, 4.3)


class WorldLogError(ValueError):
    pass


def sample_period(quantum_ns: int) -> int:
    """The multiple of the quantum nearest ``PERIOD_NS``: the world has a state only at quantum ends."""
    return quantum_ns * max(1, round(PERIOD_NS / quantum_ns))


def rounded(values) -> list:
    return [round(float(v), DECIMALS) for v in values]


def robot_outlines(world) -> dict:
    """name -> (front_mm, back_mm, width_mm) of each robot's footprint about its pose."""
    ch = world.config["chassis"]
    out = {"robot": (ch["front_mm"], ch["length_mm"] - ch["front_mm"], ch["width_mm"])}
    for name, o in world.others.items():
        out[name] = (o.size[0] / 2, o.size[0] / 2, o.size[1])
    return out


class WorldLogWriter:
    """Streams the log: ``world(t, world)``, ``trace(board, samples)``, ``referee(events)``, ``close()``."""

    def __init__(self, path, world, period_ns: int, traces: dict):
        """``traces``: board -> the names of its trace() values (the firmware's TRACE_FIELDS)."""
        self._f = open(path, "w", encoding="utf-8")
        self._robots = list(world.poses())
        self._blocks = [b.name for b in world.field.blocks]
        outlines = robot_outlines(world)
        others = world.others
        robots = []
        for name in self._robots:
            o = others.get(name)
            robots.append({
                "name": name,
                "side": "own" if o is None else o.side,
                "outline_mm": list(outlines[name]),
                "colour": None if o is None else list(o.colour),
            })
        blocks = [{"name": b.name, "colour": b.colour, "size_mm": b.size, "points": b.points}
                  for b in world.field.blocks]
        self._line({"format": FORMAT, "version": VERSION, "period_ns": period_ns, "robots": robots,
                    "blocks": blocks, "traces": {b: list(f) for b, f in traces.items()}})
        self.last_world_t = None
        self.last_trace_t = dict.fromkeys(traces)

    def _line(self, obj) -> None:
        self._f.write(json.dumps(obj, separators=(",", ":")) + "\n")

    def world(self, t_ns: int, world) -> None:
        poses = world.poses()
        state = world.block_positions()  # a carried block rides at its holder's gripper
        blocks = []
        for name in self._blocks:
            x, y, holder = state[name]
            blocks.append([round(x, DECIMALS), round(y, DECIMALS), holder])
        self._line({"kind": "world", "t": t_ns, "poses": [rounded(poses[n]) for n in self._robots],
                    "blocks": blocks})
        self.last_world_t = t_ns

    def trace(self, board: str, samples) -> None:
        for t, values in samples:
            self._line({"kind": "trace", "t": t, "board": board, "values": rounded(values)})
        self.last_trace_t[board] = samples[-1][0]

    def referee(self, events) -> None:
        for ev in events:
            self._line({"kind": "referee", "t": ev["t_ns"], **{k: v for k, v in ev.items() if k != "t_ns"}})

    def close(self) -> None:
        self._f.close()


@dataclass(frozen=True)
class WorldSample:
    t_ns: int
    poses: dict  # robot name -> (x_mm, y_mm, heading_deg)
    blocks: dict  # block name -> (x_mm, y_mm, holder or None)


class WorldLogReader:
    """Streams a world log back: ``.header``, ``world()``, ``trace(board)``, ``referee()``.

    Each call reads the file from the start, line by line. A last line cut short
    (the match was killed while writing it) ends the stream.
    """

    def __init__(self, path):
        self.path = Path(path)
        with open(self.path, encoding="utf-8") as f:
            first = f.readline()
        try:
            header = json.loads(first)
        except json.JSONDecodeError:
            header = None
        if not isinstance(header, dict) or header.get("format") != FORMAT:
            raise WorldLogError(f"{self.path}: not a robocon world log")
        if header.get("version") != VERSION:
            raise WorldLogError(f"{self.path}: unsupported world log version {header.get('version')}")
        self.header = header
        self.robots = [r["name"] for r in header["robots"]]
        self.blocks = [b["name"] for b in header["blocks"]]
        self.period_ns = header["period_ns"]

    def _entries(self, kind: str):
        with open(self.path, encoding="utf-8") as f:
            f.readline()
            for n, line in enumerate(f, start=2):
                if not line.endswith("\n"):
                    return
                try:
                    entry = json.loads(line)
                except json.JSONDecodeError:
                    raise WorldLogError(f"{self.path}: line {n} is not JSON") from None
                if entry["kind"] == kind:
                    yield entry

    def world(self):
        robots, blocks = self.robots, self.blocks
        for e in self._entries("world"):
            yield WorldSample(e["t"], {n: tuple(p) for n, p in zip(robots, e["poses"])},
                              {n: tuple(b) for n, b in zip(blocks, e["blocks"])})

    def trace(self, board: str):
        """(t_ns, values) of one board's trace, in time order."""
        for e in self._entries("trace"):
            if e["board"] == board:
                yield e["t"], tuple(e["values"])

    def referee(self):
        for e in self._entries("referee"):
            yield {k: v for k, v in e.items() if k != "kind"}

"""Where a match's wall time goes, part by part, in virtual-time units.

Runs the walking-skeleton match in process and times each part of the hub's
quantum with ``time.perf_counter``: every board's and motor box's grants, the
world's steps, the links (merge, feed, flush), the capture writing, the rest.
Prints milliseconds of wall time per virtual second, and each part's events per
virtual second where it has a board core. With ``--mode multiprocess`` it prints,
for each board process, the time it ran its board and the time it waited for the
hub's grants. The figures feed docs/PERFORMANCE.md ("Where the time goes"). Run:

    .venv/bin/python scripts/profile_match.py --duration 10
    .venv/bin/python scripts/profile_match.py --duration 10 --mode multiprocess
"""

import argparse
import os
import tempfile
import time
from collections import defaultdict
from pathlib import Path

from robocon.bus.capture import CaptureWriter
from robocon.chips.core import Mcu
from robocon.field.world import World
from robocon.sim import hub as hub_mod
from robocon.sim import nodes
from robocon.sim.host import BoardHost
from robocon.sim.match import MatchConfig, run_match

_wall: dict = defaultdict(float)
_events: dict = defaultdict(int)


def _timed(cls, name: str, part):
    """Wrap ``cls.name`` so that its wall time adds to ``_wall[part(self)]``."""
    inner = getattr(cls, name)

    def wrapper(self, *args):
        t0 = time.perf_counter()
        try:
            return inner(self, *args)
        finally:
            _wall[part(self)] += time.perf_counter() - t0

    setattr(cls, name, wrapper)


def _count_events() -> None:
    inner = Mcu.at

    def at(self, t, fn, arg=None):
        _events[self.name] += 1
        return inner(self, t, fn, arg)

    Mcu.at = at


def _board_processes(stats_dir: str) -> None:
    """In every board process: time its board and its waits, and leave them in ``stats_dir``."""
    _timed(BoardHost, "run", lambda host: "run " + host.name)
    _timed(nodes.Channel, "recv", lambda _c: "wait")
    leave = os._exit

    def exit_with_stats(code):
        names = [k for k in _wall if k.startswith("run ")]
        if names:
            board = names[0][4:]
            Path(stats_dir, board).write_text(f"{_wall[names[0]]} {_wall['wait']}")
        leave(code)

    os._exit = exit_with_stats  # the board process ends with os._exit (sim/nodes.py)


def _multiprocess(duration: float) -> None:
    with tempfile.TemporaryDirectory() as stats, tempfile.TemporaryDirectory() as out:
        _board_processes(stats)
        summary = run_match(MatchConfig(duration_s=duration, mode="multiprocess", out=out))
        vs = summary["duration_s"]
        print(f"{'board process':14} {'runs its board, ms per virtual s':>33} {'waits for grants':>17}")
        for path in sorted(Path(stats).iterdir()):
            run, wait = (float(v) for v in path.read_text().split())
            print(f"{path.name:14} {run / vs * 1000:>33.1f} {wait / vs * 1000:>17.1f}")
        print(f"{'match':14} {summary['realtime_factor']:>32.2f}x real time")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--mode", choices=("inprocess", "multiprocess"), default="inprocess")
    ap.add_argument("--quantum-us", type=int, default=1000, help="the lockstep quantum (in process only)")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="a setting for the match, as robocon match --set (e.g. world.camera.fps=0)")
    args = ap.parse_args()
    from robocon.sim.settings import parse_assignment

    settings = dict(parse_assignment(a) for a in args.set)
    if args.mode == "multiprocess":
        _multiprocess(args.duration)
        return
    _timed(nodes.LocalNode, "grant", lambda node: node.name)
    _timed(World, "step_to", lambda _w: "world")
    _timed(hub_mod.Hub, "_route", lambda _h: "links (merge, feed, flush)")
    _timed(hub_mod.Hub, "_take_due", lambda _h: "deliveries due")
    _timed(CaptureWriter, "write_many", lambda _c: "capture writing")
    _count_events()
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        summary = run_match(MatchConfig(duration_s=args.duration, mode="inprocess", out=out, settings=settings,
                                        quantum_us=args.quantum_us))
        total = time.perf_counter() - t0
    vs = summary["duration_s"]
    print(f"{'part':28} {'ms per virtual s':>16} {'events per virtual s':>21}")
    for part, wall in sorted(_wall.items(), key=lambda kv: -kv[1]):
        events = f"{_events[part] / vs:>21.0f}" if part in _events else ""
        print(f"{part:28} {wall / vs * 1000:>16.1f} {events}")
    rest = total - sum(_wall.values())
    print(f"{'rest (hub, outputs, set-up)':28} {rest / vs * 1000:>16.1f}")
    print(f"{'total':28} {total / vs * 1000:>16.1f}   ({vs / total:.2f}x real time, drawing included)")


if __name__ == "__main__":
    main()

"""Wall time of the world per virtual second: physics with all robots, all sensors,
one camera frame every 165 ms (the vision laptop's rate, Table 7.2).

    .venv/bin/python scripts/bench_world.py [virtual_seconds] [--runs N] [--profile]

Prints each run and the median of the runs (the machine is shared: quote medians),
with the camera's share as the median wall time of one frame.
"""

import cProfile
import pstats
import statistics
import sys
import time

from robocon.field.world import World
from robocon.units import MS


def run(seconds: float) -> tuple[float, float]:
    """(wall s per virtual s, median wall s of one camera frame)."""
    w = World(seed=1)
    w.render_camera(0)  # build the camera texture outside the timing
    frames = []
    t0 = time.perf_counter()
    n = int(seconds * 1000)
    for k in range(1, n + 1):
        t = k * MS
        if k % 20 == 0:  # a 20 ms control period: weave along
            v = 1500.0 + 300.0 * ((k // 500) % 2)
            w.set_motor_command("left", t, v)
            w.set_motor_command("right", t, 3000.0 - v)
        w.step_to(t)
        w.take_samples()
        if k % 165 == 0:
            f0 = time.perf_counter()
            w.render_camera(t)
            frames.append(time.perf_counter() - f0)
    return (time.perf_counter() - t0) / seconds, statistics.median(frames)


def _option(name: str, default: int) -> int:
    return int(sys.argv[sys.argv.index(name) + 1]) if name in sys.argv else default


def main() -> None:
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 and not sys.argv[1].startswith("-") else 10.0
    per_s, frame = [], []
    for _ in range(_option("--runs", 1)):
        a, b = run(seconds)
        per_s.append(a)
        frame.append(b)
        print(f"world: {a * 1000:.1f} ms wall per virtual second ({seconds:g} s simulated), camera {b * 1000:.2f} ms a frame")
    if len(per_s) > 1:
        print(f"median of {len(per_s)}: {statistics.median(per_s) * 1000:.1f} ms per virtual second, camera {statistics.median(frame) * 1000:.2f} ms a frame")
    if "--profile" in sys.argv:
        pr = cProfile.Profile()
        pr.enable()
        run(min(seconds, 5.0))
        pr.disable()
        pstats.Stats(pr).sort_stats("tottime").print_stats(12)


if __name__ == "__main__":
    main()

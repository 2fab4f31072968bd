"""The vision program's host cost on pre-rendered webcam frames, ms a frame (the render not
counted): SearchBox (7.2.1) alone, and the single loop's three searches (7.3: Localize,
SearchBox, AvoidCollison). The issue's floor: at most 3 ms a frame on this machine. Then
what the laptop's host does for each frame the program takes in a match: the frame drawn
from its scene (the default world: the other robots in view) and the three searches with
the target mask shared (vision/program.py).
docs/PERFORMANCE.md ("Vision") has the figures. Run:

    .venv/bin/python scripts/bench_vision.py --frames 200
"""

import argparse
import statistics
import time

from robocon.reproduce import vision_accuracy as va
from robocon.field.rng import component_rng
from robocon.field.world import World
from robocon.vision import avoid, calibration, localize, searchbox


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=5, help="timed passes over the frames; the median pass is quoted")
    args = ap.parse_args()
    world = World(config={"others": {}}, seed=0)
    parked = va._park(world)
    frames = []
    for i in range(args.frames):
        rng = component_rng(0, f"bench/{i}")
        pose = va.POSES[i % len(va.POSES)]
        _a, _l, (bx, by) = va._place(rng, pose)
        world.pose({"robot": pose}, {**parked, va.BLOCK: (bx, by, None)})
        frames.append(world.render_camera(round(rng.uniform(0, va.LIGHT_SPAN_S) * 1e9)))
    table = calibration.load()

    def loop(f):
        localize.Localize(f, table)
        searchbox.SearchBox(f, table)
        avoid.AvoidCollison(f, table)

    crowd = World(config={}, seed=0)
    scene = crowd.scene()
    crowd.render_scene(0, scene)  # the texture, built once a match

    def in_match(f, i):
        crowd.render_scene(i * 33_333_333, scene)
        mask = searchbox.TargetMask(f)
        localize.Localize(f, table, mask=mask)
        searchbox.FindBlock(f, table, mask=mask)
        avoid.AvoidCollison(f, table)

    for name, fn in (("SearchBox", lambda f, i: searchbox.SearchBox(f, table)),
                     ("the three searches", lambda f, i: loop(f)),
                     ("a frame in a match (drawn, the mask shared, the three searches)", in_match)):
        passes = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            for i, f in enumerate(frames):
                fn(f, i)
            passes.append((time.perf_counter() - t0) / len(frames) * 1000.0)
        print(f"{name}: median {statistics.median(passes):.2f} ms a frame over {args.repeat} passes of "
              f"{len(frames)} frames (fastest {min(passes):.2f}, slowest {max(passes):.2f})")


if __name__ == "__main__":
    main()

"""The video's camera inset marks what the laptop reported (sim/outputs.py)."""

from math import radians, tan, cos, sin

import numpy as np

from robocon.bus.capture import CaptureWriter
from robocon.bus.records import CFG, UART, Record
from robocon.field.world import World
from robocon.protocols import vision
from robocon.sim.outputs import mark_findings, vision_results


def test_the_reported_block_is_ringed_where_the_camera_sees_that_floor_point():
    world = World({"others": {}}, seed=0)
    frame = world.render_camera(0)
    marked = frame.copy()
    mark_findings(marked, {"block": (1000, 100), "obstacles": []}, world.camera)
    # by hand: lens 250 mm ahead of the rotation centre, 450 mm up, 30 deg down, 50 deg across 320 px
    p = world.camera.p
    f = 160 / tan(radians(p["hfov_deg"] / 2))
    ahead, left, down = 1000 - p["mount_x_mm"], 100, p["height_mm"]
    t = radians(p["tilt_deg"])
    z = ahead * cos(t) + down * sin(t)
    u, v = 160 - f * left / z, 120 + f * (down * cos(t) - ahead * sin(t)) / z
    ys, xs = np.nonzero((marked != frame).any(axis=2))
    assert abs(xs.mean() - u) < 1.5 and abs(ys.mean() - v) < 1.5


def test_the_results_come_from_the_laptops_packets_in_the_capture(tmp_path):
    path = tmp_path / "c.rbcap"
    header = {"links": ["vision"], "nodes": ["main", "vision"]}
    packet = vision.encode(vision.TYPE_RESULT, vision.result_payload((812, -9), 3, [(1500, 200)]))
    recs = [Record(0, UART, "vision", "vision", CFG, (0, 115200, 3))]
    recs += [Record(1000 + 86_806 * i, UART, "vision", "vision", 0, (b, 115200, 3)) for i, b in enumerate(packet)]
    with CaptureWriter(path, header) as w:
        w.write_many(recs)
    assert list(vision_results(path)) == [(recs[-1].t_ns, {"block": (812, -9), "lines": 3, "obstacles": [(1500, 200)]})]

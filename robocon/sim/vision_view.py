"""``robocon vision``: one webcam frame at a pose, the vision program's searches on it (the
white block, 7.2.1; the obstacles, 7.2.2; the lines ahead, 7.2.3), every stage's image (as
the thesis's Fig. 7.3, 7.5 and 7.7 show them) and what it found.

The world is built from the default field and settings (``seed`` draws its as-built
errors and the camera's noise); the robot is put at ``pose`` and the field's white blocks
are moved to ``blocks`` (on the floor), the rest left where the field file has them.
The program runs as on the laptop: ``searchbox.SearchBox`` with the packaged reference
table. Positions in the result are in robot coordinates (x ahead of the rotation centre,
y to the left, mm), the found block's beside the nearest block's truth.
"""

import json
from math import cos, hypot, radians, sin
from pathlib import Path

import cv2
import numpy as np

from robocon.field.world import World
from robocon.protocols import vision as packets
from robocon.vision import avoid, calibration, localize, searchbox

STAGES = ("cvResize", "cvCvtColor", "s", "thresh", "XErode", "YErode", "XCombine", "YCombine",
          "XLongErode", "YLongErode", "gray", "cvCanny", "detectComplex")


class ViewError(ValueError):
    """Bad input to ``robocon vision``: one line for the user."""


def white_blocks(world: World) -> list[str]:
    return [b.name for b in world.field.blocks if b.colour == "white"]


def robot_coords(pose, point):
    """A world point (mm) in the coordinates of a robot at pose (x, y, heading_deg)."""
    x, y, h = pose
    c, s = cos(radians(h)), sin(radians(h))
    dx, dy = point[0] - x, point[1] - y
    return dx * c + dy * s, -dx * s + dy * c


def view(pose, blocks, seed: int, out: Path, t_s: float = 0.0) -> dict:
    world = World(config={"others": {}}, seed=seed)
    f = world.field
    if not (f.x_min <= pose[0] <= f.x_max and f.y_min <= pose[1] <= f.y_max):
        raise ViewError(f"--pose {pose[0]:g},{pose[1]:g} is outside the field "
                        f"(x {f.x_min:g}..{f.x_max:g}, y {f.y_min:g}..{f.y_max:g})")
    for x, y in blocks:
        if not (f.x_min <= x <= f.x_max and f.y_min <= y <= f.y_max):
            raise ViewError(f"--block {x:g},{y:g} is outside the field "
                            f"(x {f.x_min:g}..{f.x_max:g}, y {f.y_min:g}..{f.y_max:g})")
    names = white_blocks(world)
    if len(blocks) > len(names):
        raise ViewError(f"--block: the field has {len(names)} white blocks, {len(blocks)} given")
    placed = {name: (x, y, None) for name, (x, y) in zip(names, blocks)}
    world.pose({"robot": tuple(pose)}, {**dict(world.block_positions()), **placed})
    frame = world.render_camera(round(t_s * 1e9))
    stages: dict = {}
    table = calibration.load()
    found = searchbox.SearchBox(frame, table, stages)
    obstacles = avoid.AvoidCollison(frame, table, stages)
    lines = localize.Localize(frame, table)
    out.mkdir(parents=True, exist_ok=True)
    files = {"frame": "frame.png"}
    cv2.imwrite(str(out / "frame.png"), frame)
    for i, name in enumerate(STAGES):
        fname = f"{i + 1:02d}_{name}.png"
        cv2.imwrite(str(out / fname), stages[name])
        files[name] = fname
    truth = [robot_coords(pose, xy) for xy in blocks]
    result = {"pose": list(pose), "seed": seed, "block": {"found": found is not None}, "obstacles": obstacles,
              "lines": lines}
    marked = frame.copy()
    scale = frame.shape[1] / searchbox.WIDTH
    if found is not None:
        result["block"].update(x_mm=round(found[0], 1), y_mm=round(found[1], 1))
        u, v = stages["judge"]
        cv2.drawMarker(marked, (round(u * scale), round(v * scale)), (0, 0, 255), cv2.MARKER_CROSS, 16, 2)
        if truth:
            nearest = min(truth, key=lambda p: hypot(p[0] - found[0], p[1] - found[1]))
            result["block"]["truth_mm"] = [round(nearest[0], 1), round(nearest[1], 1)]
            result["block"]["error_mm"] = round(hypot(nearest[0] - found[0], nearest[1] - found[1]), 1)
    for r, c in zip(*np.nonzero(stages["cells"])):
        x0, y0 = int(c * avoid.CELL_PX), int(r * avoid.CELL_PX)
        cv2.rectangle(marked, (x0, y0), (x0 + avoid.CELL_PX - 1, y0 + avoid.CELL_PX - 1), (0, 160, 255), 1)
    cv2.putText(marked, f"lines ahead: {lines}", (4, frame.shape[0] - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.4,
                (255, 255, 255), 1, cv2.LINE_AA)
    cv2.imwrite(str(out / "result.png"), marked)
    files["result"] = "result.png"
    result["files"] = files
    block = (round(found[0]), round(found[1])) if found is not None else None
    packet = packets.encode(packets.TYPE_RESULT, packets.result_payload(
        block, lines, [(round(o["x_mm"]), round(o["y_mm"])) for o in obstacles]))
    result["packet"] = {"bytes": packet.hex(" "), "decoded": _decoded(packet)}
    (out / "result.json").write_text(json.dumps(result, indent=1) + "\n")
    return result


def _decoded(packet: bytes) -> dict:
    """The RESULT packet as the main board's parser reads it back (protocols/vision.py)."""
    parser = packets.Parser()
    got = None
    for byte in packet:
        got = parser.feed(byte) or got
    ptype, payload = got
    fields = packets.parse_result(payload)
    return {"type": packets.TYPE_NAMES[ptype], "block": list(fields["block"]) if fields["block"] else None,
            "lines": fields["lines"], "obstacles": [list(o) for o in fields["obstacles"]]}

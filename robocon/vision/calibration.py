"""trans2real2: image point -> robot coordinates by the reference points (thesis 7.2.1, Fig. 7.4).

"先根据目标在二维图像中的坐标找到离目标最近的几个参考点, 再由这几个参考点的真实坐标和二维图像
坐标插值计算出目标的真实坐标": find the reference points nearest the target in the image,
and interpolate the target's real position from their real and image coordinates.

The reference table (``reference.json`` beside this file) is built by
``robocon calibrate-camera`` (sim/camera_calibration.py) as the team built theirs: the robot
placed on the field at known poses, the view rendered, and the 500 mm grid's crossings
found in the image (``floor``: each crossing's pixel and its position from the robot). The
table also carries the run filters' NEAR/FAR thresholds measured from the same images and
the camera's mount as the team measured it.

``trans2real2``'s third argument (the thesis passes 1) says what the image point is: 0, a
point on the floor; 1, the far edge of a white block's top face (what Judge reports), a
block's height above the floor (``BLOCK_SIZE_MM``, the rules' 150 mm cube; our reading of
the 1, docs/VISION.md). The floor point on the same ray is farther from the camera's foot
by H / (H - 150), H the lens's height (similar triangles), so the edge lies at
(H - 150) / H of the way out to it, and the block's centre half a block nearer.

Robot coordinates: x ahead of the rotation centre, y to the left, mm. Pixels are those of
the program's WIDTH x HEIGHT image (searchbox.py).

Interpolation (ours; the thesis says only "the nearest few"): the ``NEAREST`` reference
points nearest in the image, a least-squares affine map from image to floor over them,
each weighted by 1 / (1 + d^2) with d its distance in pixels, evaluated at the point. A point
on a reference point gets (nearly) that point's position; between them the map is locally
the perspective's tangent; outside the table it extrapolates the nearest cell's map.
"""

import json
from functools import lru_cache
from importlib import resources

import numpy as np

NEAREST = 6
MODE_FLOOR, MODE_BLOCK = 0, 1
BLOCK_SIZE_MM = 150.0  # the white blocks' edge (2.1.3; field/field.toml's blocks)
TABLE_FILE = "reference.json"


class ReferenceTable:
    def __init__(self, data: dict):
        self.data = data
        self.points = np.asarray(data["floor"], float)  # rows (u, v, x_mm, y_mm)
        self.gezi_x, self.gezi_y = data["gezi_x"], data["gezi_y"]  # (near, far) px
        self.fangkuai = data["fangkuai"]  # (near, far) px
        self.min_px = data["min_px"]
        self.camera_x_mm = data["camera"]["mount_x_mm"]  # the lens's foot on the floor, ahead of the centre
        self.camera_h_mm = data["camera"]["height_mm"]  # the lens's height, as the team measured it

    def trans2real2(self, u: float, v: float, mode: int = MODE_BLOCK) -> tuple[float, float]:
        """(x_mm ahead, y_mm left) of the image point (u, v) of the WIDTH x HEIGHT image:
        the floor point there (mode 0), or the centre of the block whose face's bottom edge
        it is (mode 1)."""
        x, y = self._floor(u, v)
        if mode == MODE_BLOCK:
            dx, dy = x - self.camera_x_mm, y
            d = float(np.hypot(dx, dy))
            if d > 0:
                x, y = x + BLOCK_SIZE_MM / 2 * dx / d, y + BLOCK_SIZE_MM / 2 * dy / d
        return x, y

    def _floor(self, u: float, v: float) -> tuple[float, float]:
        pts = self.points
        d2 = (pts[:, 0] - u) ** 2 + (pts[:, 1] - v) ** 2
        near = np.argsort(d2, kind="stable")[:NEAREST]
        p = pts[near]
        w = np.sqrt(1.0 / (1.0 + d2[near]))
        a = np.column_stack([p[:, 0], p[:, 1], np.ones(len(p))]) * w[:, None]
        coef, *_ = np.linalg.lstsq(a, p[:, 2:4] * w[:, None], rcond=None)
        x, y = np.array([u, v, 1.0]) @ coef
        return float(x), float(y)


def load(data: dict | None = None) -> ReferenceTable:
    """The packaged table, or one given as its JSON data."""
    return ReferenceTable(data) if data is not None else _packaged()


@lru_cache(maxsize=1)
def _packaged() -> ReferenceTable:
    text = resources.files("robocon.vision").joinpath(TABLE_FILE).read_text()
    return ReferenceTable(json.loads(text))

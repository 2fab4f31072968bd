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
point on the floor; 1, the foot of a white block's front face (what Judge reports), whose
centre lies half a block (``BLOCK_SIZE_MM``, the rules' 150 mm cube) farther along the
floor from the camera's foot (our reading of the 1, docs/VISION.md).

Robot coordinates: x ahead of the rotation centre, y to the left, mm. Pixels are those of
the program's WIDTH x HEIGHT image (searchbox.py).

Interpolation (ours; the thesis says only "the nearest few"): the reference points are
joined into triangles once (a Delaunay triangulation, OpenCV's Subdiv2D), and a point is
interpolated linearly in the triangle that holds it, from its three corners: exactly the
reference position on a reference point, the nearest three around it between them.
Outside the table the triangle it lies least outside extrapolates. (A least-squares fit
over the nearest few points failed: along a floor line the nearest six lie on one image
line, and the fit across it blew up by a metre.)
"""

import json
from functools import lru_cache
from importlib import resources

import cv2
import numpy as np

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
        self.triangles = tri = _triangulate(self.points[:, :2])  # (n, 3) indices of the reference points
        # each triangle's corner a and edges a->b, a->c in the image, and their determinant (fixed)
        p = self.points
        self._a = p[tri[:, 0], :2]
        self._v0, self._v1 = p[tri[:, 1], :2] - self._a, p[tri[:, 2], :2] - self._a
        self._det = self._v0[:, 0] * self._v1[:, 1] - self._v0[:, 1] * self._v1[:, 0]
        self._rows: dict = {}  # x_mm -> row_ahead's answer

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

    def row_ahead(self, x_mm: float, width: int, height: int) -> int:
        """The first image row (from the top) whose floor straight ahead, at the middle column, is no
        farther than x_mm; ``height`` if none. Worked out once a distance."""
        key = (x_mm, width, height)
        if key not in self._rows:
            self._rows[key] = next((v for v in range(height) if self._floor(width / 2, v)[0] <= x_mm), height)
        return self._rows[key]

    def _floor(self, u: float, v: float) -> tuple[float, float]:
        """Linear in the triangle of reference points that holds (u, v) (barycentric)."""
        k, w = self.triangle_of(u, v)
        x, y = w @ self.points[self.triangles[k], 2:4]
        return float(x), float(y)

    def triangle_of(self, u: float, v: float) -> tuple[int, np.ndarray]:
        """(index, barycentric weights) of the triangle that holds (u, v): all three weights >= 0;
        outside the table, the triangle it lies least outside."""
        v0, v1, det = self._v0, self._v1, self._det
        d = np.array([u, v]) - self._a
        l1 = (d[:, 0] * v1[:, 1] - d[:, 1] * v1[:, 0]) / det
        l2 = (v0[:, 0] * d[:, 1] - v0[:, 1] * d[:, 0]) / det
        bary = np.column_stack([1.0 - l1 - l2, l1, l2])
        k = int(np.argmax(bary.min(axis=1)))  # inside: all three >= 0; else the least outside
        return k, bary[k]


def _triangulate(uv: np.ndarray) -> np.ndarray:
    """Delaunay triangles of the image points, as (n, 3) indices into them."""
    lo, hi = uv.min(axis=0) - 1.0, uv.max(axis=0) + 1.0
    sub = cv2.Subdiv2D((int(np.floor(lo[0])), int(np.floor(lo[1])), int(np.ceil(hi[0] - lo[0])) + 1,
                        int(np.ceil(hi[1] - lo[1])) + 1))
    for u, v in uv:
        sub.insert((float(u), float(v)))
    index = {(round(float(u), 3), round(float(v), 3)): i for i, (u, v) in enumerate(uv)}
    out = []
    for t in sub.getTriangleList():
        corners = [index.get((round(float(t[2 * j]), 3), round(float(t[2 * j + 1]), 3))) for j in range(3)]
        if None not in corners:  # the triangles to Subdiv2D's outer corners are not ours
            out.append(corners)
    return np.array(out, int)


def load(data: dict | None = None) -> ReferenceTable:
    """The packaged table, or one given as its JSON data."""
    return ReferenceTable(data) if data is not None else _packaged()


@lru_cache(maxsize=1)
def _packaged() -> ReferenceTable:
    text = resources.files("robocon.vision").joinpath(TABLE_FILE).read_text()
    return ReferenceTable(json.loads(text))

"""The vision laptop's ordinary webcam on the robot (thesis 3.6.2, 7.2): a pinhole model.

Floor: a pre-rendered top-down texture of the field (draw.render_top_down) is
warped into the view with the floor homography H = K [r1 r2 t] (one
warpPerspective per frame). Raised things - the obstacle strip, the pillars, the
blocks, the other robots (with striped, "textured" sides so that Canny finds edges,
7.2.2) - are prisms projected with near-plane clipping and painted far to near.
Then the camera's faults: a fixed colour cast (an ordinary webcam distorts colour,
3.6.2), slowly varying lighting with flicker, and sensor noise.

Camera frame: x right, y down, z along the optical axis. Mount (assumed, thesis is
silent): ``mount_x_mm`` ahead of the rotation centre on the robot's axis, at
``height_mm``, looking forward and down by ``tilt_deg``. A frame is a pure function
of the world state and ``t_ns`` (noise and flicker are drawn from the time).
"""

from math import cos, pi, radians, sin, tan

import cv2
import numpy as np

from robocon.field.draw import BLOCK_BGR, render_top_down
from robocon.field.rng import component_rng

CAMERA_DEFAULTS = {
    "width": 320,
    "height": 240,
    "hfov_deg": 50.0,  # ordinary webcam, no wide-angle lens (3.6.2); assumed
    "mount_x_mm": 250.0,
    "height_mm": 450.0,
    "tilt_deg": 35.0,
    "texture_px_per_mm": 0.25,
    "near_mm": 60.0,
    "max_range_mm": 6000.0,
    "colour_gain": [0.92, 1.0, 1.10],  # B, G, R cast
    "light_amp": 0.10,  # slow brightness swing (fraction)
    "light_period_s": 7.0,
    "flicker": 0.03,  # frame-to-frame brightness jitter (fraction)
    "noise_sigma": 3.0,  # grey levels
    "robot_height_mm": 400.0,
}
SKY = (30, 30, 30)


def camera_axes(x: float, y: float, heading_rad: float, p: dict):
    """(R world->camera 3x3, C camera centre) for a robot at (x, y, heading)."""
    c, s = cos(heading_rad), sin(heading_rad)
    t = radians(p["tilt_deg"])
    f = np.array([c * cos(t), s * cos(t), -sin(t)])
    r = np.array([s, -c, 0.0])
    d = np.cross(f, r)
    R = np.stack([r, d, f])
    C = np.array([x + p["mount_x_mm"] * c, y + p["mount_x_mm"] * s, p["height_mm"]])
    return R, C


def intrinsics(p: dict) -> np.ndarray:
    fx = (p["width"] / 2) / tan(radians(p["hfov_deg"]) / 2)
    return np.array([[fx, 0.0, p["width"] / 2], [0.0, fx, p["height"] / 2], [0.0, 0.0, 1.0]])


def _prism(outline, z0, z1):
    """Faces (lists of 3D points) of a vertical prism over a floor polygon."""
    faces = []
    n = len(outline)
    for i in range(n):
        (ax, ay), (bx, by) = outline[i], outline[(i + 1) % n]
        faces.append(("side", [(ax, ay, z0), (bx, by, z0), (bx, by, z1), (ax, ay, z1)]))
    faces.append(("top", [(px, py, z1) for px, py in outline]))
    return faces


def _circle(cx, cy, r, n=12):
    return [(cx + r * cos(2 * pi * k / n), cy + r * sin(2 * pi * k / n)) for k in range(n)]


def _rect(cx, cy, l, w, a=0.0):
    c, s = cos(a), sin(a)
    return [(cx + c * dx - s * dy, cy + s * dx + c * dy) for dx, dy in ((l / 2, w / 2), (-l / 2, w / 2), (-l / 2, -w / 2), (l / 2, -w / 2))]


def _bounds(outline):
    xs = [q[0] for q in outline]
    ys = [q[1] for q in outline]
    return min(xs), min(ys), max(xs), max(ys)


class Camera:
    def __init__(self, field, params: dict, seed: int):
        self.p = p = params
        self.field = field
        self.K = intrinsics(p)
        self.size = (p["width"], p["height"])
        tex, cv = render_top_down(field, p["texture_px_per_mm"], background=SKY)
        self.texture = tex
        s = p["texture_px_per_mm"]
        self._tex2world = np.array([[1 / s, 0.0, field.x_min], [0.0, -1 / s, field.y_max], [0.0, 0.0, 1.0]])
        rng = component_rng(seed, "camera")
        h, w = p["height"], p["width"]
        self._noise = []
        for _ in range(8):
            n = rng.normal(0.0, p["noise_sigma"], (h, w, 3))
            self._noise.append((np.clip(n, 0, 255).astype(np.uint8), np.clip(-n, 0, 255).astype(np.uint8)))
        self._flicker = rng.normal(0.0, p["flicker"], 997).tolist()
        self._static = []  # (centre, colour, faces) of fixed raised things
        for o in field.obstacles:
            outline = _circle(*o.center, o.radius) if o.shape == "circle" else _rect(*o.center, *o.size)
            self._static.append((o.bounds(), o.colour, _prism(outline, 0.0, o.height), False))

    def homography(self, R, C) -> np.ndarray:
        """Floor (x, y, 0) in mm -> pixel."""
        return self.K @ np.column_stack([R[:, 0], R[:, 1], -R @ C])

    def project(self, pts_world, R, C) -> np.ndarray:
        """Pixels (N, 2) of world points (N, 3); NaN for points behind the camera."""
        pc = (np.asarray(pts_world, float) - C) @ R.T
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = (pc @ self.K.T)[:, :2] / pc[:, 2:3]
        uv[pc[:, 2] <= 0] = np.nan
        return uv

    def _draw_faces(self, img, faces, colour, R, C, striped):
        K = self.K
        fx, cx, cy = K[0, 0], K[0, 2], K[1, 2]
        near = self.p["near_mm"]
        top_col = tuple(min(255, int(c * 1.25) + 10) for c in colour)
        side_col = tuple(int(c * 0.8) for c in colour)
        for kind, pts in faces:
            pc = (np.asarray(pts) - C) @ R.T
            z = pc[:, 2]
            if z.max() <= near:
                continue
            if z.min() < near:  # clip the polygon at the near plane (Sutherland-Hodgman, one plane)
                out = []
                n = len(pc)
                for i in range(n):
                    a, b = pc[i], pc[(i + 1) % n]
                    ina, inb = a[2] >= near, b[2] >= near
                    if ina:
                        out.append(a)
                    if ina != inb:
                        k = (near - a[2]) / (b[2] - a[2])
                        out.append(a + k * (b - a))
                pc = np.array(out)
            uv = np.empty((len(pc), 2), np.int32)
            uv[:, 0] = np.clip(fx * pc[:, 0] / pc[:, 2] + cx, -4000, 4000)
            uv[:, 1] = np.clip(fx * pc[:, 1] / pc[:, 2] + cy, -4000, 4000)
            if kind == "top":
                cv2.fillPoly(img, [uv], top_col, cv2.LINE_AA)
            else:
                cv2.fillPoly(img, [uv], side_col, cv2.LINE_AA)
                if striped and len(uv) == 4:
                    # vertical stripes on robot sides: texture for Canny (7.2.2)
                    a0, a1, a2, a3 = uv.astype(float)
                    for k in (0.2, 0.4, 0.6, 0.8):
                        p0 = a0 + k * (a1 - a0)
                        p1 = a3 + k * (a2 - a3)
                        cv2.line(img, (int(p0[0]), int(p0[1])), (int(p1[0]), int(p1[1])), (20, 20, 20), 2)

    def render(self, t_ns: int, pose, others, blocks) -> np.ndarray:
        """Frame at t_ns for the robot at ``pose`` (x, y, heading_rad).

        ``others``: list of (x, y, heading_rad, length, width, colour);
        ``blocks``: list of (x, y, z_base, size, colour name)."""
        p = self.p
        R, C = camera_axes(pose[0], pose[1], pose[2], p)
        H = self.homography(R, C) @ self._tex2world
        img = cv2.warpPerspective(self.texture, H, self.size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=SKY)
        fwd = R[2]
        rng2 = p["max_range_mm"] ** 2
        items = list(self._static)
        rh = p["robot_height_mm"]
        for x, y, a, length, width, colour in others:
            items.append((_bounds(_rect(x, y, length, width, a)), colour, _prism(_rect(x, y, length, width, a), 0.0, rh), True))
        for x, y, z0, size, colour in blocks:
            outline = _rect(x, y, size, size)
            items.append((_bounds(outline), BLOCK_BGR[colour], _prism(outline, z0, z0 + size), False))
        cx, cy = C[0], C[1]
        todo = []
        for (x0, y0, x1, y1), colour, faces, striped in items:
            nx = min(max(cx, x0), x1) - cx
            ny = min(max(cy, y0), y1) - cy
            d2 = nx * nx + ny * ny
            if d2 > rng2:
                continue
            # skip what lies wholly behind the camera
            if max((px - cx) * fwd[0] + (py - cy) * fwd[1] for px, py in ((x0, y0), (x1, y0), (x0, y1), (x1, y1))) < 0.0:
                continue
            todo.append((-d2, colour, faces, striped))
        todo.sort(key=lambda e: e[0])
        for _, colour, faces, striped in todo:
            self._draw_faces(img, faces, colour, R, C, striped)
        k = t_ns // 1000
        light = 1.0 + p["light_amp"] * sin(2 * pi * (t_ns * 1e-9) / p["light_period_s"]) + self._flicker[k % 997]
        g = p["colour_gain"]
        img = cv2.multiply(img, (g[0] * light, g[1] * light, g[2] * light, 0.0), dtype=cv2.CV_8U)
        plus, minus = self._noise[(k // 7) % 8]
        cv2.add(img, plus, img)
        cv2.subtract(img, minus, img)
        return img

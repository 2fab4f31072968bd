"""Top-down match video with a camera inset (OpenCV VideoWriter).

``.mp4`` is written with the mp4v codec, ``.avi`` with MJPG: both play in common
players. Feed frames with ``write(poses, camera_frame, t_ns, blocks)``.
"""

from pathlib import Path

import cv2
import numpy as np

from robocon.field.draw import BLOCK_BGR, render_top_down
from robocon.units import S

ROBOT_COLOURS = {"robot": (0, 0, 255)}


class TopDownVideo:
    def __init__(self, path, field, fps: float = 10.0, px_per_mm: float = 0.08, sizes: dict | None = None, colours: dict | None = None):
        self.path = Path(path)
        fourcc = cv2.VideoWriter_fourcc(*("MJPG" if self.path.suffix.lower() == ".avi" else "mp4v"))
        self.base, self.cv = render_top_down(field, px_per_mm)
        h, w = self.base.shape[:2]
        self.size = (w - w % 2, h - h % 2)
        self.writer = cv2.VideoWriter(str(self.path), fourcc, fps, self.size)
        if not self.writer.isOpened():
            raise OSError(f"cannot open a video writer for {self.path}")
        self.sizes = sizes or {}
        self.colours = dict(ROBOT_COLOURS, **(colours or {}))
        self.trail: dict[str, list] = {}
        self.frames = 0

    def write(self, poses: dict, camera_frame: np.ndarray | None = None, t_ns: int | None = None, blocks: dict | None = None) -> None:
        img = self.base.copy()
        cv = self.cv
        for name, (x, y, hdg) in poses.items():
            tr = self.trail.setdefault(name, [])
            tr.append((x, y))
            col = self.colours.get(name, (255, 200, 0))
            if len(tr) > 1:
                cv2.polylines(img, [cv.pts(tr)], False, col, 1, cv2.LINE_AA)
            l, w = self.sizes.get(name, (600.0, 600.0))
            a = np.radians(hdg)
            c, s = np.cos(a), np.sin(a)
            corners = [(x + c * dx - s * dy, y + s * dx + c * dy) for dx, dy in ((l / 2, w / 2), (-l / 2, w / 2), (-l / 2, -w / 2), (l / 2, -w / 2))]
            cv2.polylines(img, [cv.pts(corners)], True, col, 2, cv2.LINE_AA)
            cv2.line(img, cv.px(x, y), cv.px(x + c * l / 2, y + s * l / 2), col, 2)
        for bx, by, colour in (blocks or {}).values():
            cv2.circle(img, cv.px(bx, by), 4, BLOCK_BGR[colour], -1)
        if camera_frame is not None:
            ch, cw = camera_frame.shape[:2]
            img[6:6 + ch, img.shape[1] - cw - 6:img.shape[1] - 6] = camera_frame
        if t_ns is not None:
            cv2.putText(img, f"{t_ns / S:7.2f} s", (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 2, cv2.LINE_AA)
        self.writer.write(np.ascontiguousarray(img[: self.size[1], : self.size[0]]))
        self.frames += 1

    def close(self) -> None:
        self.writer.release()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

"""Localize: counting the white lines ahead for the main board's second localisation (thesis 7.2.3,
Fig. 7.8, 7.9).

"``int CountLineNum()``: from the histogram, smoothed, the number of local maxima is the
number of lines" ahead of the robot to the field's edge; the main board, knowing how many
lines lie between it and the edge, corrects the coordinate the long odometry has let drift.

The histogram (ours: the thesis names none) is the block search's binary image (the same
``thresh``, searchbox.py) projected on the image's rows: a white line across the view fills
most of a row. It is smoothed over ``SMOOTH_ROWS`` rows, and a maximum counts when it is a
local maximum (a plateau once) and fills at least ``LINE_SHARE`` of the row's width; the
lines running ahead, a block or a robot fill a fraction. The robot must head along the
grid (within about ``AXIS_TOLERANCE_DEG``) for the lines across to lie along the rows; the
main board asks for a count only so.
"""

import numpy as np

from robocon.vision import searchbox

SMOOTH_ROWS = 3  # ours: a box filter over this many rows
LINE_SHARE = 0.35  # ours: a line across fills at least this share of a row, smoothed (a 2 px line at 1.25 m: ~0.43; a near block ~0.3)
AXIS_TOLERANCE_DEG = 5.0  # ours: the heading off the grid's axes a count holds for (at 8 deg a line 1.15 m ahead smears below LINE_SHARE)


def row_histogram(binary: np.ndarray) -> np.ndarray:
    """Target (black) pixels in each row of the thesis's binary image."""
    return (binary == searchbox.BLACK).sum(axis=1)


def smooth(hist: np.ndarray, rows: int = SMOOTH_ROWS) -> np.ndarray:
    """A box filter over ``rows`` rows, the ends padded with their own values."""
    pad = rows // 2
    h = np.pad(hist.astype(float), pad, mode="edge")
    return np.convolve(h, np.ones(rows) / rows, mode="valid")


def CountLineNum(binary: np.ndarray) -> int:
    """The number of lines across the view: local maxima of the smoothed row histogram (a
    plateau once) that fill at least LINE_SHARE of a row."""
    s = smooth(row_histogram(binary))
    floor = LINE_SHARE * binary.shape[1]
    count = 0
    i, n = 0, len(s)
    while i < n:
        j = i
        while j + 1 < n and s[j + 1] == s[i]:
            j += 1  # the plateau i..j
        left = s[i - 1] if i > 0 else -np.inf
        right = s[j + 1] if j + 1 < n else -np.inf
        if s[i] >= floor and s[i] > left and s[i] > right:
            count += 1
        i = j + 1
    return count


def Localize(frame: np.ndarray, stages: dict | None = None) -> int:
    """7.2.3 on one webcam frame: the number of white lines across the view ahead."""
    src = searchbox.cvResize(frame)
    _h, s, v = searchbox.cvCvtPixToPlane(searchbox.cvCvtColor_HSV2BGR(src))
    binary = searchbox.thresh(searchbox._target_plane(s, v))
    if stages is not None:
        stages["CountLineNum"] = smooth(row_histogram(binary))
    return CountLineNum(binary)

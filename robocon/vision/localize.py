"""Localize: counting the white lines ahead for the main board's second localisation (thesis 7.2.3,
Fig. 7.8, 7.9).

"``int CountLineNum()``: from the histogram, smoothed, the number of local maxima is the
number of lines" ahead of the robot to the field's edge; the main board, knowing how many
lines lie between it and the edge, corrects the coordinate the long odometry has let drift.

The histogram (ours: the thesis names none) is the block search's binary image (the same
``thresh``, searchbox.py) over the middle half of its columns (``BAND``), projected on the
image's rows: a white line across the view fills a row of the band, and one seen a few
degrees askew still mostly fills it (across the whole frame its rows would spread). It is
smoothed (a [1, 2, 1] / 4 kernel down the rows), and a maximum counts when it is a local
maximum (a plateau once), fills at least ``LINE_SHARE`` of the band, is no taller than a
line there (the rows at that share no more than the short-run threshold down, GEZI_y,
which the calibration set above every line's thickness: a block is taller) and lies no farther than
``REACH_MM`` ahead (the row where the reference table puts the floor that far: beyond it a
30 mm line is under two pixels of the 160 x 120 image and comes and goes). The lines
running ahead, a block or a robot fill a fraction. The robot must head along the grid
(within ``AXIS_TOLERANCE_DEG``); the main board asks for a count only so.
"""

import numpy as np

from robocon.vision import searchbox

KERNEL = np.array([1.0, 2.0, 1.0]) / 4.0  # ours: the smoothing down the rows
BAND = (0.25, 0.75)  # ours: the columns counted, as shares of the width
LINE_SHARE = 0.4  # ours: a line across fills at least this share of the band, smoothed (a line one pixel thick: 0.5)
REACH_MM = 1500.0  # ours: lines are counted out to this far ahead of the rotation centre
AXIS_TOLERANCE_DEG = 5.0  # ours: the heading off the grid's axes a count holds for (at 8 deg a line 1.15 m ahead smears below LINE_SHARE)


def row_histogram(binary: np.ndarray) -> np.ndarray:
    """Target (black) pixels in each row of the thesis's binary image, in the BAND of columns."""
    w = binary.shape[1]
    return (binary[:, int(BAND[0] * w):int(BAND[1] * w)] == searchbox.BLACK).sum(axis=1)


def smooth(hist: np.ndarray) -> np.ndarray:
    """The histogram smoothed by KERNEL, the ends padded with their own values."""
    h = np.pad(hist.astype(float), len(KERNEL) // 2, mode="edge")
    return np.convolve(h, KERNEL, mode="valid")


def reach_row(table, reach_mm: float = REACH_MM) -> int:
    """The first image row (from the top) whose floor, straight ahead, is no farther than reach_mm."""
    return table.row_ahead(reach_mm, searchbox.WIDTH, searchbox.HEIGHT)


def CountLineNum(binary: np.ndarray, first_row: int = 0, thickness=None) -> int:
    """The number of lines across the view: local maxima of the smoothed row histogram (a
    plateau once) that fill at least LINE_SHARE of the band, from ``first_row`` down, and
    whose rows at that share are no more than ``thickness[row]`` (none: any)."""
    s = smooth(row_histogram(binary))
    floor = LINE_SHARE * int(round((BAND[1] - BAND[0]) * binary.shape[1]))
    above = s >= floor
    count = 0
    i, n = 0, len(s)
    while i < n:
        j = i
        while j + 1 < n and s[j + 1] == s[i]:
            j += 1  # the plateau i..j
        left = s[i - 1] if i > 0 else -np.inf
        right = s[j + 1] if j + 1 < n else -np.inf
        if s[i] >= floor and s[i] > left and s[i] > right and j >= first_row:
            a, b = i, j
            while a > 0 and above[a - 1]:
                a -= 1
            while b + 1 < n and above[b + 1]:
                b += 1
            if thickness is None or b - a + 1 <= thickness[(a + b) // 2]:
                count += 1
        i = j + 1
    return count


def Localize(frame: np.ndarray, table, stages: dict | None = None, mask: np.ndarray | None = None) -> int:
    """7.2.3 on one webcam frame: the number of white lines across the view, out to REACH_MM.
    ``mask``: the frame's TargetMask when the caller has it already."""
    binary = searchbox.binary_image(searchbox.TargetMask(frame) if mask is None else mask)
    if stages is not None:
        stages["CountLineNum"] = smooth(row_histogram(binary))
    return CountLineNum(binary, reach_row(table), searchbox.row_thresholds(*table.gezi_y))

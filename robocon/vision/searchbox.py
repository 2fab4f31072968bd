"""SearchBox: the white-block search of thesis 7.2.1 (Fig. 7.2), one function a step.

    frame = cvQueryFrame(capture)              # the webcam's BGR frame (capture.py)
    cvResize(frame, src, CV_INTER_LINEAR)      # to WIDTH x HEIGHT, for frame rate
    cvCvtColor(src, hsv, CV_HSV2BGR)           # the trick: the BGR frame read as if HSV
    cvCvtPixToPlane(hsv, h, s, v, 0)           # the three planes
    thresh(s, THRESH)                          # binary: the target black (s and v: below)
    XErode / YErode                            # remove short black runs (noise, the lines)
    XCombine / YCombine                        # join a target broken by short white gaps
    XLongErode / YLongErode                    # remove black runs longer than a block
    x_serch / y_serch                          # the widest run across, the tallest down
    Judge()                                    # a block or not, and its image point
    trans2real2(HEIGHT, WIDTH, 1)              # image point -> robot coordinates (calibration.py)

**Polarity.** The thesis's filters "remove short (long) *black* segments" (去掉较短的黑线片断)
and Combine "joins the broken target region": in its binary image the target is black.
``thresh`` makes it so: a pixel of the S plane at or above THRESH (the block) becomes 0,
everything else 255. The images are numpy uint8 arrays, 0 or 255, as IplImages were.

**The plane.** The thesis thresholds the ``s`` plane. On our webcam a white block's sides sit
where OpenCV's 8-bit hue wraps (B = 180): ``s`` drops them with the light while ``v`` keeps
them, so the target is the larger of the two (``TARGET_PLANES``; docs/VISION.md, "Which
plane is thresholded", has the figures).

**Perspective** ("采用了透视的思想"): each run filter's threshold is interpolated by image
row, linearly from the FAR value at the top row to the NEAR value at the bottom row. A
vertical run is judged at its middle row. The NEAR/FAR values are measured from the
calibration images (``calibration.py``, docs/VISION.md): GEZI from the white lines'
width (what the short-run filters must remove), FANGKUAI from a block's size (what the
long-run filters must keep).

A run filter over every row is a numpy job: the runs of a whole image come out of one
``np.diff`` of the padded mask, and a set of runs is painted back with one cumulative sum.
"""

from functools import lru_cache

import cv2
import numpy as np

WIDTH, HEIGHT = 160, 120  # the program's working size after cvResize (ours: a quarter of the 320 x 240 webcam frame's area)
THRESH = 200  # ours: the level of the target on the s and v planes: a white block reads 200-255 on one of them at every lighting, the green floor 20-65 on both (docs/VISION.md)

BLACK, WHITE = 0, 255


# -- the steps ------------------------------------------------------------------------
def cvResize(frame: np.ndarray) -> np.ndarray:
    """The frame scaled to WIDTH x HEIGHT, CV_INTER_LINEAR."""
    return cv2.resize(frame, (WIDTH, HEIGHT), interpolation=cv2.INTER_LINEAR)


def cvCvtColor_HSV2BGR(src: np.ndarray) -> np.ndarray:
    """The thesis's trick: the BGR image converted as though it were HSV (B read as H, G as S,
    R as V; OpenCV's 8-bit hue is 0..180, so B above 180 wraps round the hue circle)."""
    return cv2.cvtColor(src, cv2.COLOR_HSV2BGR)


def cvCvtPixToPlane(hsv: np.ndarray):
    """(h, s, v): the three planes of the converted image, in their channel order."""
    return cv2.split(hsv)


def thresh(s: np.ndarray, level: int = THRESH) -> np.ndarray:
    """Binary image: BLACK (0) where s >= level (the target), WHITE (255) elsewhere."""
    return binary_image(s >= level)


@lru_cache(maxsize=64)
def row_thresholds(near: float, far: float, height: int = HEIGHT) -> np.ndarray:
    """The threshold of each image row: FAR at row 0 (the top, far away), NEAR at the bottom
    (an image of one row is all bottom). Read-only: the table's few pairs are cached."""
    if height == 1:
        out = np.full(1, float(near))
    else:
        out = far + (near - far) * np.arange(height) / (height - 1)
    out.setflags(write=False)
    return out


def XErode(width, height, s, NEAR_GEZI, FAR_GEZI):
    """Remove the black runs across a row shorter than the row's threshold (横向去掉较短的黑线片断)."""
    return _filter_runs(s, row_thresholds(NEAR_GEZI, FAR_GEZI, height), "short", axis=1)


def YErode(width, height, s, NEAR_GEZI, FAR_GEZI):
    """Remove the black runs down a column shorter than the threshold at their middle row."""
    return _filter_runs(s, row_thresholds(NEAR_GEZI, FAR_GEZI, height), "short", axis=0)


def XCombine(width, height, s, NEAR_GEZI, FAR_GEZI):
    """Join black runs across a row separated by a white gap shorter than the threshold."""
    return _filter_runs(s, row_thresholds(NEAR_GEZI, FAR_GEZI, height), "gap", axis=1)


def YCombine(width, height, s, NEAR_GEZI, FAR_GEZI):
    """Join black runs down a column separated by a white gap shorter than the threshold."""
    return _filter_runs(s, row_thresholds(NEAR_GEZI, FAR_GEZI, height), "gap", axis=0)


def XLongErode(width, height, s, NEAR_FANGKUAI, FAR_FANGKUAI):
    """Remove the black runs across a row longer than a block there (横向去掉较长的黑线片断)."""
    return _filter_runs(s, row_thresholds(NEAR_FANGKUAI, FAR_FANGKUAI, height), "long", axis=1)


def YLongErode(width, height, s, NEAR_FANGKUAI, FAR_FANGKUAI):
    """Remove the black runs down a column longer than a block at their middle row."""
    return _filter_runs(s, row_thresholds(NEAR_FANGKUAI, FAR_FANGKUAI, height), "long", axis=0)


def x_serch(s, height=HEIGHT, width=WIDTH):
    """The widest black run across any row: (row, x_first, x_last), or None."""
    return _widest(s, axis=1)


def y_serch(s, height=HEIGHT, width=WIDTH):
    """The tallest black run down any column: (column, y_first, y_last), or None."""
    return _widest(s, axis=0)


TARGET_PLANES = "s+v"
MIN_HEIGHT_PX = 2  # ours: the least height of a found block, px
MIN_ASPECT = 0.5  # ours: a block's image is at least this tall for its width (a cube's face and top: about 1 to 2)


def Judge(xrun, yrun, min_px: float):
    """Is there a block, and where in the image? ``xrun``/``yrun`` from x_serch/y_serch.

    A block needs the widest run at least ``min_px`` across, the tallest MIN_HEIGHT_PX
    down and at least MIN_ASPECT of the widest (a cube's face and top; a sliver of a robot's
    edge or a line is wide and thin), the two crossing each other (the widest row lies
    within the tallest column's extent and that column within the row's), and its bottom
    inside the frame (a block cut by the frame's bottom edge has no foot to locate). Its
    image point is the middle of the widest row across and the bottom of the tallest run
    down: where its front face meets the floor. Returns (u, v) in pixels of the
    WIDTH x HEIGHT image, or None."""
    if xrun is None or yrun is None:
        return None
    row, x0, x1 = xrun
    col, y0, y1 = yrun
    width, height = x1 - x0 + 1, y1 - y0 + 1
    if width < min_px or height < max(MIN_HEIGHT_PX, MIN_ASPECT * width) or y1 >= HEIGHT - 1:
        return None
    if not (y0 <= row <= y1 and x0 <= col <= x1):
        return None
    return (x0 + x1) / 2.0, float(y1)


# -- the run machinery (numpy) -------------------------------------------------------
def runs(mask: np.ndarray):
    """Runs of True along each row of a 2-D bool array: (rows, starts, ends), ends exclusive,
    in row order, then column order. A row padded with False at both ends changes level an
    even number of times, starts and ends in turn: one flat search finds them all."""
    h, w = mask.shape
    padded = np.zeros((h, w + 2), bool)
    padded[:, 1:-1] = mask
    edges = np.flatnonzero(padded[:, 1:] != padded[:, :-1])  # in the (h, w + 1) array of changes
    starts, ends = edges[0::2], edges[1::2]
    rows = starts // (w + 1)
    return rows, starts - rows * (w + 1), ends - rows * (w + 1)


def paint(shape, rows, starts, ends) -> np.ndarray:
    """A bool array of ``shape`` True on the given runs (one cumulative sum). The runs of a row
    never touch (a run ends before the next begins), so no cell gets two marks."""
    h, w = shape
    delta = np.zeros((h, w + 1), np.int8)
    delta[rows, starts] = 1
    delta[rows, ends] = -1
    return np.cumsum(delta, axis=1, dtype=np.int8)[:, :w] > 0


def _filter_runs(s: np.ndarray, thr_by_row: np.ndarray, what: str, axis: int) -> np.ndarray:
    """One run filter. ``s`` is the thesis's binary image (uint8, the target black), or a bool
    mask of the target (FindBlock passes masks between its steps and makes images only for
    ``stages``); the result is of the same kind."""
    image = s.dtype != bool
    black = (s == BLACK) if image else s
    m = black if axis == 1 else black.T  # work along rows of m
    if what == "gap":
        gaps = ~m
        rows, a, b = runs(gaps)
        inner = (a > 0) & (b < m.shape[1])  # a gap between two black runs, not at an edge
        rows, a, b = rows[inner], a[inner], b[inner]
        thr = thr_by_row[rows] if axis == 1 else thr_by_row[(a + b - 1) // 2]
        keep = (b - a) < thr
        out = m | paint(m.shape, rows[keep], a[keep], b[keep])
    else:
        rows, a, b = runs(m)
        thr = thr_by_row[rows] if axis == 1 else thr_by_row[(a + b - 1) // 2]
        length = b - a
        keep = length >= thr if what == "short" else length <= thr
        out = paint(m.shape, rows[keep], a[keep], b[keep])
    if axis == 0:
        out = out.T
    return binary_image(out) if image else out


def binary_image(mask: np.ndarray) -> np.ndarray:
    """A target mask as the thesis's binary image: the target black."""
    return np.where(mask, BLACK, WHITE).astype(np.uint8)


def _widest(s: np.ndarray, axis: int):
    m = (s == BLACK) if s.dtype != bool else s
    if axis == 0:
        m = m.T
    rows, a, b = runs(m)
    if len(rows) == 0:
        return None
    i = int(np.argmax(b - a))  # the first of the widest
    return int(rows[i]), int(a[i]), int(b[i]) - 1


# -- the whole search -----------------------------------------------------------------
def SearchBox(frame: np.ndarray, table, stages: dict | None = None, mask: np.ndarray | None = None):
    """7.2.1 on one webcam frame: the block's (x_mm, y_mm) in robot coordinates, or None.

    ``table`` is the reference table (calibration.ReferenceTable: the run filters'
    thresholds and trans2real2). With a dict as ``stages``, each step's image is left in it
    under its function's name (Fig. 7.3 and 7.5 show them), and the image point as "judge".
    ``mask``: the frame's TargetMask when the caller has it already."""
    point = FindBlock(frame, table, stages, mask)
    if point is None:
        return None
    return table.trans2real2(point[0], point[1], 1)


def TargetMask(frame: np.ndarray, stages: dict | None = None) -> np.ndarray:
    """cvResize, the CV_HSV2BGR trick, cvCvtPixToPlane and thresh on one webcam frame: the
    WIDTH x HEIGHT mask of thresh's black pixels (the target; the larger of s and v at THRESH
    or more). The line count (localize.py) and the calibration start from it too. With a dict
    as ``stages``, each step's image is left in it."""
    src = cvResize(frame)
    hsv = cvCvtColor_HSV2BGR(src)
    _h, s, v = cvCvtPixToPlane(hsv)
    mask = (np.maximum(s, v) if TARGET_PLANES == "s+v" else s) >= THRESH
    if stages is not None:
        stages.update(cvResize=src, cvCvtColor=hsv, s=s, thresh=binary_image(mask))
    return mask


def FindBlock(frame: np.ndarray, table, stages: dict | None = None, mask: np.ndarray | None = None):
    """SearchBox up to Judge: the block's image point (u, v) in the WIDTH x HEIGHT image, or None.
    ``mask``: the frame's TargetMask when the caller has it already."""
    b = TargetMask(frame, stages) if mask is None else mask
    keep = stages is not None
    gx, gy, fk = table.gezi_x, table.gezi_y, table.fangkuai
    for name, fn, (near, far) in (("XErode", XErode, gx), ("YErode", YErode, gy), ("XCombine", XCombine, gx),
                                  ("YCombine", YCombine, gy), ("XLongErode", XLongErode, fk),
                                  ("YLongErode", YLongErode, fk)):
        b = fn(WIDTH, HEIGHT, b, near, far)
        if keep:
            stages[name] = binary_image(b)
    point = Judge(x_serch(b), y_serch(b), table.min_px)
    if keep:
        stages["judge"] = point
    return point

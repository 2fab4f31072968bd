"""AvoidCollison: the obstacle search of thesis 7.2.2 (Fig. 7.6, 7.7).

    gray = the webcam frame in grey
    cvCanny(gray, edge, edge_thresh, edge_thresh * 3, 3)
    detectComplex()     # 20 x 20 pixel cells with many edge pixels, binarised
    localComplex()      # each group of such cells located as a block is; the main board
                        # marks its grid map there and plans again

Canny runs on the webcam's own 320 x 240 frame (the block search's 160 x 120 would leave
a 20 x 20 cell a sixth of the view across). A cell is "complex" when it holds more edge
pixels than its row's count in ``reference.json``'s ``complex_edges``: the calibration
measures the most any cell of that row gives on the bare field (the white lines' edges,
their crossings; a far row holds more line in a cell than a near one) and sets the count
a quarter above it, so the painted grid never counts and the busy sides of a robot do. Cells that touch
(8-neighbours) are one obstacle; its near edge, the bottom row of its lowest cells, lies
on the floor, and ``trans2real2`` (mode 0) maps its two ends and its middle to robot
coordinates.
"""

import cv2
import numpy as np

CELL_PX = 20  # 7.2.2: "以 20*20 像素的方格为单位"
EDGE_THRESH = 50  # ours: cvCanny's low threshold (the high one is 3 x, as printed); grey levels


def cvCanny(gray: np.ndarray, edge_thresh: int = EDGE_THRESH) -> np.ndarray:
    """``cvCanny(gray, edge, edge_thresh[0], edge_thresh[0] * 3, 3)``: 255 on edges."""
    return cv2.Canny(gray, edge_thresh, edge_thresh * 3, apertureSize=3)


def edge_counts(edge: np.ndarray) -> np.ndarray:
    """Edge pixels in each CELL_PX x CELL_PX cell: (rows, columns) of cells."""
    h, w = edge.shape
    cells = (edge[: h - h % CELL_PX, : w - w % CELL_PX] > 0).reshape(h // CELL_PX, CELL_PX, w // CELL_PX, CELL_PX)
    return cells.sum(axis=(1, 3))


def detectComplex(edge: np.ndarray, complex_edges) -> np.ndarray:
    """The cells with more edge pixels than their row's ``complex_edges``: a bool (rows, columns) map."""
    return edge_counts(edge) > np.asarray(complex_edges, float)[:, None]


def localComplex(cells: np.ndarray, table, frame_width: int) -> list[dict]:
    """Each group of touching complex cells as an obstacle: its near edge's left end, middle
    and right end on the floor, in robot coordinates (mm), nearest first."""
    n, labels = cv2.connectedComponents(cells.astype(np.uint8), connectivity=8)
    scale = table.data["image"][0] / frame_width  # frame pixels -> the table's
    out = []
    for k in range(1, n):
        rows, cols = np.nonzero(labels == k)
        bottom = rows.max()
        low = cols[rows == bottom]
        v = (bottom + 1) * CELL_PX * scale - 0.5  # the cells' bottom edge, in the table's pixels
        # the cells' outer edges: frame pixel c * CELL_PX's left edge is table pixel c * CELL_PX * scale - 0.5
        u0, u1 = low.min() * CELL_PX * scale - 0.5, (low.max() + 1) * CELL_PX * scale - 0.5
        lx, ly = table.trans2real2(u0, v, 0)
        rx, ry = table.trans2real2(u1, v, 0)
        mx, my = table.trans2real2((u0 + u1) / 2, v, 0)
        out.append({"x_mm": round(mx, 1), "y_mm": round(my, 1), "left": [round(lx, 1), round(ly, 1)],
                    "right": [round(rx, 1), round(ry, 1)], "cells": int(len(rows))})
    out.sort(key=lambda o: o["x_mm"])
    return out


def AvoidCollison(frame: np.ndarray, table, stages: dict | None = None) -> list[dict]:
    """7.2.2 on one webcam frame: the obstacles ahead (localComplex's list)."""
    gray = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
    edge = cvCanny(gray)
    cells = detectComplex(edge, table.data["complex_edges"])
    if stages is not None:
        stages.update(gray=gray, cvCanny=edge, detectComplex=_cell_image(cells, edge.shape), cells=cells)
    return localComplex(cells, table, frame.shape[1])


def _cell_image(cells: np.ndarray, shape) -> np.ndarray:
    """The complex cells as a black-on-white image of the frame's size (Fig. 7.7 c)."""
    img = np.full(shape, 255, np.uint8)
    big = cells.repeat(CELL_PX, axis=0).repeat(CELL_PX, axis=1)
    img[: big.shape[0], : big.shape[1]][big] = 0
    return img

"""The planning grid of thesis 6.3.1, derived from the field file.

(38 + 2) x (32 + 2) cells of 250 mm: 32 across x, 38 along y, plus one blocked
border cell all round. ``grid[iy, ix]`` (numpy uint8, shape (40, 34)): row iy is
the thesis' "vertical" index 1..38 (along y), column ix the "horizontal" index
1..32 (along x); 0 = free, 1 = blocked. Cell (ix, iy) covers
x in [x_min + (ix-1)*cell, x_min + ix*cell], y likewise from y_min, so the white
lines (at 250 mod 500) run along cell edges and each line crossing is a cell corner.
A cell is blocked if any obstacle (grown by ``grid.inflate``) overlaps it.

``reachable_grid(field, clearance_mm=C)`` is the planner's map (the main board's ROM,
thesis 6.3.1: "可以到达的点置位 0, 不可到达的点置为 1"): a cell is reachable when the
robot's rotation centre can stand on the cell's centre, so it is blocked when that
centre is nearer than C to an obstacle or to the fence (docs/PLANNING.md).
"""

import numpy as np


def _overlaps(o, x0, y0, x1, y1, grow) -> bool:
    if o.shape == "circle":
        cx, cy = o.center
        nx = min(max(cx, x0), x1)
        ny = min(max(cy, y0), y1)
        return (nx - cx) ** 2 + (ny - cy) ** 2 < (o.radius + grow) ** 2
    bx0, by0, bx1, by1 = o.bounds()
    return bx0 - grow < x1 and bx1 + grow > x0 and by0 - grow < y1 and by1 + grow > y0


def build_grid(field) -> np.ndarray:
    b = field.border
    g = np.zeros((field.cells_y + 2 * b, field.cells_x + 2 * b), dtype=np.uint8)
    if b:  # (with b = 0, g[-b:] would be the whole grid)
        g[:b, :] = g[-b:, :] = g[:, :b] = g[:, -b:] = 1
    c = field.cell
    for iy in range(1, field.cells_y + 1):
        y0 = field.y_min + (iy - 1) * c
        for ix in range(1, field.cells_x + 1):
            x0 = field.x_min + (ix - 1) * c
            for o in field.obstacles:
                if _overlaps(o, x0, y0, x0 + c, y0 + c, field.inflate):
                    g[iy - 1 + b, ix - 1 + b] = 1
                    break
    return g


def obstacle_distance(o, x, y):
    """Distance from (x, y) (numbers or numpy arrays) to obstacle ``o``'s outline (0 inside)."""
    if o.shape == "circle":
        cx, cy = o.center
        return np.maximum(np.hypot(x - cx, y - cy) - o.radius, 0.0)
    bx0, by0, bx1, by1 = o.bounds()
    dx = np.maximum(np.maximum(bx0 - x, x - bx1), 0.0)
    dy = np.maximum(np.maximum(by0 - y, y - by1), 0.0)
    return np.hypot(dx, dy)


def reachable_grid(field, clearance_mm: float) -> np.ndarray:
    """The planning map for a robot needing ``clearance_mm`` round its rotation centre:
    1 where a cell's centre is nearer than that to an obstacle or the fence (border included)."""
    b, c = field.border, field.cell
    x = field.x_min + (np.arange(field.cells_x) + 0.5) * c
    y = field.y_min + (np.arange(field.cells_y) + 0.5) * c
    X, Y = np.meshgrid(x, y)
    near = np.minimum(np.minimum(X - field.x_min, field.x_max - X), np.minimum(Y - field.y_min, field.y_max - Y))
    for o in field.obstacles:
        near = np.minimum(near, obstacle_distance(o, X, Y))
    g = np.ones((field.cells_y + 2 * b, field.cells_x + 2 * b), dtype=np.uint8)
    g[b:b + field.cells_y, b:b + field.cells_x] = near < clearance_mm
    return g


def cell_of(field, x: float, y: float) -> tuple[int, int]:
    """(ix, iy) of the cell holding (x, y), 1-based as in the thesis."""
    return int((x - field.x_min) // field.cell) + 1, int((y - field.y_min) // field.cell) + 1


def cell_center(field, ix: int, iy: int) -> tuple[float, float]:
    c = field.cell
    return field.x_min + (ix - 0.5) * c, field.y_min + (iy - 0.5) * c

"""The planning grid of thesis 6.3.1, derived from the field file.

(38 + 2) x (32 + 2) cells of 250 mm: 32 across x, 38 along y, plus one blocked
border cell all round. ``grid[iy, ix]`` (numpy uint8, shape (40, 34)): row iy is
the thesis' "vertical" index 1..38 (along y), column ix the "horizontal" index
1..32 (along x); 0 = free, 1 = blocked. Cell (ix, iy) covers
x in [x_min + (ix-1)*cell, x_min + ix*cell], y likewise from y_min, so the white
lines (at 250 mod 500) run along cell edges and each line crossing is a cell corner.
A cell is blocked if any obstacle (grown by ``grid.inflate``) overlaps it.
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


def cell_of(field, x: float, y: float) -> tuple[int, int]:
    """(ix, iy) of the cell holding (x, y), 1-based as in the thesis."""
    return int((x - field.x_min) // field.cell) + 1, int((y - field.y_min) // field.cell) + 1


def cell_center(field, ix: int, iy: int) -> tuple[float, float]:
    c = field.cell
    return field.x_min + (ix - 0.5) * c, field.y_min + (iy - 0.5) * c

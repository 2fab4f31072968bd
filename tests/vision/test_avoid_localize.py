"""The obstacle search of 7.2.2 and the line count of 7.2.3: each step on small images by hand,
then on rendered frames against the field file's own lines and robots placed by hand."""

import numpy as np
import pytest

from robocon.field.world import World
from robocon.vision import avoid, calibration, localize, searchbox
from robocon.vision.searchbox import BLACK, WHITE


def test_edge_counts_sum_each_20_px_cell():
    edge = np.zeros((40, 60), np.uint8)
    edge[5, 0:20] = 255  # 20 edge pixels in cell (0, 0)
    edge[30:35, 45] = 255  # 5 in cell (1, 2)
    assert avoid.edge_counts(edge).tolist() == [[20, 0, 0], [0, 0, 5]]


def test_detect_complex_holds_each_row_of_cells_to_its_own_count():
    edge = np.zeros((40, 40), np.uint8)
    edge[0:10, 0:10] = 255  # 100 in cell (0, 0)
    edge[20:30, 20:30] = 255  # 100 in cell (1, 1)
    # the far row (top) allows 120 (the bare field's lines are denser there), the near row 50
    assert avoid.detectComplex(edge, [120, 50]).tolist() == [[False, False], [False, True]]


def test_count_line_num_counts_the_smoothed_maxima_that_fill_the_band_and_are_thin():
    w = 40  # the band is columns 10..29: 20 wide, a line needs 0.4 x 20 = 8 after smoothing
    b = np.full((40, w), WHITE, np.uint8)
    b[5, :] = BLACK  # a line across one row thick: [1, 2, 1] / 4 of 20 -> 10 at its row
    b[15, 12:16] = BLACK  # a short piece, 4 of the band: 2 after smoothing
    b[22:34, 10:25] = BLACK  # a block: 15 of the band, but 12 rows tall
    b[:, 20] = BLACK  # a line running ahead: one pixel a row, everywhere
    thin = np.full(40, 4.0)  # no line is thicker than 4 rows here
    # the line at row 5: 1 + (20 * 2 + 1 + 1) / 4 ... by hand: rows 4, 5, 6 hold 1, 20, 1:
    # smoothed row 5 = (1 + 40 + 1) / 4 = 10.5 >= 8; the block's rows hold 15 (its own column 20
    # inside it): 12 rows at 15 >= 8, taller than 4: not a line
    assert localize.CountLineNum(b, 0, thin) == 1
    assert localize.CountLineNum(b, 0, None) == 2  # without the thickness the block would count
    assert localize.CountLineNum(b, 10, thin) == 0  # the line at row 5 is beyond the reach row 10


def _world(others: bool):
    w = World(config={} if others else {"others": {}}, seed=5)
    return w, {n: (200.0 + 250 * i, 4600.0, None) for i, n in enumerate(w.block_positions())}


@pytest.mark.parametrize("x,expected", [(6500.0, 2), (7000.0, 1), (5400.0, 2), (7300.0, 0), (2000.0, 2)])
def test_the_lines_counted_ahead_are_the_field_file_s_within_reach(x, expected):
    """Heading along y = -3000 towards the east fence, within the 5 deg the count allows: the
    lines across (the field file's, x = 250 mod 500) between the view's near edge (0.64 m)
    and REACH_MM (1.5 m) ahead, at three lightings and on three as-built fields: from 6500,
    7250 and 7750; from 7000, 7750; from 5400, 6250 and 6750 (7250 is 1.85 m ahead); from 7300
    none (7750 is 450 mm ahead, below the view); from 2000, 2750 and 3250."""
    table = calibration.load()
    for seed in (1, 5, 8):
        w = World(config={"others": {}}, seed=seed)
        park = {n: (200.0 + 250 * i, 4600.0, None) for i, n in enumerate(w.block_positions())}
        assert len([g for g in w.field.x_lines if 640.0 <= g - x <= localize.REACH_MM]) == expected
        for heading in (-4.0, 0.0, 3.0):
            w.pose({"robot": (x, -3000.0, heading)}, park)
            for t_s in (0.0, 1.75, 5.25):
                assert localize.Localize(w.render_camera(round(t_s * 1e9)), table) == expected, (seed, heading, t_s)


def test_a_block_ahead_is_not_a_line():
    table = calibration.load()
    w, park = _world(False)
    w.pose({"robot": (2000.0, -3000.0, 0.0)}, {**park, "white_own_1": (2700.0, -3000.0, None)})
    # the lines 750 and 1250 ahead, the block 700 ahead in front of the first: never a third
    assert localize.Localize(w.render_camera(0), table) <= 2


def test_a_bare_field_has_no_obstacle_and_another_robot_is_found_at_its_near_face():
    w, park = _world(True)
    table = calibration.load()
    names = list(w.others)
    far = {n: (7000.0, 2500.0 + 600 * i, 0.0) for i, n in enumerate(names)}  # in the rival half, unseen
    w.pose({"robot": (2000.0, -3000.0, 0.0), **far}, park)
    for t_s in (0.0, 1.75, 5.25):
        assert avoid.AvoidCollison(w.render_camera(round(t_s * 1e9)), table) == []
    # one robot square across the view: the bridge car, 700 long and 500 wide, its length across
    # (heading 90) and its centre 1500 mm ahead: its near face 1250 ahead, 700 wide
    length, width = w.others[names[0]].size
    w.pose({"robot": (2000.0, -3000.0, 0.0), **far, names[0]: (3500.0, -3000.0, 90.0)}, park)
    obstacles = avoid.AvoidCollison(w.render_camera(0), table)
    assert obstacles
    near_face, half = 1500.0 - width / 2, length / 2
    for o in obstacles:  # every group of complex cells lies on the robot (its footprint, 100 mm grown)
        for x, y in (o["left"], o["right"], (o["x_mm"], o["y_mm"])):
            assert near_face - 100.0 <= x <= 1500.0 + width / 2 + 100.0 and abs(y) <= half + 100.0, o
    # and the nearest is at its near face: a 20 px cell is ~60 mm of floor there; the lowest of its
    # sides can be too plain to count, which puts the foot farther, never nearer (docs/VISION.md)
    assert obstacles[0]["x_mm"] == pytest.approx(near_face + 50.0, abs=100.0)


def test_a_block_is_not_an_obstacle():
    w, park = _world(False)
    w.pose({"robot": (2000.0, -3000.0, 0.0)}, {**park, "white_own_1": (3250.0, -2900.0, None)})
    frame = w.render_camera(0)
    assert avoid.AvoidCollison(frame, calibration.load()) == []
    assert searchbox.SearchBox(frame, calibration.load()) is not None

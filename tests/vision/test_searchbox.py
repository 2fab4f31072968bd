"""The white-block search of thesis 7.2.1, step by step on small synthetic images with answers
worked by hand: the polarity (the target black), each run filter with its perspective
threshold, the widest-run searches and Judge."""

import numpy as np
import pytest

from robocon.vision import searchbox as sb
from robocon.vision.searchbox import BLACK, WHITE


def _image(rows: list[str]) -> np.ndarray:
    """'#' black (target), '.' white."""
    return np.array([[BLACK if c == "#" else WHITE for c in r] for r in rows], np.uint8)


def _text(img: np.ndarray) -> list[str]:
    return ["".join("#" if v == BLACK else "." for v in row) for row in img]


def test_thresh_makes_the_target_black():
    s = np.array([[0, sb.THRESH - 1, sb.THRESH, 255]], np.uint8)
    assert sb.thresh(s).tolist() == [[WHITE, WHITE, BLACK, BLACK]]


def test_row_thresholds_run_from_far_at_the_top_to_near_at_the_bottom():
    assert sb.row_thresholds(10.0, 2.0, 5).tolist() == [2.0, 4.0, 6.0, 8.0, 10.0]


def test_xerode_removes_black_runs_shorter_than_the_rows_threshold():
    # thresholds by row (3 rows): far 2 at the top, 3 in the middle, near 4 at the bottom
    img = _image(["#..###.####.",
                  "##.###.####.",
                  "###.####..##"])
    out = sb.XErode(12, 3, img, 4, 2)
    # top (>= 2 kept): the single pixel goes; middle (>= 3): the pair goes; bottom (>= 4): 3 and 2 go
    assert _text(out) == ["...###.####.",
                          "...###.####.",
                          "....####...."]


def test_yerode_judges_a_vertical_run_at_its_middle_row():
    # one column; 7 rows, thresholds 1..7 from the top (far 1, near 7)
    col = ["#", "#", ".", ".", "#", "#", "#"]
    img = _image(col)
    out = sb.YErode(1, 7, img, 7, 1)
    # the run at rows 0-1 (middle row 0: threshold 1) stays; rows 4-6 (middle 5: 6) is shorter: gone
    assert _text(out) == ["#", "#", ".", ".", ".", ".", "."]


def test_xcombine_joins_short_gaps_between_runs_but_not_from_the_frame_edge():
    img = _image(["..##.##...##.....#"])
    out = sb.XCombine(18, 1, img, 3, 3)
    # gaps of 1 and 3 between runs: the 1 is joined (< 3), the 3 is not; the edge gaps stay white
    assert _text(out) == ["..#####...##.....#"]


def test_ycombine_joins_a_block_broken_by_a_row_of_noise():
    img = _image(["#", "#", ".", "#", "#", ".", ".", ".", "#"])
    out = sb.YCombine(1, 9, img, 2, 2)
    assert _text(out) == ["#", "#", "#", "#", "#", ".", ".", ".", "#"]


def test_xlongerode_removes_runs_longer_than_a_block():
    img = _image(["####.##########.##",
                  "####.##########.##"])
    out = sb.XLongErode(18, 2, img, 10, 4)
    # top row: a block is at most 4 wide there, so the 10 goes; bottom: at most 10, all stay
    assert _text(out) == ["####............##",
                          "####.##########.##"]


def test_ylongerode_removes_a_tall_column():
    img = _image(["#."] * 6)
    out = sb.YLongErode(2, 6, img, 5, 5)
    assert _text(out) == [".."] * 6


def test_x_serch_and_y_serch_find_the_widest_and_tallest_runs():
    img = _image([".....",
                  ".###.",
                  "#####",
                  ".#...",
                  ".#..."])
    assert sb.x_serch(img) == (2, 0, 4)  # row 2, columns 0..4
    assert sb.y_serch(img) == (1, 1, 4)  # column 1, rows 1..4
    assert sb.x_serch(_image(["...", "..."])) is None


def test_judge_places_the_block_at_its_widest_rows_middle_and_its_tallest_runs_bottom():
    assert sb.Judge((50, 40, 59), (45, 44, 60), 8) == (49.5, 60.0)
    assert sb.Judge((50, 40, 59), (70, 44, 60), 8) is None  # the tallest run is beside the widest: two things
    assert sb.Judge((50, 40, 59), (45, 52, 60), 8) is None  # the widest row is not within the tallest run
    assert sb.Judge((50, 40, 44), (42, 44, 60), 8) is None  # 5 px across: smaller than min_px
    assert sb.Judge((50, 40, 59), (45, 44, sb.HEIGHT - 1), 8) is None  # cut by the frame's bottom edge
    assert sb.Judge(None, (45, 44, 60), 8) is None


def test_a_run_filter_over_a_whole_frame_is_the_per_row_rule():
    """The numpy run machinery against a plain loop over every row, on a random binary frame."""
    rng = np.random.default_rng(3)
    img = np.where(rng.random((sb.HEIGHT, sb.WIDTH)) < 0.4, BLACK, WHITE).astype(np.uint8)
    thr = sb.row_thresholds(9.0, 2.0)
    out = sb.XErode(sb.WIDTH, sb.HEIGHT, img, 9.0, 2.0)
    for r in range(sb.HEIGHT):
        row = img[r] == BLACK
        want = np.zeros(sb.WIDTH, bool)
        c = 0
        while c < sb.WIDTH:
            if row[c]:
                e = c
                while e < sb.WIDTH and row[e]:
                    e += 1
                if e - c >= thr[r]:
                    want[c:e] = True
                c = e
            else:
                c += 1
        assert ((out[r] == BLACK) == want).all(), r

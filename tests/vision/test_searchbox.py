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
    # one column of 11 rows, thresholds 0..10 from the top (far 0, near 10)
    def column(rows):
        return _image(["#" if r in rows else "." for r in range(11)])

    # rows 3-6, 4 long: middle row 4, threshold 4: kept (judged at its end row 6, threshold 6, it would go)
    assert _text(sb.YErode(1, 11, column(range(3, 7)), 10, 0)) == _text(column(range(3, 7)))
    # rows 4-8, 5 long: middle row 6, threshold 6: removed (judged at its start row 4, threshold 4, it would stay)
    assert _text(sb.YErode(1, 11, column(range(4, 9)), 10, 0)) == _text(column([]))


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
    assert sb.Judge((30, 40, 59), (45, 44, 70), 8) is None  # the widest row (30) is above the tallest run
    assert sb.Judge((50, 40, 44), (42, 44, 60), 8) is None  # 5 px across: smaller than min_px
    assert sb.Judge((50, 40, 59), (45, 44, sb.HEIGHT - 1), 8) is None  # cut by the frame's bottom edge
    assert sb.Judge(None, (45, 44, 60), 8) is None


def _plain(img, thr, what, axis):
    """The run filters by a plain loop over every line of pixels: the rule as the thesis states it."""
    m = (img == BLACK) if axis == 1 else (img == BLACK).T
    out = m.copy() if what == "gap" else np.zeros_like(m)
    for r in range(m.shape[0]):
        line = m[r]
        c, n = 0, len(line)
        while c < n:
            e = c
            while e < n and line[e] == line[c]:
                e += 1
            mid_thr = thr[r] if axis == 1 else thr[(c + e - 1) // 2]
            if line[c] and what == "short" and e - c >= mid_thr:
                out[r, c:e] = True
            elif line[c] and what == "long" and e - c <= mid_thr:
                out[r, c:e] = True
            elif not line[c] and what == "gap" and c > 0 and e < n and e - c < mid_thr:
                out[r, c:e] = True
            c = e
    out = out if axis == 1 else out.T
    return np.where(out, BLACK, WHITE).astype(np.uint8)


@pytest.mark.parametrize("fn,what,axis", [(sb.XErode, "short", 1), (sb.YErode, "short", 0), (sb.XCombine, "gap", 1),
                                          (sb.YCombine, "gap", 0), (sb.XLongErode, "long", 1),
                                          (sb.YLongErode, "long", 0)])
def test_each_run_filter_over_a_whole_frame_is_its_rule_line_by_line(fn, what, axis):
    """The numpy run machinery against a plain loop, on random binary frames of the program's size."""
    rng = np.random.default_rng(3)
    for density in (0.2, 0.5, 0.8):
        img = np.where(rng.random((sb.HEIGHT, sb.WIDTH)) < density, BLACK, WHITE).astype(np.uint8)
        near, far = 9.0, 2.0
        assert (fn(sb.WIDTH, sb.HEIGHT, img, near, far) == _plain(img, sb.row_thresholds(near, far), what, axis)).all()

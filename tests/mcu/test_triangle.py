"""The triangle update of 4.3.5 against the thesis's tables and the sensors' geometry.

The geometry is written out here: side L = 50 mm, sensor 1 at L/sqrt(3) ahead of the
centroid, 2 and 3 at L/(2 sqrt(3)) behind and L/2 to the left and right (body frame x
forward, y left; heading CCW from +x). A line is 30 mm wide."""

from math import atan2, cos, degrees, radians, sin, sqrt

import pytest

from robocon.mcu_main.fls import Fls
from robocon.mcu_main.single_basis import SingleBasisUpdate
from robocon.mcu_main.triangle import (
    OPTIONS, Classify, MakeLineUpdate, Sector, TriangleUpdate, edgeTable, horizontalNodTable,
    horizontalTable, verticalNodTable, verticalTable,
)

L = 50.0
BODY = [(L / sqrt(3), 0.0), (-L / (2 * sqrt(3)), L / 2), (-L / (2 * sqrt(3)), -L / 2)]
HALF_W = 15.0
ROM = {"lines": {"x": [250.0 + 500 * k for k in range(16)], "y": [-4250.0 + 500 * k for k in range(18)],
                 "width_mm": 30.0},
       "fibre": {"side_mm": L, "centroid_mm": [0.0, 0.0], "sensors_mm": BODY}}
# Table 4.3 as printed: (horizontal, vertical) entry order per 30-degree sector
TABLE_4_3 = [((2, 1), (3, 2)), ((1, 2), (1, 3)), ((2, 3), (3, 1)), ((3, 2), (2, 1)), ((1, 3), (1, 2)),
             ((3, 1), (2, 3)), ((2, 1), (3, 2)), ((1, 2), (1, 3)), ((2, 3), (3, 1)), ((3, 2), (2, 1)),
             ((1, 3), (1, 2)), ((3, 1), (2, 3))]


def _world(h_deg, i):
    c, s = cos(radians(h_deg)), sin(radians(h_deg))
    bx, by = BODY[i]
    return bx * c - by * s, bx * s + by * c


def test_the_weighted_tables_are_the_edge_tables_in_weights_1_2_4():
    """4.3.5: the node tables give the weighted tables; edgeTable maps a weight back to its edge."""
    w = {1: 1, 2: 2, 3: 4}
    for k in range(12):
        for table, nod in ((horizontalTable, horizontalNodTable), (verticalTable, verticalNodTable)):
            a, b = divmod(table[k], 10)
            assert nod[k] == w[a] + w[b]
            assert edgeTable[nod[k]] == table[k]
    assert edgeTable == (300, 300, 300, 12, 300, 13, 23, 123)


def test_each_sectors_pair_is_the_triangle_edge_most_nearly_parallel_to_the_line():
    for k in range(12):
        h = 30 * k + 15
        def angle_to(line_deg, a, b):
            (xa, ya), (xb, yb) = _world(h, a - 1), _world(h, b - 1)
            d = (degrees(atan2(yb - ya, xb - xa)) - line_deg) % 180
            return min(d, 180 - d)
        for line_deg, table in ((0, horizontalTable), (90, verticalTable)):
            best = min((12, 13, 23), key=lambda e: angle_to(line_deg, *divmod(e, 10)))
            assert table[k] == best, (k, line_deg)


def _crossing(h, axis, start=(4000.0, 0.0)):
    """Edges (travel mm, sensor 0..2, level) as the centre advances along heading h from
    ``start`` over the next line of ``axis`` ('y': horizontal line, 'x': vertical)."""
    v = sin(radians(h)) if axis == "y" else cos(radians(h))
    u0 = start[1] if axis == "y" else start[0]
    line = u0 + (250.0 if v > 0 else -250.0)
    events = []
    for i in range(3):
        wx, wy = _world(h, i)
        d0 = (u0 + (wy if axis == "y" else wx)) - line
        sign = 1 if v > 0 else -1
        events.append(((-HALF_W * sign - d0) / v, i, 1))
        events.append(((HALF_W * sign - d0) / v, i, 0))
    return sorted(events), line


@pytest.mark.parametrize("k", range(12))
@pytest.mark.parametrize("axis", ["y", "x"])
def test_crossing_a_line_updates_its_coordinate_when_the_second_sensor_of_table_4_3_enters(k, axis):
    h = 30 * k + 15
    events, line = _crossing(h, axis)
    tri = TriangleUpdate(ROM)
    fls = Fls(0.0, 0.0, h)
    err = (30.0, -40.0)  # FLS error, well within the 250 mm tolerance
    first, second = TABLE_4_3[k][0 if axis == "y" else 1]
    on, snapped = set(), []
    for s, i, level in events:
        ex, ey = 4000.0 + s * cos(radians(h)) + err[0], s * sin(radians(h)) + err[1]
        fls.x, fls.y = ex, ey
        tri.Edge(fls, i, level)
        on = on | {i + 1} if level else on - {i + 1}
        assert on != {1, 2, 3}  # one line: never all three
        if (fls.x, fls.y) != (ex, ey):
            snapped.append((i + 1, level, fls.x, fls.y, ex, ey))
    assert len(snapped) == 1
    sensor, level, x, y, ex, ey = snapped[0]
    assert (sensor, level) == (second, 1)  # the pair's second sensor entering
    if axis == "y":
        assert (x, y) == (ex, line)  # horizontal line: Y onto it, X untouched
    else:
        assert (x, y) == (line, ey)


def test_at_a_crossing_both_coordinates_go_to_it_the_example_of_4_3_3():
    """4.3.3's example has lines on multiples of 500 mm (so has 4.3.4's); our field's are at
    250 mod 500, where the same estimate is nearest the crossing (2750, -1750)."""
    rom_500 = dict(ROM, lines={"x": [500.0 * k for k in range(17)], "y": [500.0 * k for k in range(-9, 10)]})
    for rom, want in ((rom_500, (2500.0, -1500.0)), (ROM, (2750.0, -1750.0))):
        tri = TriangleUpdate(rom)
        fls = Fls(2595.0, -1581.0, 10.0)
        for i in (1, 0, 2):
            tri.Edge(fls, i, 1)
        assert fls.pose()[:2] == want
    assert tri.counts["crossing"] == 1


def test_a_lone_sensor_or_the_third_edge_updates_nothing():
    """Sector 0: horizontal pair 12, vertical 23; sensors 1 and 3 (edge 13) mean neither."""
    assert [Classify(s, 0) for s in range(8)] == [None, None, None, "horizontal", None, None, "vertical", "crossing"]
    tri = TriangleUpdate(ROM)
    fls = Fls(1010.0, 990.0, 0.0)
    tri.Edge(fls, 0, 1)
    tri.Edge(fls, 2, 1)
    assert fls.pose()[:2] == (1010.0, 990.0) and fls.snaps == 0


def test_the_heading_is_normalised_to_0_360_before_the_sector():
    assert [Sector(a) for a in (0.0, 29.999, 30.0, 359.9, -15.0, 375.0, -675.0, -1e-12)] == [0, 0, 1, 11, 11, 0, 1, 11]


def _horizontal_hit(y_est, options=None):
    """Sector 0, sensors 2 then 1: a horizontal line; the true line is y = 750."""
    tri = TriangleUpdate(ROM, options)
    fls = Fls(3000.0, y_est, 5.0)
    tri.Edge(fls, 1, 1)
    tri.Edge(fls, 0, 1)
    return fls.y, tri


def test_within_half_the_spacing_the_nearest_line_is_the_right_one_beyond_it_is_the_next():
    assert _horizontal_hit(750.0 + 240.0)[0] == 750.0
    assert _horizontal_hit(750.0 - 249.0)[0] == 750.0
    # off by 260 mm: 240 from the line at 1250, which the update takes: 500 mm wrong
    assert _horizontal_hit(750.0 + 260.0)[0] == 1250.0
    assert _horizontal_hit(750.0 - 260.0)[0] == 250.0


def test_a_lower_tolerance_refuses_instead_of_snapping_far():
    y, tri = _horizontal_hit(750.0 + 150.0, {"triangle_tolerance_mm": 100.0})
    assert y == 900.0 and tri.counts["refused"] == 1
    assert _horizontal_hit(750.0 + 90.0, {"triangle_tolerance_mm": 100.0})[0] == 750.0


def test_edge_snap_puts_the_pairs_midpoint_on_the_line_not_the_centre():
    """Heading 0, sensors 1 and 2 on y = 750: their midpoint is (7.217, 12.5) from the centre."""
    for snap, want in (("centre", 750.0), ("edge", 750.0 - 12.5)):
        tri = TriangleUpdate(ROM, {"triangle_snap": snap})
        fls = Fls(3000.0, 745.0, 0.0)
        tri.Edge(fls, 1, 1)
        tri.Edge(fls, 0, 1)
        assert fls.y == pytest.approx(want)


def test_the_build_option_picks_the_update():
    assert OPTIONS.defaults["localisation"] == "triangle"
    assert isinstance(MakeLineUpdate(ROM), TriangleUpdate)
    assert MakeLineUpdate(ROM, {"localisation": "none", "fls_form": "arc"}) is None
    single = MakeLineUpdate(ROM, {"localisation": "single_vote", "outside_r_mm": 50.0})
    assert isinstance(single, SingleBasisUpdate) and single.vote and single.outside_r == 50.0


def test_table_4_3s_entry_order_is_the_triangles_geometry_in_every_sector():
    # the firmware's transcription of Table 4.3 (ENTRY_ORDER): a robot advancing at any heading
    # inside a sector meets a horizontal line with the pair sensor farthest along y first (the
    # one farthest along x for a vertical line), worked from the world's triangle (sensor 1
    # ahead, 2 left, 3 right)
    from robocon.field.fibre import triangle_positions
    from robocon.mcu_main.triangle import ENTRY_ORDER

    corners = triangle_positions(50.0, (0.0, 0.0))
    for sector in range(12):
        for step in range(1, 30):
            th = radians(30 * sector + step)
            world = [(ax * cos(th) - ay * sin(th), ax * sin(th) + ay * cos(th)) for ax, ay in corners]
            along = (1 if cos(th) > 0 else -1, 1 if sin(th) > 0 else -1)
            pairs = (horizontalTable[sector], verticalTable[sector])
            got = []
            for axis, pair in ((1, pairs[0]), (0, pairs[1])):
                a, b = pair // 10, pair % 10
                got.append(tuple(sorted((a, b), key=lambda i: -along[axis] * world[i - 1][axis])))
            assert tuple(got) == ENTRY_ORDER[sector] == TABLE_4_3[sector], (sector, step)

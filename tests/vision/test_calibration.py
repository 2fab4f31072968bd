"""trans2real2 and the reference table (thesis 7.2.1, Fig. 7.4): the interpolation by hand on a
table whose answer is known, the block's half-depth along the ray, the packaged table being
what `robocon calibrate-camera` builds today, the crossings it found being where the
pinhole camera puts them, and the whole search locating blocks on rendered frames."""

import json
from math import hypot

import numpy as np
import pytest

from robocon.field.camera import camera_axes
from robocon.field.world import World
from robocon.sim import camera_calibration as cc
from robocon.vision import calibration, searchbox


def _table(points):
    return calibration.load({"floor": points, "gezi_x": [1, 1], "gezi_y": [1, 1], "fangkuai": [9, 9], "min_px": 1,
                             "camera": {"mount_x_mm": 250.0, "height_mm": 450.0}})


def test_trans2real2_reproduces_an_affine_table_exactly_and_interpolates_between_its_points():
    # a table made by hand from x = 2000 - 10 v, y = 80 - u on a 9 x 9 grid of pixels: an affine
    # map, which the local least-squares affine fit returns exactly anywhere
    pts = [[u, v, 2000 - 10 * v, 80 - u] for u in range(0, 160, 20) for v in range(0, 120, 15)]
    t = _table(pts)
    for u, v in ((0, 0), (37.5, 52.25), (150.0, 110.0), (10.0, 7.0)):
        x, y = t.trans2real2(u, v, calibration.MODE_FLOOR)
        assert (x, y) == pytest.approx((2000 - 10 * v, 80 - u), abs=1e-6)


def test_a_block_is_half_a_block_beyond_its_foot_along_the_floor_from_the_camera():
    # a table x = 2000 - 10 v, y = 800 - 5 u. The floor point 1250 mm ahead, 0 across (u 160,
    # v 75): the lens's foot is 250 ahead, so the block's centre is 75 mm farther out on that ray,
    # (1325, 0); one on a 3-4-5 ray: the floor point (1050, 600) (u 40, v 95), ray (800, 600) / 1000
    # from the foot, centre (1050 + 60, 600 + 45)
    t = _table([[u, v, 2000 - 10 * v, 800 - 5 * u] for u in range(0, 180, 20) for v in range(0, 120, 15)])
    assert t.trans2real2(160.0, 75.0, calibration.MODE_BLOCK) == pytest.approx((1325.0, 0.0))
    assert t.trans2real2(40.0, 95.0, calibration.MODE_BLOCK) == pytest.approx((1110.0, 645.0))
    assert t.trans2real2(40.0, 95.0, calibration.MODE_FLOOR) == pytest.approx((1050.0, 600.0))


def _pinhole_floor(u: float, v: float):
    """The floor point (ahead, left, mm) seen at the program's pixel (u, v), worked from the camera's
    settings alone (an independent pinhole: 50 deg across, 320 x 240, the lens 250 mm ahead of the
    centre and 450 mm up, looking 30 deg down), not from the camera model's code."""
    from math import radians, tan
    fu, fv = (u + 0.25) * 2.0, (v + 0.25) * 2.0  # back to the 320 x 240 frame (cv2.resize's pixel centres)
    f = 160.0 / tan(radians(25.0))
    xc, yc = (fu - 160.0) / f, (fv - 120.0) / f  # camera frame: x right, y down, z along the axis
    t = radians(30.0)
    # the ray's drop per unit along the axis: the axis drops sin t, "down" in the image drops cos t
    down = np.sin(t) + yc * np.cos(t)
    s = 450.0 / down
    ahead = 250.0 + s * (np.cos(t) - yc * np.sin(t))
    left = -s * xc
    return ahead, left


def test_trans2real2_on_the_packaged_table_matches_the_pinhole_over_the_floor_in_view():
    """Every second pixel of the image, inside the table's reference points (the triangles hold
    it), against the floor a pinhole puts there: the median within 10 mm, nine in ten within
    30 mm and every one within 60 mm out to 2 m ahead (the lines are painted a few mm off their
    place; a pixel is 10-30 mm of floor; a triangle spans 62.5 mm). A least-squares fit over the
    nearest six points, which lie on one image line along a floor line, was 780 mm off here."""
    t = calibration.load()
    errs = {}
    for v in range(0, searchbox.HEIGHT, 2):
        for u in range(0, searchbox.WIDTH, 2):
            ahead, left = _pinhole_floor(u, v)
            if ahead > 2000.0 or not _inside(t, u, v):
                continue
            x, y = t.trans2real2(u, v, calibration.MODE_FLOOR)
            errs.setdefault(ahead < 1000.0, []).append(hypot(x - ahead, y - left))
    for near, e in errs.items():
        assert len(e) > 300 and np.median(e) < 10.0 and np.percentile(e, 90) < 30.0, (near, np.median(e))
        assert max(e) < 60.0, (near, max(e))


def _inside(t, u, v) -> bool:
    return bool(t.triangle_of(u, v)[1].min() >= 0)


def test_a_reference_point_maps_to_its_own_position():
    t = calibration.load()
    for u, v, x, y in t.points[::7]:
        assert t.trans2real2(u, v, calibration.MODE_FLOOR) == pytest.approx((x, y), abs=1e-6)


def test_the_crossings_found_in_the_image_are_where_the_pinhole_puts_them():
    """The floor table's pixels are measured (centroids of the line pixels); the camera model,
    which only named them, puts each crossing within a pixel of its measured place (the lines
    are painted a few mm off their nominal place, a few tenths of a pixel)."""
    data = json.loads(cc.table_path().read_text())
    w = World(config={"others": {}}, seed=cc.CALIBRATION_SEED)
    R, C = camera_axes(cc.ORIGIN[0], cc.ORIGIN[1], 0.0, w.config["camera"])
    checked = 0
    w.pose({"robot": (cc.ORIGIN[0], cc.ORIGIN[1], 0.0)}, dict(w.block_positions()))
    mask = searchbox.TargetMask(w.render_camera(0))
    for (gx, gy), guess in cc._crossings_in_view(w, R, C):
        found = cc._centroid(mask, guess)
        if found is not None:
            assert hypot(found[0] - guess[0], found[1] - guess[1]) < 1.0, (gx, gy, found, guess)
            checked += 1
    assert checked >= 4
    assert len(data["floor"]) >= 60


@pytest.mark.parametrize("t_s", [0.0, 1.75, 5.25])  # the hall's light at its mean, brightest and dimmest
def test_the_search_locates_a_block_on_the_floor_within_5_cm_out_to_1_5_m(t_s):
    """The chain of 7.2.1 on rendered frames: a white block 1.0, 1.25 and 1.5 m ahead, on and
    off the axis, located within the thesis's 5 cm."""
    w = World(config={"others": {}}, seed=11)
    away = {name: (200.0 + 250 * i, 4600.0, None) for i, name in enumerate(w.block_positions())}
    table = calibration.load()
    pose = (2000.0, -3000.0, 0.0)
    for ahead, left in ((1000.0, 0.0), (1250.0, 200.0), (1500.0, -250.0)):
        w.pose({"robot": pose}, {**away, "white_own_1": (pose[0] + ahead, pose[1] + left, None)})
        found = searchbox.SearchBox(w.render_camera(round(t_s * 1e9)), table)
        assert found is not None, (ahead, left)
        assert hypot(found[0] - ahead, found[1] - left) < 50.0, (ahead, left, found)


def test_no_block_is_found_on_an_empty_floor():
    w = World(config={"others": {}}, seed=11)
    away = {name: (200.0 + 250 * i, 4600.0, None) for i, name in enumerate(w.block_positions())}
    w.pose({"robot": (2000.0, -3000.0, 0.0)}, away)
    for t_s in (0.0, 1.75, 5.25):
        assert searchbox.SearchBox(w.render_camera(round(t_s * 1e9)), calibration.load()) is None

"""Field file, planning grid, drawing, camera projection, referee and video."""

from math import cos, radians, sin, tan

import cv2
import numpy as np
import pytest

from robocon.field.draw import draw_field, draw_trajectories, render_top_down
from robocon.field.errors import FieldError
from robocon.field.grid import build_grid, cell_center, cell_of
from robocon.field.layout import DEFAULT_FIELD, load_field
from robocon.field.referee import Referee
from robocon.field.video import TopDownVideo
from robocon.field.world import World
from robocon.units import MS, S


def test_grid_is_40_by_34_with_the_strip_blocked_and_the_passage_open():
    f = load_field()
    g = build_grid(f)
    assert g.shape == (40, 34)
    assert g[0].all() and g[-1].all() and g[:, 0].all() and g[:, -1].all()
    ix, iy = cell_of(f, 4000.0, 100.0)
    assert g[iy, ix] == 1  # the strip
    ix, iy = cell_of(f, 250.0, 10.0)
    assert g[iy, ix] == 0  # the narrow passage beside it
    ix, iy = cell_of(f, 2000.0, -2000.0)
    assert g[iy, ix] == 1  # a bridge pillar
    assert cell_center(f, 1, 1) == (125.0, -4625.0)


def test_drawing_shows_the_blocked_cells_of_the_grid(tmp_path):
    f = load_field()
    img = draw_field(tmp_path / "field.png", f, px_per_mm=0.1)
    assert (tmp_path / "field.png").stat().st_size > 10_000
    plain, _ = render_top_down(f, 0.1, margin_px=60, background=(255, 255, 255))
    g = build_grid(f)
    agree = blocked_tinted = 0
    for iy in range(1, f.cells_y + 1):
        for ix in range(1, f.cells_x + 1):
            x, y = cell_center(f, ix, iy)
            u, v = int((x - f.x_min) * 0.1) + 60, int((f.y_max - y) * 0.1) + 60
            tinted = int(np.abs(img[v, u].astype(int) - plain[v, u].astype(int)).sum()) > 40
            agree += tinted == bool(g[iy, ix])
            blocked_tinted += tinted and bool(g[iy, ix])
    assert blocked_tinted == int(g[1:-1, 1:-1].sum())  # every blocked cell is shown blocked
    assert agree >= 0.97 * f.cells_x * f.cells_y  # and free cells free (labels cover a few)


def test_trajectories_are_drawn(tmp_path):
    img = draw_trajectories(tmp_path / "t.png", {"robot": [(7500, -4400), (7500, -1000)], "robot (est)": [(7500, -4400), (7550, -1000)]})
    assert (img == (0, 0, 255)).all(axis=2).sum() > 100


def _bad(tmp_path, old, new):
    p = tmp_path / "f.toml"
    text = DEFAULT_FIELD.read_text()
    assert old in text
    p.write_text(text.replace(old, new, 1))
    return p


@pytest.mark.parametrize("old,new,key,problem", [
    ('radius = 200.0', 'radius = -5.0', "obstacles[1].radius", "must be > 0"),
    ('cells_x = 32', 'cells_x = 30', "grid.cells_x", "do not span"),
    ('on = "pillar_centre"', 'on = "pillar_nowhere"', "blocks[0].on", "names no obstacle"),
    ('center = [4000.0, 0.0]\nradius', 'center = [9000.0, 0.0]\nradius', "obstacles[1].center", "outside the playing area"),
    ('number = 9', 'number = 10', "places[8].number", "1..9"),
    ('kind = "strip"', 'kind = "river"', "obstacles[0].kind", "must be one of"),
    ('width = 30.0', 'width = "wide"', "lines.width", "expected a number"),
])
def test_bad_field_file_names_the_key_and_the_problem(tmp_path, old, new, key, problem):
    with pytest.raises(FieldError) as e:
        load_field(_bad(tmp_path, old, new))
    assert e.value.key == key and problem in str(e.value)


def test_camera_projects_grid_crossings_where_the_pinhole_model_puts_them():
    cam_cfg = {"noise_sigma": 0.0, "light_amp": 0.0, "flicker": 0.0, "colour_gain": [1.0, 1.0, 1.0]}
    # on the start mark exactly; the lines stay painted a few mm off, inside the 30 mm white
    place = {"start_sigma_mm": 0.0, "start_sigma_deg": 0.0}
    w = World(config={"start": (3750.0, -3500.0, 90.0), "others": {}, "camera": cam_cfg, "placement": place}, seed=0)
    img = w.render_camera(0)
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8
    # independent pinhole: camera 250 mm ahead, 450 mm up, tilted 30 deg down, hfov 50 deg
    fx = 160 / tan(radians(25))
    cx, cy, h, tilt = 3750.0, -3500.0 + 250.0, 450.0, radians(30)
    for X, Y in ((3750.0, -2750.0), (3750.0, -2250.0), (4250.0, -2250.0), (3250.0, -2250.0)):
        fwd, right = Y - cy, X - cx  # heading +y: forward is +y, right is +x
        zc = fwd * cos(tilt) + h * sin(tilt)
        yc = -fwd * sin(tilt) + h * cos(tilt)
        u, v = fx * right / zc + 160, fx * yc / zc + 120
        assert 0 <= u < 320 and 0 <= v < 240
        assert np.allclose(w.camera.project([(X, Y, 0.0)], *_axes(w))[0], (u, v), atol=1e-6)
        px = img[int(round(v)), int(round(u))]
        assert px.min() > 200, (X, Y, u, v, px)  # a white line crossing
    assert np.isnan(w.camera.project([(3750.0, -4000.0, 0.0)], *_axes(w))).all()  # behind the camera: no pixel
    assert img[200, 40].max() < 160  # floor between lines is not white


def test_camera_paints_what_reaches_behind_it_or_out_of_frame_and_nothing_out_of_view():
    cam_cfg = {"noise_sigma": 0.0, "light_amp": 0.0, "flicker": 0.0, "colour_gain": [1.0, 1.0, 1.0],
               "exposure_target": 0.0}  # the painted colours themselves

    def frame(start, others):
        w = World(config={"start": start, "others": others, "camera": cam_cfg}, seed=0)
        return w.render_camera(0)

    # 70 mm from the east pillar (600 mm tall, camera at 450 mm): its near faces
    # cross the near plane and, clipped there, fill the whole frame in side colour
    pillar = frame((5750.0, -520.0, 90.0), {})
    assert (pillar.reshape(-1, 3) == (24, 88, 160)).all()  # 0.8 * BGR (30, 110, 200)
    rival = {"size": [700.0, 700.0], "colour": [40, 40, 200], "script": []}
    at = (3750.0, -3500.0, 90.0)
    empty = frame(at, {})
    # a rival ahead with its centre outside the left edge of the frame still shows there
    edge = frame(at, {"rival_auto": dict(rival, start=[2700.0, -2000.0, 0.0])})
    assert (edge[:, :5] != empty[:, :5]).any() and np.array_equal(edge[:, 200:], empty[:, 200:])
    # one behind the camera and one far off to the side change no pixel
    assert np.array_equal(frame(at, {"rival_auto": dict(rival, start=[3750.0, -4300.0, 0.0])}), empty)
    assert np.array_equal(frame(at, {"rival_auto": dict(rival, start=[1000.0, -3000.0, 0.0])}), empty)


def test_auto_exposure_brings_the_mean_to_mid_grey_and_off_leaves_the_paint():
    """With no lighting swing, flicker, noise or cast, a frame's mean luminance (Rec. 601)
    is the target wherever the robot looks (whites clipped at 255 can only bring it under).
    A white block's front face is painted 0.8 x 250 = 200: with the target 0 it reads 200,
    with 128 it reads 200 x 128 / (the unexposed frame's mean), the auto exposure's gain."""
    flat = {"noise_sigma": 0.0, "light_amp": 0.0, "flicker": 0.0, "colour_gain": [1.0, 1.0, 1.0]}
    for target in (128.0, 100.0):
        for start in ((2250.0, -3250.0, 0.0), (7500.0, -4400.0, 90.0), (4000.0, -900.0, 180.0)):
            w = World(config={"start": start, "others": {}, "camera": {**flat, "exposure_target": target}}, seed=0)
            b, g, r, _ = cv2.mean(w.render_camera(0))
            assert target - 5.0 <= 0.114 * b + 0.587 * g + 0.299 * r <= target + 0.5
    faces = {}
    for target in (0.0, 128.0):
        w = World(config={"start": (2250.0, -3250.0, 0.0), "others": {}, "camera": {**flat, "exposure_target": target},
                          "placement": {"start_sigma_mm": 0.0, "start_sigma_deg": 0.0}}, seed=0)
        w.pose({"robot": (2250.0, -3250.0, 0.0)}, {"white_own_1": (3250.0, -3250.0, None)})
        img = w.render_camera(0)
        u, v = (int(round(c)) for c in w.camera.project([(3175.0, -3250.0, 40.0)], *_axes(w))[0])  # the front face
        faces[target] = (img, int(img[v, u].min()))
    unexposed, face = faces[0.0]
    assert face == 200
    b, g, r, _ = cv2.mean(unexposed)
    assert faces[128.0][1] == min(255, round(200 * 128.0 / (0.114 * b + 0.587 * g + 0.299 * r)))


def test_a_mistyped_camera_key_fails_when_the_world_is_built():
    # the camera is built on its first frame; its configuration is checked at once
    with pytest.raises(KeyError, match="camera.hfov"):
        World(config={"others": {}, "camera": {"hfov": 60.0}}, seed=0)


def test_a_world_posed_at_another_worlds_state_shows_that_state():
    a = World(seed=0)
    a.set_motor_command("left", 0, 1200.0)
    a.set_motor_command("right", 0, 600.0)  # turning: the heading changes, the centre of gravity is off the pose
    a.step_to(1500 * MS)
    b = World(seed=0)  # as sim/outputs.py renders a logged state: posed, never stepped
    b.pose(a.poses(), a.block_positions())
    assert abs(a.true_pose()[2] - 90.0) > 5.0
    for name, p in a.poses().items():
        assert np.allclose(b.poses()[name], p, rtol=0.0, atol=1e-6), name
    assert np.array_equal(b.render_camera(a.time_ns), a.render_camera(a.time_ns))


def _axes(w):
    from robocon.field.camera import camera_axes

    b = w.robot.body
    return camera_axes(b.position.x, b.position.y, b.angle, w.camera.p)


def test_referee_scores_the_butter_and_ends_the_match():
    w = World(config={"start": (4000.0, -900.0, 90.0), "others": {}}, seed=0)
    ref = Referee(w.field, {"start_s": 0.0, "duration_s": 1.0})
    w.set_gripper(10 * MS, True)  # gripper point 600 mm ahead: (4000, -300); butter at (4000, 0) is 300 away
    w.step_to(20 * MS)
    ref.update(w.time_ns, w)
    assert ref.score() == {"own": 0, "rival": 0}  # out of reach
    w.robot.body.position = (4000.0, -650.0)
    w.set_gripper(30 * MS, True)
    w.step_to(40 * MS)
    w.set_gripper(50 * MS, False)
    w.step_to(2 * S)
    ref.update(w.time_ns, w)
    ev = ref.events()
    assert [e["event"] for e in ev] == ["match_start", "take", "place", "match_end"]
    assert ev[1]["block"] == "butter" and ev[1]["points"] == 12
    assert ref.score() == {"own": 12, "rival": 0} and ref.over


def test_video_is_readable(tmp_path):
    w = World(seed=0)
    path = tmp_path / "m.avi"
    with TopDownVideo(path, w.field, fps=10) as v:
        for k in range(5):
            w.step_to(k * 100 * MS)
            v.write(w.poses(), w.render_camera(w.time_ns), w.time_ns)
    cap = cv2.VideoCapture(str(path))
    n = 0
    while cap.read()[0]:
        n += 1
    assert n == 5

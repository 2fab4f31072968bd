"""The webcam's frames in a match (field/world.py): a scene at world.camera.fps, drawn only
where a program takes it, and the same pixels as the world's own camera."""

import threading

import numpy as np
import pytest

from robocon.field.world import World
from robocon.units import MS, S


def _frames(world: World, t_ns: int) -> list:
    world.step_to(t_ns)
    return [s for s in world.take_samples() if s[2] == "camera"]


def test_thirty_frames_a_second_to_the_laptop_at_their_physics_steps():
    world = World({}, seed=0)
    frames = _frames(world, 1 * S)
    assert [s[1] for s in frames] == ["vision"] * 30
    # the k-th frame at the first 1 ms step at or after k / 30 s
    assert [s[0] for s in frames] == [-(-round(k * S / 30) // MS) * MS for k in range(1, 31)]


def test_no_frames_with_fps_zero():
    assert _frames(World({"camera": {"fps": 0.0}}, seed=0), 1 * S) == []


def test_a_scene_drawn_elsewhere_is_the_frame_the_world_would_draw():
    world = World({}, seed=3)
    world.set_motor_command("left", 0, 400.0)
    world.set_motor_command("right", 0, 600.0)
    t, _board, _port, scene = _frames(world, 2 * S)[-1]
    other = World({}, seed=3)  # as the laptop's host builds it: never stepped
    assert np.array_equal(other.render_scene(t, scene), world.render_camera(t))
    assert not np.array_equal(other.render_scene(t, scene), other.render_scene(t + 33 * MS, scene))  # noise, flicker


def test_a_block_in_the_jaw_or_in_the_hopper_is_drawn_where_the_world_has_it():
    """A stowed block rides in the hopper at the robot's centre, out of the camera's view; the scene
    must say so (a scene that lost it drew the block in the jaw, right before the camera, where the
    laptop took it for an obstacle and a block)."""
    world = World({"others": {}}, seed=1)
    world.pose({"robot": (6100.0, -3500.0, 180.0)}, {})
    t = 1 * S
    for stowed in (False, True):
        world.blocks["white_own_2"][:] = [6100.0, -3500.0, "robot"]
        (world._hopper.add if stowed else world._hopper.discard)("white_own_2")
        other = World({"others": {}}, seed=1)
        assert np.array_equal(other.render_scene(t, world.scene()), world.render_camera(t))
    jaw, hopper = [], []
    for stowed, out in ((False, jaw), (True, hopper)):
        (world._hopper.add if stowed else world._hopper.discard)("white_own_2")
        out.append(world.render_camera(t))
    assert not np.array_equal(jaw[0], hopper[0])  # the jaw's block is in view, the hopper's is not


def test_the_laptops_camera_built_ahead_on_a_thread_draws_the_frames_built_at_the_first_one():
    # sim/host.py CameraModel: prepare() builds the World and its camera while the board runs;
    # the frames must be those of the build at the first frame, and a build that fails must fail
    # that frame, as the unprepared build does
    from robocon.sim.host import CameraModel

    world = World({}, seed=5)
    world.set_motor_command("left", 0, 500.0)
    world.step_to(1 * S)
    scene = world.scene()
    ahead, at_frame = CameraModel({}, 5), CameraModel({}, 5)
    ahead.prepare()
    for t in (1 * S, 1 * S + 33 * MS):
        assert np.array_equal(ahead(t, scene), at_frame(t, scene))
    broken = CameraModel({"camera": {"hfov": 60.0}}, 5)
    broken.prepare()
    with pytest.raises(KeyError, match="camera.hfov"):
        broken(1 * S, scene)
    # a webcam that takes no frames (the campaigns' trials) builds nothing: no thread, no World
    def builds():
        return {t for t in threading.enumerate() if t.name == "camera-build"}  # another test's may still run

    before = builds()
    CameraModel({"camera": {"fps": 0.0}}, 5).prepare()
    assert builds() <= before
    CameraModel({}, 5).prepare()  # and the check sees a build that starts
    assert builds() - before

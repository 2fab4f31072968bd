"""The webcam's frames in a match (field/world.py): a scene at world.camera.fps, drawn only
where a program takes it, and the same pixels as the world's own camera."""

import numpy as np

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

"""field/chipmunk.py reaches under pymunk's public API: check it still agrees with it.

The world's hot path reads and writes bodies through pymunk's cffi binding; a
pymunk release that renames its internals must fail here, not drift silently.
"""

import pymunk

from robocon.field import chipmunk


def _space_with_box():
    space = pymunk.Space()
    body = pymunk.Body(2.0, pymunk.moment_for_box(2.0, (100, 50)))
    body.position = (120.5, -40.25)
    body.angle = 0.3
    body.velocity = (10.0, -3.0)
    body.angular_velocity = 0.7
    space.add(body, pymunk.Poly.create_box(body, (100, 50)))
    space.step(0.0)  # pymunk's own mass check, as the world does once
    return space, body


def test_reads_equal_pymunk_properties():
    _, body = _space_with_box()
    h = chipmunk.handle(body)
    p, v = chipmunk.position(h), chipmunk.velocity(h)
    assert (p.x, p.y) == tuple(body.position) and (v.x, v.y) == tuple(body.velocity)
    assert chipmunk.angle(h) == body.angle and chipmunk.angular_velocity(h) == body.angular_velocity
    assert bool(chipmunk.is_sleeping(h)) == body.is_sleeping


def test_force_and_step_equal_pymunk_force_and_step():
    a_space, a = _space_with_box()
    b_space, b = _space_with_box()
    for _ in range(50):
        a.force, a.torque = (30.0, 12.0), 5.0
        a_space.step(0.001)
        chipmunk.set_force(chipmunk.handle(b), (30.0, 12.0))
        chipmunk.set_torque(chipmunk.handle(b), 5.0)
        chipmunk.step(chipmunk.space_handle(b_space), 0.001)
    assert tuple(a.position) == tuple(b.position) and a.angle == b.angle
    assert tuple(a.velocity) == tuple(b.velocity)

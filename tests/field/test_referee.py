"""The referee as the match runs it: streamed timeline, its own clock, each block scored once."""

from math import pi

from robocon.field.referee import Referee
from robocon.field.world import World
from robocon.units import MS, S


def _run(world, ref, t_end_ns, every_ns=100 * MS):
    """Step the world and judge every ``every_ns``, as the match does; returns the events as they came."""
    came = []
    t = 0
    while t < t_end_ns:
        t += every_ns
        world.step_to(t)
        came.extend(ref.update(t, world))
    return came


def test_timeline_streams_and_the_clock_ends_the_scoring():
    # the scripts begin at the start signal (0.5 s); the contest ends a second later
    others = {
        "rival_auto": {"side": "rival", "start": [1500.0, 3050.0, 90.0],
                       "script": [{"op": "wait", "s": 0.2}, {"op": "take", "block": "white_rival_1"},
                                  {"op": "wait", "s": 1e9}]},
        "manual": {"side": "own", "start": [5500.0, 3050.0, 90.0],  # too late: 2.0 s, after the referee's clock
                   "script": [{"op": "wait", "s": 1.5}, {"op": "take", "block": "white_rival_2"},
                              {"op": "wait", "s": 1e9}]},
    }
    world = World({"others": others, "referee": {"start_s": 0.5, "duration_s": 1.0}}, seed=0)
    ref = Referee(world.field, world.config["referee"])
    came = _run(world, ref, 2500 * MS)
    assert came == ref.events()  # update() hands each event over once, in time order
    assert [(e["event"], e.get("robot")) for e in came] == [("match_start", None), ("take", "rival_auto"),
                                                             ("match_end", None)]
    assert came[0]["t_ns"] == 500 * MS
    assert came[1]["side"] == "rival" and came[1]["points"] == 4 and 0.7 * S <= came[1]["t_ns"] < 0.71 * S
    assert came[2]["t_ns"] == 1500 * MS and came[2]["score"] == {"own": 0, "rival": 4}
    assert [e["robot"] for e in world.block_log] == ["rival_auto", "manual"]  # the world saw both takes
    assert ref.score() == {"own": 0, "rival": 4} and ref.over


def test_a_block_scores_once_and_a_basket_adds_place_points():
    world = World({"start": (4000.0, -650.0, 90.0), "others": {}}, seed=0)
    ref = Referee(world.field, {"start_s": 0.0, "place_points": 3})
    world.set_gripper(10 * MS, True)  # gripper point (4000, -50): the butter is 50 mm away
    world.step_to(20 * MS)
    world.set_gripper(30 * MS, False)  # put down where it is: no basket
    world.step_to(40 * MS)
    world.set_gripper(50 * MS, True)  # taken again: no second 12 points
    world.step_to(60 * MS)
    world.robot.body.position = (3000.0, -3850.0)  # carried there, facing the end fence:
    world.robot.body.angle = -pi / 2  # gripper point (3000, -4450) is in the own basket zone
    world.set_gripper(70 * MS, False)
    world.step_to(80 * MS)
    events = ref.update(80 * MS, world)
    assert [(e["event"], e.get("points")) for e in events] == [("match_start", None), ("take", 12), ("place", 0),
                                                                ("take", 0), ("place", 3)]
    assert events[-1]["zone"] == "basket_own_in_own_half"
    assert ref.score() == {"own": 15, "rival": 0} and not ref.over


def test_nothing_scores_before_the_start_and_the_operator_presses_start_then():
    """Power-on is time 0; the set-up time runs to the start signal, when the operator holds
    our start button for press_s (the main board's P0.15, wiring.toml)."""
    world = World({"start": (4000.0, -650.0, 90.0), "others": {},
                   "referee": {"start_s": 0.1, "press_s": 0.05}}, seed=0)
    ref = Referee(world.field, world.config["referee"])
    world.set_gripper(10 * MS, True)  # the butter is 50 mm from the gripper point: taken in the set-up time
    came = _run(world, ref, 300 * MS, every_ns=10 * MS)
    assert [(e["event"], e.get("points")) for e in came] == [("match_start", None)]
    assert came[0]["t_ns"] == 100 * MS and ref.score() == {"own": 0, "rival": 0}
    assert [e["event"] for e in world.block_log] == ["take"]  # the world saw it; the referee did not count it
    start = [(t, v) for t, board, port, v in world.take_samples() if port == "start"]
    assert start == [(0, (1,)), (100 * MS, (0,)), (150 * MS, (1,))]  # active low: pressed pulls it to 0


def test_end_after_takes_counts_the_blocks_our_robot_takes():
    """world.referee.end_after_takes: decided when the referee judges our robot's take of its Nth
    block, a rival's take and a block taken again not counted; 0 (the default) never decides."""
    from types import SimpleNamespace

    field = World({}, seed=0).field
    blocks = [b.name for b in field.blocks]
    log = []
    stand_in = SimpleNamespace(block_log=log, retries=[], others={"rival_auto": SimpleNamespace(side="rival")})
    ref = Referee(field, {"start_s": 0.0, "end_after_takes": 2})
    never = Referee(field, {"start_s": 0.0})
    takes = [(100, "robot", blocks[0]), (150, "robot", blocks[0]), (200, "rival_auto", blocks[1]),
             (300, "robot", blocks[2])]
    for t_ms, robot, block in takes:
        log.append({"t_ns": t_ms * MS, "event": "take", "robot": robot, "block": block})
        ref.update(t_ms * MS + 10 * MS, stand_in)
        never.update(t_ms * MS + 10 * MS, stand_in)
        assert ref.decided_ns == (310 * MS if t_ms == 300 else None)
    assert never.decided_ns is None

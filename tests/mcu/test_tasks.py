"""The task layer (2.3.3, Appendix D): the six stages in order, ErrorProcess branch by branch,
the modes. The board is a stand-in: the real route runner and planner, an FLS whose pose the
test sets, and the runner's state set by the test as the motion would end (done, stalled, no
path, work failed). Expected points are worked by hand from the field file's blocks."""

import pytest

from robocon.field.layout import load_field
from robocon.mcu_main.planner import OPTIONS as PLAN_OPTIONS
from robocon.mcu_main.planner import AutoRoute
from robocon.mcu_main.route import RouteRunner
from robocon.mcu_main.tasks import (ACHIEVE_FAIL, AI_MODE, FIX_MODE, MOVE_FAIL, WORK_FAIL, TaskScheduler)
from robocon.sim.rom import grid_map

FIELD = load_field()
BLOCKS = {b.name: {"xy": list(b.center), "on": "floor" if b.on == "floor" else "pillar", "size": b.size}
          for b in FIELD.blocks}
STRATEGY = [{"block": "white_own_2", "approach_deg": 180.0, "priority": 2},
            {"block": "butter", "approach_deg": 90.0, "priority": 4},
            {"block": "white_own_1", "approach_deg": 180.0, "priority": 2},
            {"block": "white_rival_2", "approach_deg": 0.0, "priority": 1}]


class Fls:
    def __init__(self, pose):
        self.p = pose

    def pose(self):
        return self.p


class Board:
    def __init__(self, pose=(7500.0, -4400.0, 90.0), strategy=STRATEGY):
        self.fls = Fls(pose)
        self.motion = RouteRunner([], options={**RouteRunner([]).o, "start_delay_s": 0.0})
        self.planner = AutoRoute(grid_map(FIELD, PLAN_OPTIONS.defaults["plan_clearance_mm"]))
        self.front_mm = 350.0
        self.half_width_mm = 300.0
        self.t = 0.0
        self.started_work = []  # StartWork's actions: the mechanism readied on the way
        rom = {"tasks": strategy, "blocks": BLOCKS, "mechanism": {"jaw_reach_mm": 600.0},
               "grid_map": grid_map(FIELD, 500.0)}
        self.sched = TaskScheduler(rom, {}, self)

    def now_s(self):
        return self.t

    def ContactClosed(self):
        return False

    def StartWork(self, action):
        self.started_work.append(action)

    def period(self, ending=None):
        """One control period: the motion ends as ``ending`` says first (None: still running)."""
        if ending is not None:
            self.motion.state = ending
        self.t += 0.02
        self.sched.TaskProcess()

    def loaded(self):
        return [{k: v for k, v in d.items() if k in ("kind", "action", "to", "distance_mm", "speed_mm_s",
                                                      "heading_deg", "back_mm")} for d in self.motion.rom]

    def detour_at(self, pose):
        """The route's detour as the runner expands it with the robot at ``pose`` (after the Backward)."""
        d = next(d for d in self.motion.rom if d["kind"] == "detour")
        self.motion.pose = pose
        return [{k: v for k, v in x.items() if k in ("kind", "to", "heading_deg")} for x in self.motion.Detour(d)]


def test_a_task_runs_its_six_stages_then_the_next_in_forced_order():
    """white_own_2 at (5500, -3500), gripped facing 180: the jaw 600 ahead puts the grip pose at
    (6100, -3500) and EndPoint 500 further east, (6600, -3500). The mechanism is readied on the
    way (its ACTION sent, the robot driving on)."""
    b = Board()
    s = b.sched
    b.period()  # stages 1 and 2 at once, stage 3 loads the path
    assert s.pTask.EndPoint == (6600.0, -3500.0) and s.pTask.GripPoint == (6100.0, -3500.0)
    assert b.started_work == ["ready floor"]
    assert b.loaded() == [{"kind": "goto", "to": [6600.0, -3500.0]}]
    b.period()  # still running: nothing new
    assert b.loaded() == [{"kind": "goto", "to": [6600.0, -3500.0]}]
    b.period("done")
    assert b.loaded() == [{"kind": "p2p", "to": [6100.0, -3500.0]}, {"kind": "turn", "heading_deg": 180.0}]
    b.period("done")  # stage 5 (no reach status) passes at once, stage 6 loads
    assert b.loaded() == [{"kind": "work", "action": "grip"}, {"kind": "work", "action": "stow"}]
    b.period("done")
    assert s.pTask.block == "butter" and s.mode == FIX_MODE and s.i == 3  # the next, in order, on its way
    assert b.started_work == ["ready floor", "ready pillar"]
    assert [e for _t, _n, e in s.log] == ["start", "done", "start"]


def test_a_first_stall_backs_off_marks_the_map_and_plans_again():
    b = Board(pose=(6800.0, -3500.0, 180.0))
    s = b.sched
    b.period()
    b.period("stalled")  # on the way to EndPoint: MOVE_FAIL
    t = s.pTask
    assert t.cError == MOVE_FAIL and t.MoveRetryTimes == 0 and s.i == 3 and s.recovering
    assert b.loaded() == [{"kind": "back", "distance_mm": 1000.0, "speed_mm_s": 500.0}, {"kind": "detour"},
                          {"kind": "goto", "to": [6600.0, -3500.0], "back_mm": 500.0}]
    assert b.detour_at((7000.0, -3500.0, 180.0)) == []  # the target in our half: none
    # the obstacle: a 450 mm robot against the front, its centre 350 + 450 = 800 ahead at (6000, -3500);
    # marked, every cell whose centre is within 450 + 300 = 750 of it, by hand from the cells' centres
    marks = set(b.planner.marks)
    for h in range(1, 33):
        for v in range(1, 39):
            cx, cy = b.planner.Centre((h, v))
            assert ((h, v) in marks) == (((cx - 6000.0) ** 2 + (cy + 3500.0) ** 2) ** 0.5 < 750.0)
    assert b.sched.pTask.StopPoint == (6000.0, -3500.0)


def test_a_second_stall_gives_the_task_up_for_the_best_next_one_in_scheduled_mode():
    """Scheduled mode (2.3.3): among the tasks left the highest priority, the butter (4)."""
    b = Board(pose=(6800.0, -3500.0, 180.0))
    s = b.sched
    b.period()
    b.period("stalled")
    b.period("stalled")  # the recovery stalled too: MoveRetryTimes is spent
    assert s.mode == AI_MODE and s.pTask.block == "butter" and s.i == 3
    assert b.loaded()[0] == {"kind": "back", "distance_mm": 1000.0, "speed_mm_s": 500.0}
    assert b.loaded()[-1] == {"kind": "goto", "to": [4000.0, -1100.0], "back_mm": 500.0}
    assert "white_own_2" not in [t.name for t in s.tasks]


def test_across_the_halves_from_the_common_zone_the_detour_comes_first():
    """Stalled at (3000, -1000) heading north, its target in the rival half: backed off 1 m to
    (3000, -1800), still in the common zone (|y| < 2000) and out of the passage (x > 1250), the
    detour decided there: a turn to -90, to (3000, -3250) at 800 mm/s, a turn to 90, then the plan."""
    b = Board(pose=(3000.0, -1000.0, 90.0), strategy=[{"block": "white_rival_2", "approach_deg": 0.0}])
    s = b.sched
    b.period()
    b.period("stalled")
    assert b.loaded() == [{"kind": "back", "distance_mm": 1000.0, "speed_mm_s": 500.0}, {"kind": "detour"},
                          {"kind": "goto", "to": [4400.0, 3500.0], "back_mm": 500.0}]
    assert b.detour_at((3000.0, -1800.0, 90.0)) == [{"kind": "turn", "heading_deg": -90.0},
                                                     {"kind": "p2p", "to": [3000.0, -3250.0]},
                                                     {"kind": "turn", "heading_deg": 90.0}]
    assert s.pTask.EndPoint == (4400.0, 3500.0)


@pytest.mark.parametrize("pose", [(625.0, -1000.0, 90.0), (3000.0, -2100.0, 90.0)])
def test_no_detour_in_the_passage_or_out_of_the_common_zone(pose):
    """Where the Backward left the robot: in the passage (x < 1250), or out of the common zone."""
    b = Board(pose=(3000.0, -1000.0, 90.0), strategy=[{"block": "white_rival_2", "approach_deg": 0.0}])
    b.period()
    b.period("stalled")
    assert b.detour_at(pose) == []


def test_a_work_failure_redoes_do_work_once_then_moves_on():
    b = Board(pose=(6600.0, -3500.0, 180.0))
    s = b.sched
    for ending in (None, "done", "done"):  # to stage 6
        b.period(ending)
    assert b.loaded()[0] == {"kind": "work", "action": "grip"}
    b.period("work failed")
    assert s.pTask.cError == WORK_FAIL and s.pTask.WorkRetryTimes == 0 and s.i == 6
    assert b.loaded()[0] == {"kind": "work", "action": "grip"}  # DoWork again
    b.period("work failed")
    assert s.pTask.block == "butter" and s.mode == AI_MODE


def test_a_failed_re_plan_goes_to_the_next_task_and_with_none_left_to_the_rival_zone():
    """"Unavailable:": the re-plan failed and no task is left: the rival's start zone, planned
    (no second 1 m back-off); and when even that has no path, "while (1);": the robot stands,
    planning nothing more."""
    b = Board(pose=(6800.0, -3500.0, 180.0), strategy=[{"block": "white_own_2", "approach_deg": 180.0}])
    s = b.sched
    b.period()
    b.period("stalled")  # recovery loaded: back, detour, goto
    b.period("no path")  # its goto found no path: no task left
    assert s.pTask.name == "rival zone"
    # the detour first, decided at once where the robot is (here not needed), then the plan
    assert b.loaded() == [{"kind": "goto", "to": [7500.0, 4250.0], "back_mm": 500.0}]
    b.period("no path")  # the zone cannot be planned either
    assert s.halted and b.motion.state == "no path"
    n = len(s.log)
    for _ in range(50):
        b.period()
    assert len(s.log) == n and s.log[-1][2] == "no path: halted"


def test_the_rival_zone_s_task_ends_there():
    b = Board(pose=(6800.0, -3500.0, 180.0), strategy=[{"block": "white_own_2", "approach_deg": 180.0}])
    s = b.sched
    b.period()
    b.period("stalled")
    b.period("no path")
    b.period("done")  # there: stages 4-6 have nothing to do
    assert s.pTask is None


def test_achieve_fail_when_no_path_is_planned_then_recovers():
    b = Board(pose=(6800.0, -3500.0, 180.0))
    s = b.sched
    b.period()
    b.period("no path")  # stage 3's own plan failed (not a recovery): ACHIEVE_FAIL, ErrorProcess
    assert s.pTask.cError == ACHIEVE_FAIL and s.recovering and s.i == 3

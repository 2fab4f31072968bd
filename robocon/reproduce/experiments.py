"""The experiments ``robocon reproduce`` runs: one declarative entry each, in ``EXPERIMENTS``.

An experiment is a scenario (start pose, route in ROM, settings: robocon/scenarios/NAME.toml)
run for a virtual duration, in groups of runs: each group is the same scenario with a few
settings of its own (``--set``-style overrides: the speed of a row, the update on or off, the
motor link and the send order), and each of its runs has its own seed. A measure
(``metrics.py``) turns one run's world log into numbers; a tabulation (``report.py``) turns the
groups' numbers and the thesis's row (``thesis.toml``, the only copy of the thesis's numbers)
into the JSON rows, thesis and ours side by side.

Adding an experiment: its numbers in thesis.toml, its scenario in robocon/scenarios/, and an
entry below naming them, its groups (``groups_by`` builds one group per thesis row) and which
measure and tabulation it uses.

The firmware's settings are named here and nowhere else in this package (``SETTING_*``):
a name the settings table does not have fails the whole reproduction before any run starts,
in one line (runner.plan).

Every run stands still first: the measured window begins where the experiment's ``settle``
says from the run's settings: when the route begins for a driving experiment, when the match
clock does for the drift; the run lasts that plus the experiment's ``duration_s``.
"""

import functools
import tomllib
from dataclasses import dataclass, field
from importlib import resources

# the firmware's build options the experiments vary (main board: mcu_main/)
SETTING_LOCALISATION = "main.localisation"  # triangle | single | single_vote | none (4.3.4, 4.3.5)
SETTING_FLS_PERIOD = "main.fls_period_frames"  # 1 (5 ms) | 2 (the thesis's 10 ms, 4.3.1)
SETTING_MOTOR_LINK = "main.motor_link"  # serial (20 ms period) | pwm (5 ms), 5.3
SETTING_SEND_ORDER = "main.send_order"  # alternating | fixed: the boxes' send order, 5.3
SETTING_ROUTE_SPEED = "main.route_speed_mm_s"  # every line's and arc's v_max for the run (0: the route's own)
SETTING_START = "world.referee.start_s"  # the referee's start signal (field/referee.py)
SETTING_ZEROING = "gyro.zero_cal_s"  # the gyro board's zeroing from power-on (mcu_gyro/)
SETTING_START_DELAY = "main.start_delay_s"  # the route's wait after the start (mcu_main/route.py)
SETTING_PLAN_SPEED = "main.plan_speed_mm_s"  # a planned path's top speed (mcu_main/planner.py)


def clock_start_s(values: dict) -> float:
    """When the match clock starts for the robot (s): the referee's start signal, or the end of
    the gyro board's zeroing if that is later (the main board waits for both). The drift is
    measured from here. A wiring without those boards has none of their settings: 0."""
    return max(float(values.get(SETTING_START, 0.0)), float(values.get(SETTING_ZEROING, 0.0)))


def route_start_s(values: dict) -> float:
    """When the route begins (s): the match clock's start and the route's start delay
    (mcu_main/firmware.py). A driving experiment's window begins here."""
    return clock_start_s(values) + float(values.get(SETTING_START_DELAY, 0.0))

THESIS_FILE = "thesis.toml"
#: trials that stand for a moment, not a match's set-up: the gyro board zeroes for 0.3 s, the start at
#: 0.4 s (short scenario runs, not whole matches: over a 10 s trial 0.3 s of averaging leaves the heading
#: within hundredths of a degree, docs/FIELD.md "Gyro noise"); the webcam off: nothing in a trial reads
#: the laptop; and a trial ends once the referee has seen a block taken, its outcome decided (a
#: trial without a take runs its whole duration)
SETTING_CAMERA_FPS = "world.camera.fps"
SETTING_END_AFTER_TAKES = "world.referee.end_after_takes"
TRIAL = {SETTING_ZEROING: 0.3, SETTING_START: 0.4, SETTING_CAMERA_FPS: 0.0, SETTING_END_AFTER_TAKES: 1}


@functools.cache
def thesis() -> dict:
    """The thesis's tables as transcribed (thesis.toml), by experiment name."""
    return tomllib.loads((resources.files("robocon.reproduce") / THESIS_FILE).read_text(encoding="utf-8"))


@dataclass(frozen=True)
class Group:
    key: str  # its folder under runs/
    labels: dict  # what the JSON rows say of it (speed_mps, motor_link, order)
    settings: dict  # the run's --set overrides
    thesis: dict | None = None  # the thesis's row for it, when there is one row a group
    scenario: str | None = None  # its own scenario (none: the experiment's)


@dataclass(frozen=True)
class Experiment:
    name: str
    about: str
    scenario: str  # a package scenario's name
    duration_s: float  # the measured window's virtual length
    runs: int  # default --runs: the thesis's count where it gives one
    groups: tuple
    measure: str  # metrics.MEASURES key: what a run's world log gives
    tabulate: str  # report.TABLES key: how the groups become the JSON rows
    settings: dict = field(default_factory=dict)  # every group's settings
    chart: tuple = ()  # (label, thesis key, robocon key, robocon sd key or None) per bar pair
    settle: object = route_start_s  # the run's settings -> the standing time before the window (s)


def _speed_groups(name: str, settings: dict) -> tuple:
    """One group per thesis row of a speed table: the row's speed as the route speed."""
    out = []
    for row in thesis()[name]["rows"]:
        mps = row["speed_mps"]
        out.append(Group(f"{mps:.1f}mps", {"speed_mps": mps},
                         {**settings, SETTING_ROUTE_SPEED: round(mps * 1000.0)}, row))
    return tuple(out)


def _build() -> dict:
    speed_chart = (("X", "x_mm", "x_mm", "x_sd_mm"), ("Y", "y_mm", "y_mm", "y_sd_mm"))
    thesis_fls = {SETTING_FLS_PERIOD: 2}  # the thesis's robot: a 10 ms coordinate update (4.3.1)
    table_51 = thesis()["table-5.1"]
    experiments = [
        Experiment(
            "table-4.2", "single-basis update: the estimate at each white line crossed (4.3.4)",
            scenario="table-4.2", duration_s=12.0, runs=thesis()["table-4.2"]["runs"],
            groups=(Group("single", {"localisation": "single"}, {SETTING_LOCALISATION: "single"}),),
            settings=thesis_fls,
            measure="crossings", tabulate="crossings",
            chart=(("cross-track", "cross_track_mean_mm", "cross_track_mean_mm", "cross_track_sd_mm"),)),
        Experiment(
            "table-4.4", "triangle update: X/Y error after a minute at 0.5 .. 3 m/s (4.3.5)",
            scenario="table-4.4", duration_s=60.0, runs=5,
            groups=_speed_groups("table-4.4", {SETTING_LOCALISATION: "triangle", **thesis_fls}),
            measure="end_error", tabulate="per_group", chart=speed_chart),
        Experiment(
            "table-4.5", "no update: X/Y error after a minute at 0.5 .. 3 m/s (4.3.5)",
            scenario="table-4.4", duration_s=60.0, runs=5,
            groups=_speed_groups("table-4.5", {SETTING_LOCALISATION: "none", **thesis_fls}),
            measure="end_error", tabulate="per_group", chart=speed_chart),
        Experiment(
            "table-5.1", "path tracking at 2 m/s: the estimate's distance from the planned arcs and lines (5.4)",
            scenario="table-5.1", duration_s=30.0, runs=table_51["runs"],
            groups=tuple(Group(f"{link}-{order}", {"motor_link": link, "order": order},
                               {SETTING_MOTOR_LINK: link, SETTING_SEND_ORDER: order})
                         for link in ("serial", "pwm") for order in ("alternating", "fixed")),
            settings={SETTING_LOCALISATION: "triangle", SETTING_ROUTE_SPEED: round(table_51["speed_mps"] * 1000.0)},
            measure="path_distance", tabulate="by_part",
            chart=(("mean", "mean_mm", "mean_mm", "mean_sd_mm"), ("max", "max_mm", "max_mm", None))),
        Experiment(
            "table-5.2", "pick-up trials: a block taken at the end of a path run at speed (5.4)",
            scenario="table-5.2-yellow", duration_s=8.5, runs=thesis()["table-5.2"]["runs"],
            groups=tuple(Group(row["case"], {"case": row["case"], "speed_mps": row["speed_mps"]},
                               {SETTING_PLAN_SPEED: round(row["speed_mps"] * 1000.0)}, row,
                               scenario=f"table-5.2-{row['case']}")
                         for row in thesis()["table-5.2"]["rows"]),
            settings=TRIAL, measure="pickup", tabulate="rates", settle=clock_start_s,
            chart=(("rate", "rate", "rate", None),)),
        Experiment(
            "table-6.1", "an obstacle on the way, then the target reached at 1.5 m/s (6.4.2)",
            scenario="table-6.1-white", duration_s=40.0, runs=thesis()["table-6.1"]["runs"],
            groups=tuple(Group(row["case"], {"case": row["case"], "speed_mps": thesis()["table-6.1"]["speed_mps"]},
                               {}, row, scenario=f"table-6.1-{row['case']}")
                         for row in thesis()["table-6.1"]["rows"]),
            settings={**TRIAL, SETTING_PLAN_SPEED: round(thesis()["table-6.1"]["speed_mps"] * 1000.0)},
            measure="reach", tabulate="rates", settle=clock_start_s,
            chart=(("rate", "rate", "rate", None),)),
        Experiment(
            "match-scores", "whole matches of the strategy: the score and when each block was taken",
            scenario="match", duration_s=180.0, runs=10,
            groups=(Group("match", {}, {}, thesis()["match-scores"]["rows"][0]),),
            measure="score", tabulate="scores", settle=clock_start_s,
            chart=(("score", "own", "own", None),)),
        Experiment(
            "gyro-drift", "the gyro standing still: the estimated heading's change in 3 minutes (3.5.3)",
            scenario="still", duration_s=thesis()["gyro-drift"]["rows"][0]["time_min"] * 60.0, runs=5,
            groups=(Group("still", {}, {}),),
            measure="heading_drift", tabulate="per_run", settle=clock_start_s,
            chart=(("drift", "drift_deg", "drift_deg", None),)),
    ]
    return {e.name: e for e in experiments}


EXPERIMENTS = _build()


#: experiments on the vision laptop instead of matches: single rendered frames (reproduce/vision_accuracy.py)
#: and the laptop alone in the harness (reproduce/vision_timing.py): name -> about
FRAME_EXPERIMENTS = {
    "vision-accuracy": "the white-block search: error against distance ahead, detection and false detection (7.2.1)",
    "table-7.1": "the vision program's 150 frames with its serial thread at NORMAL and at LOWEST priority (7.3.1)",
    "table-7.2": "the vision program's 150 frames, single thread against multithread (7.3.2)",
}


def names() -> list[str]:
    return [*EXPERIMENTS, *FRAME_EXPERIMENTS]


def get(name: str) -> Experiment:
    """The experiment ``name``; a KeyError names the others."""
    try:
        return EXPERIMENTS[name]
    except KeyError:
        raise KeyError(f"no experiment {name!r} (experiments: {', '.join(names())})") from None

"""The match as the team met it: the start placement and the painted lines (thesis 4.3).

The thesis names the causes of its localisation errors: the gyro's drift, the
measuring wheels' diameter and mounting geometry (4.3, 4.3.1; encoders.py), and, for
Table 4.2's steady loss of X, "the field's white lines are not accurate, which put the
robot's start angle off" (4.3.4, the text above Table 4.2). This module draws the last
two for a match from its seed:

- the start placement: the team puts the robot by hand against the start zone's
  marks, so the world's start pose is the mark (what the main board's ROM holds as
  its start pose, sim/rom.py) plus a position and a heading error;
- the painted lines: each white line is painted a few mm off its nominal place. The
  world's fibre sensors and camera see the painted lines (``painted_field``); the
  field file's nominal positions stay what the firmware's ROM knows.

Every draw comes from its own seeded stream (rng.py) and is made whatever the
sigmas, so that zeroing one cause leaves every other cause's values as they were.
Magnitudes and their reasons: docs/FIELD.md, "Error causes".
"""

import dataclasses

from robocon.field.rng import component_rng
from robocon.settings import Section, at_least

PLACEMENT = Section("world.placement", {
    "start_sigma_mm": (3.0, "mm", "assumed (4.3.4, Table 4.2's text: the start placement): sigma of the robot's "
                       "position against its start mark along x and along y; placed by hand against painted "
                       "start-zone marks, ~1.5 mm at the chassis edge plus the marks' own paint error", at_least(0.0)),
    "start_sigma_deg": (0.25, "deg", "assumed (4.3.4: 'the field's white lines are not accurate, which put the "
                        "start angle off'): sigma of the start heading; a 600 mm chassis side against a start "
                        "line, each end off by ~1.5 mm (0.20 deg), and that line's own direction off by ~2 mm "
                        "over 1 m (0.16 deg)", at_least(0.0)),
})

LINES = Section("world.lines", {
    "paint_sigma_mm": (3.0, "mm", "assumed (4.3.4: the field's white lines are not accurate): sigma of each painted "
                       "line's offset from its nominal place; laid out with a steel tape from the field's edge "
                       "(class II: +/-(0.3 + 0.2 L/m) mm, 1.9 mm at 8 m) and taped or painted between the marked "
                       "ends (~1 mm each way)", at_least(0.0)),
})

#: the error causes these sections hold (config.idealise zeroes them)
PLACEMENT_CAUSES = ("start_sigma_mm", "start_sigma_deg")
LINES_CAUSES = ("paint_sigma_mm",)


def start_error(params: dict, seed: int, retry: int = 0) -> tuple[float, float, float]:
    """(dx mm, dy mm, dheading deg) of this match's placement against the start mark; ``retry`` k > 0:
    the k-th retry's placement (field/operator.py), a draw of its own."""
    z = component_rng(seed, "asbuilt.placement" + (f".retry{retry}" if retry else "")).standard_normal(3).tolist()
    s_mm, s_deg = params["start_sigma_mm"], params["start_sigma_deg"]
    return (s_mm * z[0], s_mm * z[1], s_deg * z[2])


def line_offsets(params: dict, seed: int, field) -> tuple[list[float], list[float]]:
    """Painted minus nominal position (mm) of each line parallel to y (``field.x_lines``)
    and each line parallel to x (``field.y_lines``)."""
    rng = component_rng(seed, "asbuilt.lines")
    s = params["paint_sigma_mm"]
    zx = rng.standard_normal(len(field.x_lines)).tolist()
    zy = rng.standard_normal(len(field.y_lines)).tolist()
    return [s * z for z in zx], [s * z for z in zy]


def painted_field(field, offsets: tuple[list[float], list[float]]):
    """A copy of ``field`` whose line positions are the painted ones (for the world's
    sensors and camera; the firmware keeps the nominal ``field``)."""
    ox, oy = offsets
    return dataclasses.replace(field, x_lines=[x + d for x, d in zip(field.x_lines, ox)],
                               y_lines=[y + d for y, d in zip(field.y_lines, oy)])

"""The one table of settings: the world's parameters, each board's build options, the wiring's.

Each owner declares its settings where the fact lives (``robocon/settings.py``); this
module gathers them under their full names:

- ``world.<model>.<key>``: the world models' sections (``field/config.py`` WORLD_SECTIONS);
- ``<board>.<key>``: the build options of the firmware the wiring puts on that board
  (the firmware class's ``OPTIONS``, a Section of relative keys), as a C build's
  ``-DNAME=VALUE``: the board host hands them to the firmware in ``rom["build"]``;
- ``wiring.<key>``: parameters of the wiring that are not a whole other wiring
  (``WIRING`` below; ``--wiring FILE`` stays for that).

``resolve(wiring, overrides)`` checks a run's overrides (name -> value) against the
table and splits them by owner; ``robocon settings`` lists the table with defaults,
units and sources.
"""

import difflib
from dataclasses import dataclass

from robocon.settings import Section, Setting, SettingError, at_least, parse_value

__all__ = ["DELIVERY_RULES", "INTRODUCED", "Resolved", "SettingError", "WIRING", "parse_assignment", "resolve", "table"]

#: How a cross-board delivery is timed (sim/hub.py): one whole quantum after its physical time,
#: clamped to the next boundary (``quantum``: every match before the setting existed); or at its
#: physical time, or at the next quantum boundary if that is later (``physical``).
DELIVERY_RULES = ("physical", "quantum")
DEFAULT_DELIVERY = "quantum"  # the setting's default (WIRING), and the Hub's, the harness's and playback's

WIRING = Section("wiring", {
    "lockstep.delivery": (
        DEFAULT_DELIVERY, "",
        "ours (docs/ARCHITECTURE.md, \"When a delivery lands\"): quantum = one whole quantum after its "
        "physical time, a constant delay (every capture before this setting ran it, and every committed "
        "reproduction); physical = at its physical time, or at the next quantum boundary when that is "
        "later: a hop as long as the quantum that its link resolves at once (a UART character) keeps its "
        "own time at any --quantum-us, a shorter one lands 0 to 1 quantum late by its phase",
        DELIVERY_RULES),
    "motor_box.reply_delay_us": (
        4960, "us",
        "only the other reading (sim/wiring_main_drives.toml, boxes on the main board's RS-485 bus): a "
        "motor box's processing time before it acknowledges a speed command; with the 1.04 ms of "
        "characters at 115200 baud and the lockstep's two quanta it makes the 8 ms of 5.3 "
        "(sim/devices.py)", at_least(0.0)),
})


#: Settings added after captures were made without them: name -> the value such a capture ran with
#: (a replay of a capture whose header does not record the setting runs that value, and does not
#: count it as changed).
INTRODUCED = {"wiring.lockstep.delivery": "quantum", "world.referee.end_after_takes": 0}


def _world_sections() -> list[Section]:
    from robocon.field import config

    return list(config.WORLD_SECTIONS)


def _board_sections(wiring: dict) -> list[Section]:
    """Each board's build options, under the board's name."""
    from robocon.sim.wiring import load_object

    out = []
    for board, spec in sorted(wiring["boards"].items()):
        options = getattr(load_object(spec["firmware"]), "OPTIONS", None)
        if options is not None:
            out.append(options.under(board))
    return out


def sections(wiring: dict) -> list[Section]:
    return _world_sections() + _board_sections(wiring) + [WIRING]


def _entries(wiring: dict) -> dict[str, tuple[Section, str, Setting]]:
    """Every setting by its full name, in name order, with its section and key."""
    out = {f"{sec.prefix}.{key}": (sec, key, setting)
           for sec in sections(wiring) for key, setting in sec.settings.items()}
    return dict(sorted(out.items()))


def table(wiring: dict) -> dict[str, Setting]:
    """Every setting by its full name, in name order."""
    return {name: entry[2] for name, entry in _entries(wiring).items()}


@dataclass
class Resolved:
    """A run's settings, by owner."""

    values: dict  # full name -> value, every setting (recorded in the capture header)
    world: dict  # the World's configuration: model -> key -> value (field/config.py)
    boards: dict  # board -> its build options (key -> value)
    wiring: dict  # key -> value


def resolve(wiring: dict, overrides: dict | None) -> Resolved:
    """The table's defaults with ``overrides`` (full name -> value) applied and checked."""
    entries = _entries(wiring)
    values = {name: setting.default for name, (_sec, _key, setting) in entries.items()}
    for name, value in (overrides or {}).items():
        if name not in entries:
            near = difflib.get_close_matches(name, entries, n=1)
            hint = f" (did you mean {near[0]}?)" if near else " (`robocon settings` lists them)"
            raise SettingError(f"{name}: no such setting{hint}")
        values[name] = entries[name][2].check(value, name)
    world: dict = {}
    boards: dict = {b: {} for b in wiring["boards"]}
    wired: dict = {}
    for name, (section, key, _setting) in entries.items():
        top, *path = section.prefix.split(".")
        if top == "world":
            node = world
            for part in path:
                node = node.setdefault(part, {})
            node[key] = values[name]
        elif section is WIRING:
            wired[key] = values[name]
        else:
            boards[section.prefix][key] = values[name]
    return Resolved(values, world, boards, wired)


def parse_assignment(text: str) -> tuple[str, object]:
    """``NAME=VALUE`` as given to ``--set`` -> (name, value)."""
    name, eq, value = text.partition("=")
    if not eq or not name.strip():
        raise SettingError(f"--set {text!r}: expected NAME=VALUE (e.g. main.localisation=single)")
    try:
        return name.strip(), parse_value(value.strip())
    except SettingError as exc:
        raise SettingError(f"--set {name.strip()}: {exc}") from None

"""Replay a capture: re-run the match, or one board alone, and compare with the recording.

Whole match: the header holds the seed, the configuration and the wiring; the
match is run again and every record it produces is compared, in order, with the
recorded one. One board: that board's firmware runs alone; every other board
and device is played back from its recorded outputs, the world from the
recorded sensor samples, through the same link models, and the board's own
outputs are compared with its recorded ones. Either way the first difference
stops the replay and is reported with its time, link, expected and got.

Before comparing, the firmware fingerprints the header records are checked
against today's firmware: a board whose firmware changed is named first.

How far to run comes from the capture's end record (docs/CAPTURE.md): a capture
stopped by a signal, ended once its outcome was decided (``world.referee.end_after_takes``)
or ended by a board's failure is compared up to where it ends; a failure the firmware
raised is run into and must come again, the same board at the same time with the same
cause. A capture with no end record (cut
short, or of format 1) is compared as far as it goes.
"""

import re
from dataclasses import dataclass

from robocon.bus.capture import CaptureReader
from robocon.bus.faults import parse_fault_specs
from robocon.bus.records import KIND_NAMES, NOTE, SENSOR, Record
from robocon.bus.show import fmt_seconds
from robocon.sim import rom as rom_mod
from robocon.sim import wiring as wiring_mod
from robocon.sim.host import BoardHost
from robocon.sim.match import ConfigError, Match, MatchConfig, firmware_fingerprints
from robocon.sim.nodes import FIRMWARE, BoardFault
from robocon.sim.playback import Feed, NullSink, PlaybackNode, PlaybackWorld, solo_hub
from robocon.sim.settings import INTRODUCED
from robocon.units import US, fmt_time


@dataclass
class Divergence:
    t_ns: int
    link: str
    expected: Record | None
    got: Record | None

    def describe(self) -> str:
        return (f"first difference at {fmt_seconds(self.t_ns)} s on {self.link}: "
                f"expected {_show(self.expected)}, got {_show(self.got)}")


@dataclass
class FailureDivergence:
    """The replay's board failure differs from the recorded one (or one of them has none)."""

    t_ns: int
    expected: dict | None  # the recording's end record of a board failure
    got: BoardFault | None

    def describe(self) -> str:
        e, g = self.expected, self.got
        want = f"board {e['board']} failing at {fmt_time(e['fault_t_ns'])}: {e['cause']}" if e else "no failure"
        got = f"board {g.board} failing at {fmt_time(g.t_ns)}: {g.cause}" if g else "no failure"
        return f"the recording has {want}; the replay gave {got}"


@dataclass
class ReplayResult:
    compared: int
    divergence: Divergence | FailureDivergence | None
    what: str
    ending: str = ""  # how long the recording is and why it ends there
    firmware_changed: tuple = ()  # boards whose firmware differs from the recorded fingerprint
    rom_changed: tuple = ()  # boards whose ROM (field file, scenario) differs from the recorded one
    settings_changed: tuple = ()  # settings whose value today differs from the recorded one

    @property
    def identical(self) -> bool:
        return self.divergence is None

    def firmware_line(self) -> str | None:
        """What to say before the comparison when the firmware is not the recorded one."""
        lines = []
        if self.firmware_changed:
            lines.append(f"firmware differs from the recording: {', '.join(self.firmware_changed)} "
                         "(the replay runs today's firmware)")
        if self.rom_changed:
            lines.append(f"ROM differs from the recording: {', '.join(self.rom_changed)} "
                         "(the field file or the scenario changed; the replay runs today's)")
        if self.settings_changed:
            lines.append(f"settings differ from the recording: {', '.join(self.settings_changed)} "
                         "(a default or the scenario changed; the replay runs today's)")
        return "\n".join(lines) or None

    def summary_line(self) -> str:
        ending = f"; {self.ending}" if self.ending else ""
        if self.identical:
            return f"replay of {self.what} identical: {self.compared} events compared{ending}"
        return (f"replay of {self.what} differs after {self.compared} identical events: "
                f"{self.divergence.describe()}{ending}")


def _show(rec: Record | None) -> str:
    if rec is None:
        return "nothing (the recording ends)"
    # each record's exact time: two records may differ in nothing else
    return f"{KIND_NAMES[rec.kind]} at {fmt_seconds(rec.t_ns)} s from {rec.src} flags {rec.flags:#x} {rec.payload!r}"


class ReplayError(ValueError):
    """The replay was asked for something the capture does not hold."""


class _Stop(Exception):
    pass


class _Comparer:
    """A capture sink that compares what it is given with the recorded stream.

    With ``prefix`` (a recording with no end record) the recording running out is
    its end, not a difference: the replay stops there.
    """

    def __init__(self, expected, keep=None, prefix: bool = False):
        self._expected = iter(expected)
        self._keep = keep
        self._prefix = prefix
        self.compared = 0
        self.last_t = 0  # time of the last record compared
        self.divergence = None
        self.ran_out = False  # the prefix recording ended before the replay did

    def _next_expected(self):
        for rec in self._expected:
            if self._keep is None or self._keep(rec):
                return rec
        return None

    def write_many(self, records) -> None:
        keep = self._keep
        for rec in records:
            if keep is not None and not keep(rec):
                continue
            want = self._next_expected()
            if want != rec:
                if want is None and self._prefix:
                    self.ran_out = True
                else:
                    self.divergence = Divergence(rec.t_ns, rec.link, want, rec)
                raise _Stop
            self.compared += 1
            self.last_t = rec.t_ns

    def finish(self) -> None:
        if self.divergence is None and not self.ran_out:
            rest = self._next_expected()
            if rest is not None:
                self.divergence = Divergence(rest.t_ns, rest.link, rest, None)

    def close(self, end=None) -> None:
        pass


def _config(header: dict, mode: str = MatchConfig.mode) -> MatchConfig:
    """The recorded match's configuration: the values a capture records (``MatchConfig.simulated``)
    and its wiring, run in ``mode``."""
    recorded = header["config"]
    values = {k: recorded[k] for k in MatchConfig().simulated()}
    values["settings"] = {**_introduced(header), **values["settings"]}
    return MatchConfig(**values, mode=mode, wiring=header["wiring"])


def _introduced(header: dict) -> dict:
    """The values a capture made before a setting existed ran with (``settings.INTRODUCED``), for
    each such setting its header does not record."""
    recorded = header.get("settings", {})
    return {name: value for name, value in INTRODUCED.items() if name not in recorded}


def _settings_changed(header: dict, match) -> tuple:
    """The settings whose value, resolved today from the recorded overrides, the scenario and
    the defaults, is not what the capture recorded (a recorded name today has not counts too)."""
    recorded = {**_introduced(header), **header.get("settings", {})}
    today = match.settings.values
    return tuple(sorted(n for n in set(recorded) | set(today) if recorded.get(n) != today.get(n)))


def _rom_changed(header: dict, rom: dict, boards) -> tuple:
    """The boards whose ROM, built today from the field file and the scenario, is not the recorded one."""
    recorded = header.get("rom_fingerprint", {})
    return tuple(b for b in boards if recorded.get(b) != rom_mod.fingerprint(rom[b]))


def check_recorded(path, header: dict) -> None:
    """The capture's header holds a match to rebuild: every configuration value a capture records
    (``MatchConfig.simulated``) and a wiring that passes the wiring check (before a replay loads
    any firmware it names); the values' types are MatchConfig.check's."""
    config = header.get("config")
    if isinstance(config, dict) and "world" in config and "settings" not in config:
        raise ReplayError(f"{path}: made before settings and scenarios (its config holds a world table): "
                          "this robocon cannot rebuild that match; `robocon capture show` still reads it")
    keys = MatchConfig().simulated()
    missing = [k for k in keys if not isinstance(config, dict) or k not in config]
    if missing:
        raise ReplayError(f"{path}: not a match capture: its header's config has no {', '.join(missing)}")
    wiring_mod.check(header.get("wiring"), "recorded wiring")
    if not isinstance(header.get("firmware", {}), dict):  # board -> the recorded firmware's fingerprint
        raise ReplayError(f"{path}: the header's firmware is not a table of fingerprints")
    attached = header.get("attached", {})  # boards that were a serial port's (sim/attach.py)
    if not isinstance(attached, dict) or not set(attached) <= set(header["wiring"]["boards"]):
        raise ReplayError(f"{path}: the header's attached is not a table of the recorded wiring's boards")
    wired = {link["name"] for link in header["wiring"]["links"]} | {"world"}
    if set(header.get("links", ())) != wired:  # the records name their links from this list
        raise ReplayError(f"{path}: the header's links do not match its recorded wiring's")
    try:
        _config(header).check()
    except ConfigError as exc:
        raise ReplayError(f"{path}: recorded configuration: {exc}") from None


def replay(path, board: str | None = None, mode: str = "inprocess") -> ReplayResult:
    """Replay the capture at ``path``: the whole match, or ``board`` alone. A header that holds
    no match to rebuild (``check_recorded``) is a ReplayError or WiringError before anything runs."""
    reader = CaptureReader(path)
    header = reader.header
    check_recorded(path, header)
    if board is not None and board not in header["wiring"]["boards"]:
        known = ", ".join(header["wiring"]["boards"])
        raise ReplayError(f"{path}: no board {board!r} in this capture (boards: {known})")
    attached = header.get("attached", {})
    if board in attached:
        raise ReplayError(f"{path}: board {board} was attached to {attached[board]} in this match: its records are "
                          "the program's on the port, no firmware of ours; replay the whole match or another board")
    ran = [b for b in sorted(header["wiring"]["boards"]) if b not in attached]
    changed = _firmware_changed(header, [board] if board is not None else ran)
    end = reader.read_end()
    if board is None:
        result = _replay_match(reader, header, mode, end)
    else:
        result = _replay_board(reader, header, board, end)
    result.firmware_changed = changed
    return result


def _firmware_changed(header: dict, boards) -> tuple:
    """The boards whose firmware today has another fingerprint than the recorded one."""
    recorded = header.get("firmware", {})
    specs = header["wiring"]["boards"]
    today = firmware_fingerprints({b: specs[b]["firmware"] for b in boards})
    return tuple(b for b in boards if recorded.get(b) != today[b])


def _plan(end: dict | None, run_ns: int, quantum: int, board: str | None):
    """How to replay a recording with end record ``end``: (time to run to, the failure
    the replay must reproduce or None, compare as a prefix)."""
    if end is None:
        return run_ns, None, True
    t = end.get("t_ns", 0)
    if end["reason"] == "board_failure" and end.get("kind") == FIRMWARE and board in (None, end["board"]):
        return t + quantum, end, False  # into the quantum the firmware raised in
    return t, None, end["reason"] == "error"


def _ending(end: dict | None, comparer: _Comparer, run_ns: int) -> str:
    """How long the recording is and why it ends there."""
    if end is None:
        if not comparer.ran_out:
            return ""
        return (f"the recording has no end record (cut short, or of capture format 1) and ends at "
                f"{fmt_time(comparer.last_t)}, where the comparison stopped")
    length = f"the recording is {fmt_time(end.get('t_ns', 0))} long"
    reason = end["reason"]
    if reason == "complete":
        return ""
    if reason == "stopped":
        return f"{length} (of {fmt_time(run_ns)}): the match was stopped by {end['signal']}"
    if reason == "decided":
        return (f"{length} (of {fmt_time(run_ns)}): the run ended when the referee had seen the takes "
                "world.referee.end_after_takes asks for")
    if reason == "board_failure":
        why = f"board {end['board']} failed at {fmt_time(end['fault_t_ns'])}: {end['cause']}"
        if end.get("kind") != FIRMWARE:
            why += " (not the firmware's doing: the replay stops before it)"
        return f"{length} (of {fmt_time(run_ns)}): {why}"
    return f"{length} (of {fmt_time(run_ns)}): the match ended with an error"


def _compare_run(run, t_stop: int, comparer: _Comparer, failure: dict | None) -> None:
    """Run to ``t_stop`` comparing; the run must raise the recorded ``failure`` if any."""
    got = None
    try:
        run(t_stop)
    except _Stop:
        return
    except BoardFault as exc:
        got = exc
    if comparer.divergence is not None:
        return
    if got is not None:
        same = failure is not None and (got.board, got.t_ns, got.cause) == (
            failure["board"], failure["fault_t_ns"], failure["cause"])
        if not same:
            comparer.divergence = FailureDivergence(got.t_ns, failure, got)
            return
    comparer.finish()
    if comparer.divergence is None and failure is not None and got is None:
        comparer.divergence = FailureDivergence(failure["fault_t_ns"], failure, None)


def _rebuilt(path, cfg: MatchConfig, **kwargs) -> Match:
    """The recorded match built again; what it cannot be built from today (the recorded scenario
    file gone, a setting this robocon refuses) is said as the recording's, not as an option the
    user of ``replay`` never gave."""
    try:
        return Match(cfg, None, recorded=True, **kwargs)
    except ConfigError as exc:
        said = re.sub(r"^(--[\w-]+): ", r"its \1 ", str(exc))  # "--scenario: X does not exist"
        raise ReplayError(f"{path}: cannot rebuild the recorded match: {said}") from None


def _replay_match(reader, header: dict, mode: str, end: dict | None) -> ReplayResult:
    cfg = _config(header, mode)
    t_stop, failure, prefix = _plan(end, cfg.run_ns, cfg.quantum_us * US, None)
    comparer = _Comparer(reader, prefix=prefix)
    match = _rebuilt(reader.path, cfg, sink=comparer, playback=_attached_playback(reader.path, header))

    def run(t: int) -> None:  # a board may fail while it is built: that is part of the comparison
        match.start()
        match.hub.run(t)

    try:
        _compare_run(run, t_stop, comparer, failure)
    finally:
        match.close()
    return ReplayResult(comparer.compared, comparer.divergence, "the whole match", _ending(end, comparer, cfg.run_ns),
                        rom_changed=_rom_changed(header, match.rom, sorted(header["wiring"]["boards"])),
                        settings_changed=_settings_changed(header, match))


def _attached_playback(path, header: dict) -> dict:
    """For a match with nodes on serial ports (sim/attach.py): each such node played back from
    what it sent, read from the capture as the replay goes (the outside world's bytes are inputs)."""
    out = {}
    for name in sorted(header.get("attached", {})):
        mine = _is_output_of(name)
        node = out[name] = PlaybackNode(name)
        node.feed = Feed((rec for rec in CaptureReader(path) if mine(rec)), node.add)
    return out


def _is_output_of(board: str):
    return lambda rec: rec.src == board and rec.kind != SENSOR and not rec.flags & NOTE


def _replay_board(reader, header: dict, board: str, end: dict | None) -> ReplayResult:
    cfg = _config(header, "inprocess")
    wiring = header["wiring"]  # checked by check_recorded
    t_stop, failure, prefix = _plan(end, cfg.run_ns, cfg.quantum_us * US, board)
    faults = parse_fault_specs(cfg.faults)
    match = _rebuilt(reader.path, cfg, sink=NullSink())  # builds the board's ROM as the match did
    host = BoardHost(board, wiring, cfg.seed, match.rom[board], faults=faults, world_config=match.settings.world)
    comparer = _Comparer(CaptureReader(reader.path), _is_output_of(board), prefix=prefix)
    peers: dict = {}

    def route(rec):
        if rec.flags & NOTE:
            return
        if rec.kind == SENSOR:
            if rec.src == board:
                world.add((rec.t_ns, board, rec.payload[0], rec.payload[1]))
        elif rec.src in peers:
            peers[rec.src].add(rec)

    feed = Feed(reader, route)  # the peers' records, read up to the end of each quantum as it comes
    world = PlaybackWorld(feed=feed)
    hub, solo_peers = solo_hub(host, wiring, cfg.seed, faults, cfg.quantum_us * US, world, comparer, feed,
                                 match.settings.wiring["lockstep.delivery"])
    peers.update(solo_peers)
    _compare_run(hub.run, t_stop, comparer, failure)
    return ReplayResult(comparer.compared, comparer.divergence, f"board {board}", _ending(end, comparer, cfg.run_ns),
                        rom_changed=_rom_changed(header, match.rom, [board]),
                        settings_changed=_settings_changed(header, match))

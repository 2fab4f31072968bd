"""Load and check the wiring file: which boards exist and how their ports are joined.

The wiring is data (``wiring.toml`` beside this module); this module turns it
into plain dicts and checks it, so that a bad file is reported as one line that
names the file, the entry and the problem.
"""

import tomllib
from importlib import resources
from pathlib import Path

from robocon.bus.link import parse_end

CHIPS = ("LPC2131", "LPC2138", "ATmega128", "EeePC")
DEVICE_MODELS = ("motor_box",)
LOCAL_DEVICE_MODELS = ("ADS1255", "encoder_board")
LINK_KINDS = ("uart", "rs485", "spi", "wire")


class WiringError(ValueError):
    pass


def default_path() -> Path:
    return Path(str(resources.files("robocon.sim") / "wiring.toml"))


def split_end(end: str, where: str) -> tuple[str, str]:
    """``parse_end``, with a wiring error that says where the bad end is."""
    try:
        return parse_end(end)
    except ValueError:
        raise WiringError(f"{where}: {end!r} is not of the form node:port") from None


def load(path: str | Path | None = None) -> dict:
    """Read and check a wiring file; returns {"boards", "devices", "links", "source"}."""
    path = Path(path) if path is not None else default_path()
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise WiringError(f"wiring file {path} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise WiringError(f"wiring file {path}: {exc}") from None
    wiring = {
        "boards": data.get("boards", {}),
        "devices": data.get("devices", {}),
        "links": data.get("links", []),
    }
    check(wiring, str(path))
    return wiring


def _require(entry: dict, key: str, where: str):
    if key not in entry:
        raise WiringError(f"{where}: missing '{key}'")
    return entry[key]


def check(wiring: dict, source: str = "wiring") -> None:
    boards, devices = wiring["boards"], wiring["devices"]
    if not boards:
        raise WiringError(f"{source}: no [boards] defined")
    for name, board in boards.items():
        where = f"{source}: boards.{name}"
        chip = _require(board, "chip", where)
        if chip not in CHIPS:
            raise WiringError(f"{where}.chip: unknown chip {chip!r} (known: {', '.join(CHIPS)})")
        firmware = _require(board, "firmware", where)
        if ":" not in firmware:
            raise WiringError(f"{where}.firmware: {firmware!r} is not module:Class")
        for i, dev in enumerate(board.get("devices", [])):
            model = _require(dev, "model", f"{where}.devices[{i}]")
            if model not in LOCAL_DEVICE_MODELS:
                raise WiringError(f"{where}.devices[{i}].model: unknown device {model!r}")
    for name, dev in devices.items():
        model = _require(dev, "model", f"{source}: devices.{name}")
        if model not in DEVICE_MODELS:
            raise WiringError(f"{source}: devices.{name}.model: unknown device {model!r}")
        if name in boards:
            raise WiringError(f"{source}: devices.{name}: a board has that name too")
    nodes = set(boards) | set(devices)
    seen = set()
    for i, link in enumerate(wiring["links"]):
        where = f"{source}: links[{i}]"
        name = _require(link, "name", where)
        where = f"{source}: links[{i}] ({name})"
        if name in seen:
            raise WiringError(f"{where}: link name used twice")
        seen.add(name)
        kind = _require(link, "kind", where)
        if kind not in LINK_KINDS:
            raise WiringError(f"{where}.kind: unknown kind {kind!r} (known: {', '.join(LINK_KINDS)})")
        for end in _ends(link, where):
            node, _port = split_end(end, where)
            if node not in nodes:
                raise WiringError(f"{where}: unknown node {node!r} in {end!r}")


def _ends(link: dict, where: str) -> list[str]:
    kind = link["kind"]
    if kind == "uart":
        ends = _require(link, "ends", where)
        if len(ends) != 2:
            raise WiringError(f"{where}.ends: a UART joins exactly two ends")
        return list(ends)
    if kind == "rs485":
        out = []
        for j, node in enumerate(_require(link, "nodes", where)):
            out.append(_require(node, "end", f"{where}.nodes[{j}]"))
            out.append(_require(node, "de", f"{where}.nodes[{j}]"))
        return out
    if kind == "wire":
        return [_require(link, "from", where), *_require(link, "to", where)]
    out = [_require(link, "master", where)]
    for j, slave in enumerate(_require(link, "slaves", where)):
        _require(slave, "name", f"{where}.slaves[{j}]")
        out.append(_require(slave, "ssel", f"{where}.slaves[{j}]"))
        if not slave.get("local"):
            out.append(_require(slave, "end", f"{where}.slaves[{j}]"))
    return out


def node_names(wiring: dict) -> list[str]:
    return list(wiring["boards"]) + list(wiring["devices"])

"""`robocon capture show`: a capture as text or JSON lines, protocol frames named.

Text: one line per record (time in seconds with 9 decimals, link, src, kind,
content, flags), and after a record that completes a protocol frame an
indented ``= ...`` line naming it. JSON: one object per record; a record that
completes frames carries them in a ``decoded`` list.
"""

import json
import math
from collections.abc import Iterator

from robocon.bus.capture import CaptureReader
from robocon.bus.decode import FrameDecoder, describe
from robocon.bus.records import (
    CFG,
    KIND_NAMES,
    LOAD,
    RS485,
    SENSOR,
    SPI,
    UART,
    WIRE,
    Record,
    flag_names,
)
from robocon.bus.serial_line import lcr_name
from robocon.units import S


def show_lines(path, link: str | None = None, as_json: bool = False) -> Iterator[str]:
    """Lines describing the capture at ``path``; CaptureError/ValueError for bad input."""
    reader = CaptureReader(path)
    if link is not None and link not in reader.links:
        known = ", ".join(reader.links) or "(none)"
        raise ValueError(f"unknown link {link!r}; the capture's links are: {known}")
    decoder = FrameDecoder()
    for rec in reader:
        if link is not None and rec.link != link:
            continue
        frames = decoder.feed(rec)
        if as_json:
            obj = record_json(rec)
            if frames:
                obj["decoded"] = frames
            yield json.dumps(obj, separators=(",", ":"), default=_json_default)
        else:
            yield record_text(rec)
            for frame in frames:
                yield "    = " + describe(frame)


def fmt_seconds(t_ns: int) -> str:
    """Exact virtual time in seconds with 9 decimals (no float rounding)."""
    sign = "-" if t_ns < 0 else ""
    whole, frac = divmod(abs(t_ns), S)
    return f"{sign}{whole}.{frac:09d}"


def _kind_name(kind: int) -> str:
    return KIND_NAMES[kind] if 0 <= kind < len(KIND_NAMES) else f"kind{kind}"


def _hex(value, bits: int = 8) -> str:
    if not isinstance(value, int):
        return repr(value)
    return f"{value:0{max(2, (bits + 3) // 4)}x}"


def _lcr_text(lcr) -> str:
    """'8N1' for a line control code; a payload that is not one is shown as it is."""
    return lcr_name(lcr) if isinstance(lcr, int) else repr(lcr)


def record_text(rec: Record) -> str:
    t, kind, link, src, flags, p = rec
    said = 0  # a flag the body already states is not repeated in brackets
    if kind in (UART, RS485):
        value, baud, lcr = p
        line_fmt = f"{baud} {_lcr_text(lcr)}"
        body = f"cfg {line_fmt}" if flags & CFG else f"0x{_hex(value)} {line_fmt}"
        said = CFG
    elif kind == SPI:
        mosi, miso, slave, bits, mode = p
        if flags & CFG:
            body = f"cfg {bits} bit mode {mode} slave {slave}"
            said = CFG
        elif flags & LOAD:
            body = f"load 0x{_hex(miso, bits)} slave {slave}"
            said = LOAD
        else:
            body = f"mosi 0x{_hex(mosi, bits)} miso 0x{_hex(miso, bits)} slave {slave} {bits} bit mode {mode}"
    elif kind == WIRE:
        level, line = p
        body = f"{line} = {level}" if line else f"level {level}"
    elif kind == SENSOR:
        name, values = p
        shown = values if isinstance(values, (tuple, list)) else (values,)
        body = f"{name} {' '.join(repr(v) for v in shown)}"
    else:
        body = repr(p)
    names = flag_names(flags & ~said)
    text = f"{fmt_seconds(t)}  {link:<12} {src:<12} {_kind_name(kind):<6} {body}"
    return text + (f"  [{','.join(names)}]" if names else "")


def _json_value(v):
    if isinstance(v, float) and not math.isfinite(v):
        return repr(v)  # JSON has no NaN or infinity: "nan", "inf", "-inf"
    return v


def _json_default(v):
    return v.hex() if isinstance(v, (bytes, bytearray)) else repr(v)


def record_json(rec: Record) -> dict:
    t, kind, link, src, flags, p = rec
    obj = {"t_ns": t, "link": link, "src": src, "kind": _kind_name(kind), "flags": flag_names(flags)}
    if kind in (UART, RS485):
        value, baud, lcr = p
        obj["data"] = _hex(value)
        obj["baud"] = baud
        obj["lcr"] = _lcr_text(lcr)
    elif kind == SPI:
        mosi, miso, slave, bits, mode = p
        obj.update(mosi=_hex(mosi, bits), miso=_hex(miso, bits), slave=slave, bits=bits, mode=mode)
    elif kind == WIRE:
        obj["level"], obj["line"] = p
    elif kind == SENSOR:
        name, values = p
        obj["name"] = name
        obj["values"] = [_json_value(v) for v in values] if isinstance(values, (tuple, list)) else values
    else:
        obj["payload"] = repr(p)
    return obj

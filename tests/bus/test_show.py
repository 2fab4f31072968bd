"""`capture show`: listing fields, JSON fields, and protocol frames named on the record that completes them."""

import json

import pytest

from robocon.bus.capture import CaptureError, CaptureWriter
from robocon.bus.records import (
    CFG,
    COLLISION,
    DROPPED,
    INJECTED,
    LOAD,
    NOTE,
    RS485,
    SENSOR,
    SPI,
    UART,
    UNLOADED,
    WIRE,
    Record,
)
from robocon.bus.show import UnknownLink, show_lines
from robocon.protocols import gyro_frame, nav_frame, rs485, vision

HEADER = {
    "seed": 1,
    "links": ["nav_ssp", "rs485", "vision", "data_ready"],
    "nodes": ["nav", "main", "gyro", "mech", "laptop", "motor_left"],
    "sensors": ["gyro_ain"],
}


def traffic():
    recs, t = [], 1_000
    for w in nav_frame.encode(90_500, 123_456, -7_890):
        t += 3_000
        recs.append(Record(t, SPI, "nav_ssp", "nav", 0, (w, 0, "main", 16, 0)))
    recs.append(Record(t, SPI, "nav_ssp", "gyro", LOAD, (0, gyro_frame.HEADER, "gyro", 16, 0)))
    for w in gyro_frame.encode(-1_250):
        t += 3_000
        recs.append(Record(t, SPI, "nav_ssp", "nav", 0, (0, w, "gyro", 16, 0)))
    for b in rs485.encode(rs485.ADDR_MOTOR_RIGHT, rs485.CMD_SPEED, rs485.speed_payload(-300)):
        t += 86_806
        recs.append(Record(t, RS485, "rs485", "main", 0, (b, 115200, 3)))
    for b in rs485.encode(rs485.REPLY | rs485.ADDR_MECH, rs485.CMD_STATUS, b"\x01"):
        t += 86_806
        recs.append(Record(t, RS485, "rs485", "mech", 0, (b, 115200, 3)))
    # a link annotation repeats a character; it is listed but never decoded again
    recs.append(Record(t, RS485, "rs485", "bus", COLLISION | NOTE, (b, 115200, 3)))
    packet = vision.encode(vision.TYPE_RESULT, vision.result_payload((350, -20), 2, [(500, 0), (750, -250)]))
    for b in packet:
        t += 86_806
        recs.append(Record(t, UART, "vision", "laptop", 0, (b, 115200, 3)))
    for b in vision.encode(vision.TYPE_RESULT, vision.result_payload(None, 0, [])):
        t += 86_806
        recs.append(Record(t, UART, "vision", "laptop", 0, (b, 115200, 3)))
    recs.append(Record(t, UART, "vision", "main", CFG, (0, 115200, 0x1B)))
    recs.append(Record(t + 1, WIRE, "data_ready", "nav", 0, (1, "")))
    recs.append(Record(t + 2, SENSOR, "gyro_ain", "gyro", 0, ("gyro_ain", (2.5, 7, float("nan")))))
    return recs


@pytest.fixture
def cap(tmp_path):
    path = tmp_path / "c.rbcap"
    with CaptureWriter(path, HEADER) as w:
        w.write_many(traffic())
    return path


def test_text_lists_every_record_and_names_frames_after_them(cap):
    lines = list(show_lines(cap))
    records = [line for line in lines if not line.startswith("    = ")]
    assert len(records) == len(traffic())
    first = records[0].split()
    assert first[:4] == ["0.000004000", "nav_ssp", "nav", "spi"] and "0xa55a" in records[0]
    frames = [(i, line) for i, line in enumerate(lines) if line.startswith("    = ")]
    texts = [line for _, line in frames]
    assert texts[0] == "    = nav frame: angle 90.500 deg, mileage L 1234.56 mm R -78.90 mm"
    assert texts[1] == "    = gyro frame: angle -1.250 deg"
    assert texts[2] == "    = rs485 SPEED command to motor_right: speed -300 mm/s"
    assert texts[3] == "    = rs485 STATUS reply from mech: payload 01"
    assert texts[4] == "    = vision RESULT: block (350, -20) mm, lines 2, obstacles (500, 0) (750, -250)"
    assert texts[5] == "    = vision RESULT: block none, lines 0, obstacles none"
    # the nav frame is named right after its eighth word
    assert frames[0][0] == 8 and "0x" + format(nav_frame.encode(90_500, 123_456, -7_890)[7], "04x") in lines[7]
    # the collision note repeats mech's last character: listed under mech, for the bus
    assert any(" mech " in line and line.endswith("note for the bus  [collision]") for line in lines)
    assert any("cfg 115200 8E1" in line for line in lines)
    assert any("load 0x5aa5 slave gyro" in line for line in lines)


def test_json_fields_per_kind_and_decoded_on_completing_record(cap):
    objs = [json.loads(line) for line in show_lines(cap, as_json=True)]
    assert len(objs) == len(traffic())
    assert {o["kind"] for o in objs} == {"uart", "rs485", "spi", "wire", "sensor"}
    spi = objs[0]
    assert spi["t_ns"] == 4_000 and spi["src"] == "nav" and spi["mosi"] == "a55a" and spi["miso"] == "0000"
    assert spi["slave"] == "main" and spi["flags"] == []
    assert objs[7]["decoded"] == [{
        "protocol": "nav_frame", "angle": 90_500, "mileage_left": 123_456, "mileage_right": -7_890,
        "angle_deg": 90.5, "mileage_left_mm": 1234.56, "mileage_right_mm": -78.9,
    }]
    assert all("decoded" not in o for o in objs[:7])
    byte = next(o for o in objs if o["kind"] == "rs485")
    assert byte["data"] == "55" and byte["baud"] == 115200 and byte["lcr"] == "8N1"
    reply = next(o for o in objs if o["kind"] == "rs485" and "decoded" in o and o["src"] == "mech")
    assert reply["flags"] == []
    note = next(o for o in objs if "note_for" in o)
    assert note["src"] == "mech" and note["note_for"] == "bus"
    assert note["flags"] == ["collision", "note"] and "decoded" not in note
    assert reply["decoded"][0]["reply"] is True and reply["decoded"][0]["node"] == "mech"
    result = next(o["decoded"][0] for o in objs if "decoded" in o and o["decoded"][0]["protocol"] == "vision")
    assert result["block"] == [350, -20] and result["obstacles"] == [[500, 0], [750, -250]]
    wire = next(o for o in objs if o["kind"] == "wire")
    assert wire["level"] == 1 and wire["line"] == ""
    sensor = objs[-1]
    assert sensor["name"] == "gyro_ain" and sensor["values"] == [2.5, 7, "nan"]
    assert next(o for o in objs if o["flags"] == ["cfg"] and o["kind"] == "uart")["lcr"] == "8E1"


def test_link_filter_and_unknown_link(cap):
    lines = [json.loads(x) for x in show_lines(cap, link="rs485", as_json=True)]
    assert lines and all(o["link"] == "rs485" for o in lines)
    with pytest.raises(UnknownLink, match="no link 'rs458'.*nav_ssp, rs485, vision, data_ready"):
        list(show_lines(cap, link="rs458"))


def test_dropped_bytes_do_not_complete_a_frame(tmp_path):
    recs = [r for r in traffic() if r.link == "rs485" and r.src == "main"]
    recs[3] = recs[3]._replace(flags=DROPPED | NOTE)
    path = tmp_path / "c.rbcap"
    with CaptureWriter(path, HEADER) as w:
        w.write_many(recs)
    assert not any(line.startswith("    = ") for line in show_lines(path))


def test_not_a_capture(tmp_path):
    path = tmp_path / "x.txt"
    path.write_text("nope")
    with pytest.raises(CaptureError, match="not a robocon capture"):
        list(show_lines(path))


WIRED = dict(HEADER, wiring={"links": [
    {"name": "nav_ssp", "kind": "spi", "master": "nav:SSP", "hz": 5529600,
     "slaves": [{"name": "main", "end": "main:SSP", "ssel": "nav:P0.11"}]},
    {"name": "vision", "kind": "uart", "ends": ["main:UART0", "laptop:COM1"]},
]})


def test_a_fault_note_is_listed_under_the_node_that_drove_the_line(tmp_path):
    """Notes are recorded with the receiver as src; show lists them under the driver, for the receiver."""
    word = (0xA55A, 0, "main", 16, 0)
    recs = [
        Record(1_000, SPI, "nav_ssp", "nav", UNLOADED, word),
        Record(1_000, SPI, "nav_ssp", "main", INJECTED | DROPPED | NOTE, word),  # main never got it
        Record(5_000, UART, "vision", "laptop", 0, (0x41, 115200, 3)),
        Record(5_400, UART, "vision", "main", INJECTED | NOTE, (0x43, 115200, 3)),  # framed later: wiring
    ]
    path = tmp_path / "c.rbcap"
    with CaptureWriter(path, WIRED) as w:
        w.write_many(recs)
    lines = list(show_lines(path))
    assert lines[1].split()[:4] == ["0.000001000", "nav_ssp", "nav", "spi"]
    assert lines[1].endswith("note for main  [injected,dropped]")
    assert lines[3].split()[2] == "laptop" and lines[3].endswith("note for main  [injected]")
    objs = [json.loads(x) for x in show_lines(path, as_json=True)]
    assert [(o["src"], o.get("note_for")) for o in objs] == [
        ("nav", None), ("nav", "main"), ("laptop", None), ("laptop", "main")]
    assert objs[1]["flags"] == ["injected", "dropped", "note"]


def test_a_word_the_slave_had_not_loaded_says_so_after_its_miso(tmp_path):
    """UNLOADED: the slave loaded nothing, MISO repeats its last word; the MOSI word is as fresh as any."""
    path = tmp_path / "c.rbcap"
    with CaptureWriter(path, HEADER) as w:
        w.write(Record(1_000, SPI, "nav_ssp", "nav", UNLOADED, (0xA55A, 0, "main", 16, 0)))
    (line,) = show_lines(path)
    assert "mosi 0xa55a miso 0x0000 (not loaded) slave main" in line and "stale" not in line


def test_the_masters_clock_record_names_its_rate_and_a_slaves_format_its_slave(tmp_path):
    path = tmp_path / "c.rbcap"
    with CaptureWriter(path, HEADER) as w:
        w.write(Record(1_000, SPI, "nav_ssp", "nav", CFG, (2_764_800.0, 0, "", 16, 0)))
        w.write(Record(2_000, SPI, "nav_ssp", "main", CFG, (0, 0, "main", 16, 0)))
    master, slave = show_lines(path)
    assert master.endswith("cfg 2764800 Hz 16 bit mode 0")
    assert slave.endswith("cfg 16 bit mode 0 slave main")


FAILURE = {"reason": "board_failure", "t_ns": 6_000_000, "board": "nav", "fault_t_ns": 5_250_000,
           "cause": "ZeroDivisionError: division by zero", "kind": "firmware"}


def _with_end(path, end):
    with CaptureWriter(path, HEADER) as w:
        w.write_many(traffic())
        w.close(end)
    return path


def test_the_last_line_says_why_the_capture_ends_and_when(tmp_path):
    path = _with_end(tmp_path / "c.rbcap", FAILURE)
    n = len(traffic())
    last = list(show_lines(path))[-1]
    assert last == (f'0.006000000  end of capture: board_failure, {n} records; board="nav" '
                    f'cause="ZeroDivisionError: division by zero" fault_t_ns=5250000 kind="firmware"')
    assert list(show_lines(path, link="rs485"))[-1] == last  # it is the capture's, whatever the link
    objs = [json.loads(line) for line in show_lines(path, as_json=True)]
    assert len(objs) == n + 1 and objs[-1] == {"t_ns": 6_000_000, "kind": "end", "flags": [],
                                                "end": {**FAILURE, "records": n}}
    assert all(o["kind"] != "end" for o in objs[:-1])
    complete = _with_end(tmp_path / "d.rbcap", {"reason": "complete", "t_ns": 10_000_000})
    assert list(show_lines(complete))[-1] == f"0.010000000  end of capture: complete, {n} records"


def test_a_capture_without_an_end_record_has_no_end_line(tmp_path):
    path = _with_end(tmp_path / "c.rbcap", None)  # as an older capture, or one whose writer was killed
    lines = list(show_lines(path))
    assert "end of capture" not in lines[-1] and len([x for x in lines if not x.startswith("    = ")]) == len(traffic())
    assert all(json.loads(line)["kind"] != "end" for line in show_lines(path, as_json=True))
    early = _with_end(tmp_path / "e.rbcap", {"reason": "error"})  # the run never started: no time reached
    assert list(show_lines(early))[-1] == f"end of capture: error, {len(traffic())} records"
    assert json.loads(list(show_lines(early, as_json=True))[-1])["t_ns"] is None


@pytest.mark.parametrize("wiring", [None, {"links": None}, {"links": [0, "x"]},
                                    {"links": [{"name": "u", "kind": "uart", "ends": [0, 1]}]},
                                    {"links": [{"name": "s", "kind": "spi", "master": 0}]}])
def test_a_damaged_wiring_leaves_notes_as_recorded_without_a_traceback(wiring):
    from robocon.bus.show import Drivers

    note = Record(5_400, UART, "vision", "main", INJECTED | NOTE, (0x43, 115200, 3))
    assert Drivers({"wiring": wiring}).listed(note)[0] == note

"""The capture file: exact round trip, deterministic bytes, streaming, damage reports."""

import math
import os
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robocon.bus import capture
from robocon.bus.capture import BLOCK_BYTES, CaptureError, CaptureReader, CaptureWriter
from robocon.bus.records import (
    CFG,
    FLAG_NAMES,
    LOAD,
    RS485,
    SENSOR,
    SPI,
    UART,
    WIRE,
    Record,
)

HEADER = {
    "seed": 7,
    "config": {"quantum_ns": 1_000_000, "faults": []},
    "wiring": {"links": [{"name": "nav_ssp", "kind": "spi", "hz": 5_529_600}]},
    "firmware": {"main": "ab" * 32, "nav": "cd" * 32},
    "quantum_ns": 1_000_000,
    "links": ["rs485", "vision", "nav_ssp", "data_ready"],
    "nodes": ["main", "nav", "gyro", "mech", "laptop"],
    "sensors": ["gyro_ain", "encoders"],
}

ALL_FLAGS = sum(FLAG_NAMES)


def every_kind() -> list[Record]:
    return [
        Record(10, UART, "vision", "laptop", 0, (0xFF, 115200, 0x03)),
        Record(11, UART, "vision", "main", CFG, (0, 115200, 0x1B)),
        Record(12, RS485, "rs485", "main", ALL_FLAGS, (0x1FF, 9600, 0x07)),
        Record(13, SPI, "nav_ssp", "nav", 0, (0xA55A, 0x0000, "main", 16, 0)),
        Record(14, SPI, "nav_ssp", "gyro", LOAD, (0, 0x5AA5, "gyro", 16, 3)),
        Record(15, WIRE, "data_ready", "nav", 0, (1, "")),
        Record(16, WIRE, "rs485", "mech", 0, (0, "de")),
        Record(17, SENSOR, "gyro_ain", "gyro", 0, ("gyro_ain", (0.1, -3, True, math.inf))),
        Record(18, SENSOR, "encoders", "nav", 0, ("encoders", [1, 2, 3])),
        # names the header never listed must still come back
        Record(19, WIRE, "new_wire", "new_node", 0, (1, "ssel_encoder")),
        Record(20, SENSOR, "fibre", "main", 0, ("fibre", ())),
        # payloads outside the fixed layouts go through the tagged form
        Record(21, UART, "vision", "main", CFG, (None, 115200, 3)),
        Record(22, SENSOR, "camera", "laptop", 0, ("camera", ("frame", 2**70, None, b"\x00\x01"))),
        Record(23, SPI, "nav_ssp", "nav", 0, (0x1FFFF, 0, "main", 17, 0)),
        Record(2**62, WIRE, "data_ready", "nav", 0, (0, "")),
    ]


def write(path, recs, header=HEADER, **kw):
    with CaptureWriter(path, header, **kw) as w:
        w.write_many(recs)


@pytest.mark.parametrize("compress", [True, False])
def test_every_kind_and_flag_round_trips_exactly(tmp_path, compress):
    recs = every_kind()
    path = tmp_path / "c.rbcap"
    write(path, recs, compress=compress)
    back = list(CaptureReader(path))
    assert back == recs
    # equality of 1 and 1.0 would hide a type change: ints stay ints, floats stay floats
    for a, b in zip(back, recs):
        assert [type(x) for x in a.payload] == [type(x) for x in b.payload]
        if a.kind == SENSOR and isinstance(a.payload[1], (tuple, list)):
            assert type(a.payload[1]) is type(b.payload[1])
            assert [type(v) for v in a.payload[1]] == [type(v) for v in b.payload[1]]


def test_header_holds_caller_fields_and_format_version(tmp_path):
    path = tmp_path / "c.rbcap"
    write(path, [])
    r = CaptureReader(path)
    assert r.header["format_version"] == capture.FORMAT_VERSION
    for key, value in HEADER.items():
        assert r.header[key] == value
    assert list(r) == []


def test_nan_sensor_values_are_bit_exact(tmp_path):
    nan = struct.unpack("<d", b"\x01\x00\x00\x00\x00\x00\xf8\x7f")[0]
    path = tmp_path / "c.rbcap"
    write(path, [Record(1, SENSOR, "gyro_ain", "gyro", 0, ("gyro_ain", (nan, -0.0)))])
    (rec,) = CaptureReader(path)
    assert struct.pack("<dd", *rec.payload[1]) == struct.pack("<dd", nan, -0.0)


names = st.text(min_size=0, max_size=12)
u16 = st.integers(0, 0xFFFF)
flags = st.integers(0, 0xFFFF)
times = st.integers(0, 2**63 - 1)
serial_rec = st.builds(
    Record, times, st.sampled_from([UART, RS485]), names, names, flags,
    st.tuples(u16, st.integers(0, 2**32 - 1), st.integers(0, 255)),
)
spi_rec = st.builds(
    Record, times, st.just(SPI), names, names, flags,
    st.tuples(u16, u16, names, st.integers(1, 32), st.integers(0, 3)),
)
wire_rec = st.builds(Record, times, st.just(WIRE), names, names, flags, st.tuples(st.integers(0, 1), names))
value = st.one_of(st.integers(-(2**63), 2**63 - 1), st.floats(allow_nan=False), st.booleans(), st.integers())
sensor_rec = st.builds(
    Record, times, st.just(SENSOR), names, names, flags,
    st.tuples(names, st.one_of(st.tuples(value, value), st.lists(value, max_size=6))),
)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.one_of(serial_rec, spi_rec, wire_rec, sensor_rec), max_size=40))
def test_random_records_round_trip(tmp_path_factory, recs):
    path = tmp_path_factory.mktemp("h") / "c.rbcap"
    write(path, recs)
    assert list(CaptureReader(path)) == recs


def test_same_input_gives_identical_bytes(tmp_path):
    recs = every_kind() * 50
    a, b = tmp_path / "a.rbcap", tmp_path / "b.rbcap"
    write(a, recs)
    # a header dict built in another key order must not change the bytes
    write(b, recs, header=dict(reversed(list(HEADER.items()))))
    assert a.read_bytes() == b.read_bytes()


def nav_traffic(n):
    for i in range(n):
        yield Record(i * 3_000, SPI, "nav_ssp", "nav", 0, (i & 0xFFFF, (i * 7) & 0xFFFF, "main", 16, 0))


def test_writer_streams_in_bounded_blocks(tmp_path):
    path = tmp_path / "long.rbcap"
    largest = 0
    with CaptureWriter(path, HEADER) as w:
        for rec in nav_traffic(200_000):
            w.write(rec)
            largest = max(largest, w.buffered_bytes)
        flushed_before_close = w.records_written
    assert largest < BLOCK_BYTES
    assert flushed_before_close > 190_000  # the blocks reached the file as it ran
    n = 0
    for n, rec in enumerate(CaptureReader(path), 1):
        pass
    assert n == 200_000 and rec.t_ns == 199_999 * 3_000


def block_offsets(path):
    data = open(path, "rb").read()
    pos = struct.unpack_from("<5sHI", data)[2] + 11
    offsets = []
    while pos < len(data):
        offsets.append(pos)
        pos += 17 + struct.unpack_from("<4sBIII", data, pos)[2]
    return offsets


def test_truncated_file_yields_intact_prefix_then_names_offset(tmp_path):
    path = tmp_path / "c.rbcap"
    recs = list(nav_traffic(12_000))
    write(path, recs)
    offsets = block_offsets(path)
    assert len(offsets) >= 3
    cut = offsets[2] + 40  # inside the third block's payload
    with open(path, "r+b") as f:
        f.truncate(cut)
    got = []
    with pytest.raises(CaptureError) as err:
        for rec in CaptureReader(path):
            got.append(rec)
    assert got == recs[: len(got)] and len(got) > 0
    assert err.value.offset == offsets[2]
    assert "truncated block" in str(err.value) and str(offsets[2]) in str(err.value)


def test_flipped_byte_is_a_crc_error_at_its_block(tmp_path):
    path = tmp_path / "c.rbcap"
    write(path, list(nav_traffic(12_000)))
    offsets = block_offsets(path)
    data = bytearray(path.read_bytes())
    data[offsets[1] + 17 + 100] ^= 0x10
    path.write_bytes(bytes(data))
    reader = CaptureReader(path)
    it = iter(reader)
    with pytest.raises(CaptureError) as err:
        for _ in it:
            pass
    assert err.value.offset == offsets[1]
    assert "CRC mismatch" in str(err.value)
    assert isinstance(err.value, ValueError)


def test_truncated_block_header_and_bad_block_magic(tmp_path):
    path = tmp_path / "c.rbcap"
    write(path, list(nav_traffic(5_000)))
    offsets = block_offsets(path)
    data = path.read_bytes()
    path.write_bytes(data[: offsets[1] + 5])
    with pytest.raises(CaptureError, match="truncated block header") as err:
        list(CaptureReader(path))
    assert err.value.offset == offsets[1]
    bad = bytearray(data)
    bad[offsets[1]] = ord("X")
    path.write_bytes(bytes(bad))
    with pytest.raises(CaptureError, match="bad block magic") as err:
        list(CaptureReader(path))
    assert err.value.offset == offsets[1]


def test_not_a_capture_fails_at_offset_zero(tmp_path):
    path = tmp_path / "notes.txt"
    path.write_text("hello, this is not a capture\n")
    with pytest.raises(CaptureError, match="not a robocon capture") as err:
        CaptureReader(path)
    assert err.value.offset == 0
    empty = tmp_path / "empty"
    empty.write_bytes(b"")
    with pytest.raises(CaptureError) as err:
        CaptureReader(empty)
    assert err.value.offset == 0


def test_unsupported_version_and_bad_header_json(tmp_path):
    path = tmp_path / "c.rbcap"
    write(path, [])
    data = bytearray(path.read_bytes())
    data[5:7] = struct.pack("<H", 99)
    path.write_bytes(bytes(data))
    with pytest.raises(CaptureError, match="unsupported format version 99") as err:
        CaptureReader(path)
    assert err.value.offset == 5
    data[5:7] = struct.pack("<H", 1)
    data[11] = ord("[") if data[11] != ord("[") else ord("x")
    data[12] = ord("}")
    path.write_bytes(bytes(data))
    with pytest.raises(CaptureError, match="bad header JSON") as err:
        CaptureReader(path)
    assert err.value.offset == 11


def test_explicit_flush_puts_records_on_disk(tmp_path):
    path = tmp_path / "c.rbcap"
    w = CaptureWriter(path, HEADER)
    w.write_many(every_kind())
    w.flush()
    assert list(CaptureReader(path)) == every_kind()
    flushed = os.path.getsize(path)
    w.close()
    # a close right after a flush adds nothing (no empty block): the flushed file was complete
    assert os.path.getsize(path) == flushed > 0

"""The vision laptop stepped in the board harness (vision/program.py), and the main board reading
its packets (mcu_main/firmware.py, vision mode): webcam frame -> program -> COM1 -> UART0 -> result."""

from math import hypot

import pytest

from robocon.bus.records import CFG, UART
from robocon.chips.eeepc import CPU_HZ
from robocon.chips.lpc213x.uart import LSR_OE
from robocon.field.world import World
from robocon.protocols import vision
from robocon.reproduce import experiments as exps
from robocon.sim.harness import BoardHarness
from robocon.units import MS, S
from robocon.vision import cost
from robocon.vision.program import OPTIONS

CONFIG = {"others": {}}  # no other robots: the block alone on the floor ahead
POSE = (2000.0, -3000.0, 0.0)  # clear floor ahead in our half
AHEAD, LEFT = 1000.0, 100.0  # the block, in robot coordinates
FRAME_T = 40 * MS
#: the single loop's compute a frame: the calibration makes it Table 7.2's 24.7 s / 150 frames
SINGLE_LOOP_NS = exps.thesis()["table-7.2"]["rows"][0]["s_150_frames"] / 150 * S
#: a frame copied (cvCopy): 3 cycles a pixel of 320 x 240 (docs/VISION.md's table) at the calibrated
#: 9.44 model cycles a core cycle, 900 MHz: 230 400 x 9.44 / 0.9 GHz = 2.42 ms
COPY_NS = 2.42 * MS


def _scene(ahead=AHEAD, left=LEFT):
    world = World(CONFIG, seed=0)
    parked = {name: (200.0 + 250.0 * i, 4600.0, None) for i, name in enumerate(world.block_positions())}
    world.pose({"robot": POSE}, {**parked, "white_own_1": (POSE[0] + ahead, POSE[1] + left, None)})
    return world.scene()


def _packets(data: bytes) -> list:
    parser = vision.Parser()
    out = []
    for b in data:
        p = parser.feed(b)
        if p is not None:
            out.append(p)
    return out


def _laptop(architecture: str) -> BoardHarness:
    h = BoardHarness("vision", world_config=CONFIG, quantum_us=1000, rom={"build": {"architecture": architecture}})
    h.sample("camera", _scene(), FRAME_T)
    h.run_until(400 * MS)
    return h


@pytest.mark.parametrize("architecture", ["single", "multi"])
def test_a_frame_injected_on_the_webcam_comes_out_as_a_result_packet(architecture):
    laptop = _laptop(architecture)
    packets = _packets(laptop.sent_bytes("vision"))
    assert len(packets) == 1 and packets[0][0] == vision.TYPE_RESULT  # one frame, one packet
    result = vision.parse_result(packets[0][1])
    bx, by = result["block"]
    assert hypot(bx - AHEAD, by - LEFT) <= 50  # the thesis's 5 cm (7.2.1)
    assert result["lines"] >= 1  # the field's lines ahead of the start of our half


@pytest.mark.parametrize("architecture", ["single", "multi"])
def test_the_packet_leaves_when_the_program_has_paid_for_the_frame(architecture):
    laptop = _laptop(architecture)
    first = min(r.t_ns for r in laptop.sent("vision", kind=UART) if not r.flags & CFG)
    # the grab ends at the frame (the program was waiting for it), then the single loop's
    # compute; the threads also pay the two helpers' copies of the frame (the cost table's)
    copies = 0 if architecture == "single" else 2 * COPY_NS
    assert SINGLE_LOOP_NS + copies <= first - FRAME_T <= SINGLE_LOOP_NS + copies + 1 * MS


def test_no_frame_no_packet():
    h = BoardHarness("vision", world_config=CONFIG, quantum_us=1000)
    h.run_until(400 * MS)
    assert h.sent_bytes("vision") == b"" and h.firmware.grabbed == 0


def test_the_cost_scale_is_calibrated_on_table_7_2s_single_thread_alone():
    row = exps.thesis()["table-7.2"]["rows"][0]
    assert row["architecture"] == "single"
    scale = cost.calibrated_scale(row["s_150_frames"], 150, CPU_HZ)
    assert OPTIONS.settings["cost_scale"].default == pytest.approx(scale, abs=5e-4)
    # the table docs/VISION.md describes: 15.7 million model cycles a pass, AvoidCollison 64 %
    c = cost.step_cycles()
    assert round(cost.single_loop_cycles() / 1e6, 1) == 15.7
    assert round(c["AvoidCollison"] / cost.single_loop_cycles(), 2) == 0.64


def test_each_frame_its_own_packet_and_the_main_board_keeps_the_newest():
    # the whole chain: two scenes (the block moved) -> drawn -> the single loop -> COM1's bytes ->
    # the main board's UART0 and parser, which must hold the second frame's block
    laptop = BoardHarness("vision", world_config=CONFIG, quantum_us=1000)
    second = (1400.0, -250.0)
    laptop.sample("camera", _scene(), FRAME_T)
    laptop.sample("camera", _scene(*second), 250 * MS)  # the loop is done with the first by 205 ms
    laptop.run_until(600 * MS)
    data = laptop.sent_bytes("vision")
    blocks = [vision.parse_result(payload)["block"] for _type, payload in _packets(data)]
    assert len(blocks) == 2
    assert hypot(blocks[0][0] - AHEAD, blocks[0][1] - LEFT) <= 50
    assert hypot(blocks[1][0] - second[0], blocks[1][1] - second[1]) <= 50
    main = _main("on")
    main.send_serial("vision", "vision", data)
    main.run_for(10 * MS)
    assert main.firmware.vision_packets == 2 and main.firmware.vision["block"] == blocks[1]


# -- the main board's side --------------------------------------------------------------
RESULT = vision.result_payload((812, -9), 3, [(1500, 200)])


def _main(mode: str):
    h = BoardHarness("main", rom={"build": {"vision_mode": mode}}, quantum_us=100)
    h.run_for(30 * MS)  # past its start-up and the mechanism board's status query
    return h


def test_the_main_board_takes_the_packets_in_vision_mode():
    h = _main("on")
    h.send_serial("vision", "vision", vision.encode(vision.TYPE_RESULT, RESULT))
    h.run_for(5 * MS)
    fw = h.firmware
    assert fw.vision == {"block": (812, -9), "lines": 3, "obstacles": [(1500, 200)]}
    assert fw.vision_packets == 1 and fw.vision_dropped == 0


def test_outside_vision_mode_the_characters_are_dropped_and_the_uart_never_overruns():
    h = _main("off")
    # 20 obstacles: 87 characters, more than the 16-byte FIFO holds
    packet = vision.encode(vision.TYPE_RESULT, vision.result_payload(None, 0, [(1000 + i, i) for i in range(20)]))
    h.send_serial("vision", "vision", packet)
    h.run_for(10 * MS)
    fw = h.firmware
    assert fw.vision is None and fw.vision_packets == 0
    assert fw.vision_dropped == len(packet)  # every character taken out of the FIFO
    assert not h.regs.U0LSR & LSR_OE  # the UART itself saw no overrun


def test_a_longest_packet_back_to_back_does_not_overrun_the_16_byte_fifo():
    # 62 obstacles: 255 payload bytes, 22 ms on the line, more than one 20 ms control period
    many = [(1000 + i, -i) for i in range(vision.MAX_OBSTACLES)]
    h = _main("on")
    h.send_serial("vision", "vision", vision.encode(vision.TYPE_RESULT, vision.result_payload(None, 0, many)))
    h.run_for(30 * MS)
    fw = h.firmware
    assert fw.vision_packets == 1 and fw.vision["obstacles"] == many
    assert fw.vision_overruns == 0 and not h.regs.U0LSR & LSR_OE

"""The vision laptop's program (thesis 7.3): its threads, the webcam and the serial port.

Two architectures, as 7.3 printed them (``vision.architecture``):

- ``single`` (7.3.2): the main thread loops ``Localize(); SearchBox(); AvoidCollison();``
  on each frame it takes; ``ProcessCom`` polls the serial port at
  ``SetThreadPriority(vision.serial_priority)``.
- ``multi`` (7.3.1): ``ProcessSearchBox`` takes each frame and hands it to
  ``ProcessAvoidCollision`` and ``ProcessLocalize``, which copy it and search it while it
  searches for the block; it takes the next frame once both are done, so that a frame's
  three results go out together. Priorities as the code passes them: 2, 0, 0 and
  ``vision.serial_priority`` (-1).

Either way one RESULT packet (protocols/vision.py) goes out for each frame, as soon as
its results are there: ``ProcessCom`` loops on a non-blocking ``ReadAdrPort`` and writes
the newest result when there is one it has not sent (3.6.3: the laptop sends continuously;
the main board reads the packets only in vision mode). It sends nothing else, and no
query is answered: the main board knows the laptop is alive from the packets.

Frames: ``cvQueryFrame`` waits for a frame the webcam finishes after the call (a grab:
Video for Windows' ``capGrabFrameNoStop``, Video4Linux's ``read``), then copies it out. The
searches run for real on the host at that virtual time (OpenCV on the rendered frame);
their virtual cost comes from ``cost.py``, and the results are posted when that time has
passed on the laptop's one core, shared by the threads under ``chips/eeepc_os.py``.
"""

import cv2

from robocon.chips.eeepc import CPU_HZ, UART_CLOCK_HZ
from robocon.chips.eeepc_os import Os, Spin
from robocon.protocols import vision
from robocon.settings import Section, at_least
from robocon.units import MS, US
from robocon.vision import avoid, calibration, localize, searchbox
from robocon.vision.cost import Costs

COM1_DIVISOR = UART_CLOCK_HZ // (16 * vision.BAUD)  # 1.8432 MHz / (16 * 115200) = 1
LSR_DR = 0x01

OPTIONS = Section("", {
    "architecture": ("single", "", "7.3: the single loop (7.3.2, faster in Table 7.2 and ours by default) or the "
                                   "multithreaded program (7.3.1)", ("single", "multi")),
    "serial_priority": (-1, "THREAD_PRIORITY_*", "7.3.1/7.3.2: SetThreadPriority(-1) for ProcessCom, as the code passes "
                                                 "it (BELOW_NORMAL; its comment says LOWEST); 0 = NORMAL, Table 7.1's "
                                                 "slow row; above NORMAL a busy poller would starve the workers "
                                                 "(chips/eeepc_os.py models no anti-starvation lift)", (-2, -1, 0)),
    "quantum_ms": (60.0, "ms", "Windows XP's quantum on a uniprocessor, 2 clock ticks of 10 ms, tripled for the "
                               "foreground process (XP's default 'Programs' setting; the measured program was an MFC "
                               "dialog in front): Windows Internals, 4th ed., ch. 6", at_least(1.0)),
    "switch_us": (5.0, "us", "assumed: a thread switch on a 900 MHz Pentium-M-class core, registers and the "
                             "kernel's bookkeeping", at_least(0.0)),
    "cost_scale": (9.4407, "", "calibrated: Table 7.2's single thread, 150 frames in 24.7 s, from the model cycles "
                               "of vision/cost.py (robocon reproduce table-7.2 shows the rest follow)", at_least(0.001)),
})

PRIORITY_SEARCHBOX, PRIORITY_AVOID, PRIORITY_LOCALIZE = 2, 0, 0  # 7.3.1's SetThreadPriority values
PRIORITY_MAIN = 0  # the single loop runs in the process's main thread, NORMAL


class VisionProgram:
    OPTIONS = OPTIONS
    def __init__(self, chip, rom=None):
        rom = rom or {}
        self.build = build = OPTIONS.resolve(rom.get("build"))
        self.chip = chip
        self.r = chip.regs
        self.mcu = chip.mcu
        self.cam = chip.webcam
        self.os = Os(chip.mcu, round(build["quantum_ms"] * MS), round(build["switch_us"] * US))
        self.cost = Costs(build["cost_scale"], CPU_HZ).ns
        self.table = calibration.load()
        self.frames = 0  # frames whose three results are posted
        self.packets = 0  # RESULT packets handed to the serial driver
        self.grabbed = 0
        self.result = None  # (frame number, block, lines, obstacles) of the newest frame done
        self.done_ns = []  # virtual time each frame's results were posted
        # multithreaded: (frame number, frame, its target mask) handed to the helper threads,
        # the frame number each helper has finished, and what they found
        self._shared = None
        self._helpers_done = {}
        self._lines, self._obstacles = 0, []

    # -- the serial port (7.3.3's Linux port functions) -------------------------
    def OpenAdrPort(self):
        """115200 8N1, FIFOs on."""
        r = self.r
        r.LCR = 0x83
        r.DLL = COM1_DIVISOR
        r.DLM = 0
        r.LCR = 0x03
        r.FCR = 0x07

    def ReadAdrPort(self):
        """Non-blocking read: whatever came in is dropped (the main board sends nothing we read)."""
        r = self.r
        while r.LSR & LSR_DR:
            _ = r.RBR
        yield self.cost["ReadAdrPort"]

    def WriteAdrPort(self, data: bytes):
        self.os.WriteFile(data)
        yield self.cost["WriteAdrPort"]

    # -- frames -------------------------------------------------------------------
    def InitializeCapture(self):
        """The webcam's capture is opened: frames from now on. OpenCV runs its routines on the
        calling thread (``cvSetNumThreads``): the Celeron M has one core, and in a match the
        host's cores are the other boards'."""
        cv2.setNumThreads(0)
        self.cam.on_frame = self.os.notify

    def cvQueryFrame(self):
        """Wait for the next frame the webcam finishes, copy it out: the BGR frame."""
        asked = self.mcu.now
        yield lambda: self.cam.frame_t > asked
        self.grabbed += 1
        frame = self.cam.retrieve()
        yield self.cost["cvQueryFrame"]
        return frame

    def _post(self, n: int, block, lines: int, obstacles) -> None:
        self.result = (n, block, lines, obstacles)
        self.frames += 1
        self.done_ns.append(self.mcu.now)

    # -- the searches, each charged its cost -------------------------------------
    def _searchbox(self, frame, mask):
        block = searchbox.SearchBox(frame, self.table, mask=mask)
        yield self.cost["SearchBox"]
        return block

    def _localize(self, frame, mask):
        lines = localize.Localize(frame, self.table, mask=mask)
        yield self.cost["Localize"]
        return lines

    def _avoid(self, frame):
        found = avoid.AvoidCollison(frame, self.table)
        yield self.cost["AvoidCollison"]
        return [(o["x_mm"], o["y_mm"]) for o in found]

    # -- 7.3.2: the single loop ---------------------------------------------------
    def SingleLoop(self):
        while True:
            frame = yield from self.cvQueryFrame()
            n = self.grabbed
            mask = searchbox.TargetMask(frame)  # the host shares it; each search is charged its own
            lines = yield from self._localize(frame, mask)
            block = yield from self._searchbox(frame, mask)
            obstacles = yield from self._avoid(frame)
            self._post(n, block, lines, obstacles)

    # -- 7.3.1: the threads -----------------------------------------------------------
    def ProcessSearchBox(self):
        while True:
            frame = yield from self.cvQueryFrame()
            n = self.grabbed
            mask = searchbox.TargetMask(frame)
            self._shared = (n, frame, mask)
            block = yield from self._searchbox(frame, mask)
            yield lambda: self._helpers_done.get("avoid") == n and self._helpers_done.get("localize") == n
            self._post(n, block, self._lines, self._obstacles)

    def _helper(self, name: str):
        done = 0
        while True:
            yield lambda: self._shared is not None and self._shared[0] > done
            n, frame, mask = self._shared
            yield self.cost["cvCopy"]  # its own copy: the frame is the capture's, the next grab overwrites it
            if name == "avoid":
                self._obstacles = yield from self._avoid(frame)
            else:
                self._lines = yield from self._localize(frame, mask)
            done = n
            self._helpers_done[name] = n

    def ProcessCom(self):
        sent = 0
        while True:
            yield from self.ReadAdrPort()
            if self.result is not None and self.result[0] > sent:
                n, block, lines, obstacles = self.result
                block_mm = None if block is None else (round(block[0]), round(block[1]))
                obstacles_mm = [(round(x), round(y)) for x, y in obstacles][:vision.MAX_OBSTACLES]
                yield from self.WriteAdrPort(vision.encode(vision.TYPE_RESULT,
                                                           vision.result_payload(block_mm, lines, obstacles_mm)))
                self.packets += 1
                sent = n
                continue
            yield Spin(lambda: self.result is not None and self.result[0] > sent)

    # -- start --------------------------------------------------------------------
    def main(self):
        self.OpenAdrPort()
        self.os.attach_serial(self.chip)
        self.InitializeCapture()
        os_ = self.os
        if self.build["architecture"] == "single":
            os_.CreateThread("main", self.SingleLoop(), PRIORITY_MAIN)
        else:
            os_.CreateThread("ProcessSearchBox", self.ProcessSearchBox(), PRIORITY_SEARCHBOX)
            os_.CreateThread("ProcessAvoidCollision", self._helper("avoid"), PRIORITY_AVOID)
            os_.CreateThread("ProcessLocalize", self._helper("localize"), PRIORITY_LOCALIZE)
        os_.CreateThread("ProcessCom", self.ProcessCom(), self.build["serial_priority"])
        yield from os_.run()

    def report(self) -> dict:
        return {"architecture": self.build["architecture"], "frames": self.frames, "grabbed": self.grabbed,
                "packets": self.packets, "webcam_frames": self.cam.frames,
                "last": None if self.result is None else {
                    "block": list(self.result[1]) if self.result[1] is not None else None,
                    "lines": self.result[2], "obstacles": [list(o) for o in self.result[3]]},
                "os": self.os.report()}

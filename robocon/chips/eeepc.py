"""The vision laptop (ASUS Eee PC, Celeron-M 900 MHz, thesis 2.3.2) as a "chip".

The vision program needs the virtual clock, its serial port and its webcam:

- COM1, a 16550 UART on port ``"COM1"`` (same payloads as the LPC UARTs). The UART
  clock is the PC's 1.8432 MHz, so 115200 baud is divisor 1. Registers have the
  16550 names without prefix (``RBR``, ``THR``, ``DLL``, ``DLM``, ``IER``, ``IIR``,
  ``FCR``, ``LCR``, ``MCR``, ``LSR``, ``MSR``, ``SCR``). Its interrupt line, IRQ4, goes to
  the operating system's serial driver (``pic.handler``, run as an event at the time the
  line rises: the driver refills the transmit FIFO, chips/eeepc_os.py).
- The webcam (``Webcam``), on port ``"camera"``: each frame the world's camera model
  takes arrives there at its virtual time; the capture driver keeps the newest, and a
  program takes it with ``cvQueryFrame`` (vision/program.py).

``CPU_HZ`` is the core's clock, for turning a computation's cycle count into virtual
time (vision/cost.py); the threads share the core under ``chips/eeepc_os.py``.
"""

from robocon.chips.core import FirmwareFault, Mcu
from robocon.chips.lpc213x.uart import Uart
from robocon.chips.registers import build_register_file

UART_CLOCK_HZ = 1_843_200
CPU_HZ = 900_000_000
COM1_IRQ = 4
#: the sensor inputs the chip has of its own (the webcam's USB port, not a pin of the wiring)
SENSOR_PORTS = ("camera",)
PORTS = ("COM1", *SENSOR_PORTS)


class _Pic:
    """The PC's interrupt controller as far as COM1 needs it: a rising request line
    runs ``handler`` (the OS's serial driver) as an event at that time.

    It is not the core's interrupt controller (``mcu.vic`` stays None and nothing raises
    ``irq_pending``): the OS's drivers run outside the program's threads.
    """

    __slots__ = ("line", "handler", "_mcu")

    def __init__(self, mcu: Mcu):
        self.line = 0
        self.handler = None
        self._mcu = mcu

    def set_line(self, bit: int) -> None:
        rising = not self.line & bit
        self.line |= bit
        if rising and self.handler is not None:
            self._mcu.at(self._mcu.now, self._run)

    def clear_line(self, bit: int) -> None:
        self.line &= ~bit

    def _run(self, _arg) -> None:
        if self.line:
            self.handler()


class Webcam:
    """The laptop's webcam and its capture driver (thesis 3.6.2, 7.2.1).

    A frame arrives on port ``camera`` when the sensor finishes it (the world's camera
    samples, at world.camera.fps) as a description of what it shows; the driver keeps
    the newest (``frame_t``, ``frames``). ``retrieve()`` gives its pixels, a BGR
    (240, 320, 3) array, drawn by ``render(t_ns, scene)``: the board host attaches the
    camera model there (sim/host.py), so that a frame nobody takes is never drawn.
    ``on_frame`` (the OS) is told of each arrival.
    """

    def __init__(self, mcu: Mcu):
        self.mcu = mcu
        self.frame_t = -1  # virtual time the newest frame was finished; -1: none yet
        self.frames = 0
        self.scene = None
        self.render = None
        self.on_frame = None
        mcu.add_port(SENSOR_PORTS[0], self._arrive)

    def _arrive(self, scene) -> None:
        self.frame_t = self.mcu.now
        self.frames += 1
        self.scene = scene
        if self.on_frame is not None:
            self.on_frame()

    def retrieve(self):
        if self.render is None:
            raise FirmwareFault(f"{self.mcu.name}: the webcam has no camera model attached")
        if self.scene is None:
            raise FirmwareFault(f"{self.mcu.name}: no webcam frame has arrived")
        return self.render(self.frame_t, self.scene)


class EeePc:
    SENSOR_PORTS = SENSOR_PORTS

    def __init__(self, name: str = "vision"):
        self.name = name
        self.mcu = Mcu(name)
        self.pic = _Pic(self.mcu)
        self.com1 = Uart(self.mcu, self.pic, COM1_IRQ, UART_CLOCK_HZ, "COM1", "")
        self.webcam = Webcam(self.mcu)
        self.regs = build_register_file(
            f"EeePc_{name}", [self.com1.registers(), self.com1.modem_registers()]
        )

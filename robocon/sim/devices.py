"""Hub-side devices: the two drive-motor control boxes and our robot's mechanism.

The mechanism (field/mechanism.py) is moved by the mechanism board's outputs: its ports
"LIFT", "FLIP" and "GRIP" take PWM levels (``(duty, period_ns)``, the ATmega128's OC1A-C)
and "LIFT_DIR" a wire's level (PB4); each change goes to the world as it comes
(``World.set_mechanism``). Its switches go the other way as sensor samples.

A box is a commercial controller with a serial port and a PWM input (thesis 5.3:
serial speed commands first, PWM later). Its serial side is a 16C550 with a driver
enable (port "DE"); its PWM input measures the duty of the line on port "PWM". Its
program hands the world (field/motor_box.py) a speed set-point. What it speaks on the
serial port is the wiring's ``protocol`` (sim/wiring.py MOTOR_BOX_PROTOCOLS):

- ``"motor_box"`` (the default wiring): the nav board's line at 9600 8N1, eight ASCII
  characters a command (protocols/motor_box.py), addressed by a digit; the box never
  answers. A command costs 8.33 ms of line time, physically, at any quantum.
- ``"rs485"`` (robocon/sim/wiring_main_drives.toml, the other reading): the main
  board's RS-485 bus at 115200, protocols/rs485.py frames; the box acknowledges each
  command after a processing delay, the setting ``wiring.motor_box.reply_delay_us``,
  chosen so that a command and its acknowledgement cost 8 ms at the default 1 ms
  quantum (1.04 ms of characters, two quanta, 4.96 ms; docs/FIDELITY.md): that 8 ms is
  assembled, and moves with the quantum.

PWM input: a new duty is known at the end of the first period that has it (the box
times a whole period, rising edge to rising edge), so the set-point follows a duty
change by one period; a line without edges (duty 0 or 1) is no signal and stops the
box (protocols/motor_box.speed_from_duty). Either input sets the box's speed; the last
one heard holds.
"""

from robocon.chips.core import Mcu
from robocon.chips.lpc213x.uart import LSR_DR, LSR_TEMT, LSR_THRE, Uart
from robocon.chips.lpc213x.vic import UART0, Vic
from robocon.chips.registers import build_register_file
from robocon.protocols import motor_box, rs485
from robocon.sim.host import BoardHost
from robocon.units import US

BOX_UART_CLOCK_HZ = 1_843_200  # 115200 x 16: divisor 1 for 115200, 12 for 9600
DIVISORS = {"rs485": 1, "motor_box": BOX_UART_CLOCK_HZ // (16 * motor_box.BAUD)}


class MotorBoxChip:
    """The box's serial side (one 16C550, a driver-enable output "DE") and its PWM input ("PWM")."""

    def __init__(self, name: str):
        self.mcu = Mcu(name)
        self.vic = Vic(self.mcu)
        self.uart = Uart(self.mcu, self.vic, UART0, BOX_UART_CLOCK_HZ, "UART0", "U0")
        self.regs = build_register_file(name, [self.uart.registers()])
        self.on_pwm = None
        self.mcu.add_port("PWM", self._pwm)

    def _pwm(self, payload) -> None:
        if self.on_pwm is not None:
            self.on_pwm(payload)


class MotorBoxProgram:
    def __init__(self, chip: MotorBoxChip, world, side: str, address: int, protocol: str = "rs485",
                 reply_delay_ns: int = 0):
        self.chip, self.r, self.mcu = chip, chip.regs, chip.mcu
        self.world, self.side, self.address = world, side, address
        self.protocol = protocol
        self.reply_delay_ns = reply_delay_ns
        self.commands = 0
        self.pwm_changes = 0
        self.pwm_speed = None  # the set-point the PWM input measured last
        self._parser = rs485.Parser() if protocol == "rs485" else motor_box.CommandParser()
        chip.on_pwm = self._pwm_changed

    def main(self):
        r = self.r
        divisor = DIVISORS[self.protocol]
        r.U0LCR = 0x83
        r.U0DLL = divisor & 0xFF
        r.U0DLM = divisor >> 8
        r.U0LCR = 0x03
        r.U0FCR = 0x07
        if self.protocol == "motor_box":
            yield from self.listen()
        else:
            yield from self.answer()

    # -- serial: the nav board's line (never answers) ------------------------------
    def listen(self):
        r = self.r
        while True:
            yield lambda: r.U0LSR & LSR_DR
            command = self._parser.feed(r.U0RBR)
            if command is not None and command[0] == self.address:
                self.commands += 1
                self.world.set_motor_command(self.side, self.mcu.now, command[1])

    # -- serial: the main board's RS-485 bus (the other wiring) ---------------------
    def answer(self):
        r = self.r
        while True:
            yield lambda: r.U0LSR & LSR_DR
            message = self._parser.feed(r.U0RBR)
            if message is None or message[0] != self.address:
                continue
            _addr, cmd, payload = message
            if cmd == rs485.CMD_SPEED:
                self.commands += 1
                self.world.set_motor_command(self.side, self.mcu.now, rs485.speed_from_payload(payload))
            yield self.reply_delay_ns
            yield from self.reply(cmd)

    def reply(self, cmd: int):
        r = self.r
        self.mcu.emit("DE", 1)
        for value in rs485.encode(rs485.REPLY | self.address, cmd):
            yield lambda: r.U0LSR & LSR_THRE
            r.U0THR = value
        yield lambda: r.U0LSR & LSR_TEMT
        self.mcu.emit("DE", 0)

    # -- the PWM input --------------------------------------------------------------
    def _pwm_changed(self, state) -> None:
        duty, period_ns = state
        self.mcu.at(self.mcu.now + max(int(period_ns), 0), self._pwm_measured, duty)

    def _pwm_measured(self, duty) -> None:
        self.pwm_changes += 1
        self.pwm_speed = motor_box.speed_from_duty(duty)
        self.world.set_motor_command(self.side, self.mcu.now, self.pwm_speed)

    def report(self) -> dict:
        return {"commands": self.commands, "pwm_changes": self.pwm_changes}


MECHANISM_INPUTS = ("LIFT", "LIFT_DIR", "FLIP", "GRIP")


class MechanismChip:
    """The mechanism's inputs: the lift motor's driver (PWM and direction) and the two servos."""

    def __init__(self, name: str):
        self.mcu = Mcu(name)
        self.on_input = None
        self.regs = build_register_file(name, [])
        for port in MECHANISM_INPUTS:
            self.mcu.add_port(port, lambda value, port=port: self.on_input(port, value))


class MechanismProgram:
    def __init__(self, chip: MechanismChip, world):
        self.chip, self.mcu, self.world = chip, chip.mcu, world
        self.changes = 0
        chip.on_input = self._input

    def _input(self, port: str, value) -> None:
        self.changes += 1
        self.world.set_mechanism(self.mcu.now, port, tuple(value) if isinstance(value, (list, tuple)) else value)

    def main(self):
        yield lambda: False  # no program: the inputs act as they come

    def report(self) -> dict:
        return {"input_changes": self.changes, **self.world.mechanism.state()}


def device_chip(model: str, name: str):
    return MechanismChip(name) if model == "mechanism" else MotorBoxChip(name)


class DeviceHost(BoardHost):
    """A motor box or the mechanism, hosted in the hub like a board (same ports, same records)."""

    def _pin_driver(self, pin: str):
        """The mechanism's inputs are ports, not GPIO pins: a wire's idle level goes to its port."""
        if isinstance(self.chip, MechanismChip):
            return lambda level: self.chip.on_input(pin, level)
        return super()._pin_driver(pin)

    def __init__(self, name: str, spec: dict, wiring: dict, world, settings: dict):
        """``settings``: the run's wiring settings (sim/settings.py ``Resolved.wiring``)."""
        if spec["model"] == "mechanism":
            chip = MechanismChip(name)
            self.firmware = MechanismProgram(chip, world)  # before the links: a wire's idle level is an input
            self._setup(name, chip, wiring, [])
            self.mcu.start(self.firmware.main())
            return
        self._setup(name, MotorBoxChip(name), wiring, [])
        protocol = spec.get("protocol", "rs485")
        delay = round(settings["motor_box.reply_delay_us"] * US) if protocol == "rs485" else 0
        self.firmware = MotorBoxProgram(self.chip, world, spec["side"], spec["address"], protocol, delay)
        self.mcu.start(self.firmware.main())

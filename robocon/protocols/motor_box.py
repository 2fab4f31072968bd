"""The drive motor boxes' inputs, and the main board's speed frame to the navigation board.

Thesis 5.3: "受限于行走模块的处理器对两个左右轮电机控制盒串口发送速度命令的时间限制,
由于对一个电机控制盒发送速度命令需要 8ms 的时间花费": the walking (navigation) module's
processor sent serial speed commands to the two boxes, 8 ms a command, hence the 20 ms
control period; later PWM control of the boxes cut the period to 5 ms. The command
format and the PWM scale are not in the thesis; ours (docs/FIDELITY.md, "Motor boxes"):

Serial command (the nav board's UART0 at 9600 8N1, the two boxes multi-dropped on one
RS-485 pair, addressed, never answering): eight ASCII characters

    <addr> 'V' <sign> <4 digits> CR          e.g. b"1V+0500\\r": box 1, +500 mm/s

``addr`` '1' the left box, '2' the right; the speed is the wheel rim's set-point in
mm/s, clamped to +/-9999. 8 characters x 10 bits / 9600 baud = 8.33 ms a command, so
the second box of a period gets its command 8.33 ms after the first.

PWM input (the nav board's PWM4 -> left box, PWM6 -> right box, 5 ms period): the duty
commands the box's speed loop, 50 % = stop, linear to +/- ``FULL_SCALE_MM_S`` at
100 % / 0 %. A line without edges (duty exactly 0 or 1: the output off, or held) is no
signal, and a box without a signal stops.

Speed frame (main board -> navigation board, the main board's SSP slave transmit FIFO,
clocked out by the nav board's nav-frame exchange while the main's "speeds ready" line
is high; thesis 2.3.3: the main MCU computes both chassis motors' target speeds):

    word 0   0x5A00 | flags     (FLAG_RIGHT_FIRST: send the right box first;
                                 FLAG_PWM: drive the boxes by PWM, not serial)
    word 1   left wheel, int16 mm/s
    word 2   right wheel, int16 mm/s
    word 3   16-bit sum of words 0..2

A slave whose FIFO ran dry repeats its last word (bus/spi.py UNLOADED): four equal words
never decode, whatever the word.
"""

from robocon.units import signed

BAUD = 9600
ADDR_LEFT = 1
ADDR_RIGHT = 2
SIDES = {ADDR_LEFT: "left", ADDR_RIGHT: "right"}
COMMAND_CHARS = 8
SPEED_LIMIT_MM_S = 9999
CR = 0x0D

FULL_SCALE_MM_S = 4000.0  # the PWM input's full scale (our choice: the boxes' no-load rim speed)
PWM_PERIOD_S = 0.005  # thesis 5.3: the PWM mode's 5 ms control period

FRAME_HEADER = 0x5A00
FLAG_RIGHT_FIRST = 0x01
FLAG_PWM = 0x02
FRAME_WORDS = 4


# -- serial command -------------------------------------------------------------
def encode_command(addr: int, mm_s: int) -> bytes:
    """The eight characters of one speed command, as the nav board's C formats them."""
    v = max(-SPEED_LIMIT_MM_S, min(SPEED_LIMIT_MM_S, int(mm_s)))
    return b"%dV%c%04d\r" % (addr, 0x2D if v < 0 else 0x2B, abs(v))


class CommandParser:
    """A box's receive state machine: characters in, (addr, mm/s) out at each CR."""

    __slots__ = ("_buf",)

    def __init__(self):
        self._buf = bytearray()

    def feed(self, value: int) -> tuple[int, int] | None:
        buf = self._buf
        if value != CR:
            buf.append(value)
            if len(buf) > COMMAND_CHARS - 1:
                del buf[0]
            return None
        text, self._buf = bytes(buf), bytearray()
        if (len(text) != COMMAND_CHARS - 1 or text[1:2] != b"V" or text[2:3] not in (b"+", b"-")
                or not text[0:1].isdigit() or not text[3:].isdigit()):
            return None
        v = int(text[3:])
        return text[0] - 0x30, -v if text[2:3] == b"-" else v


# -- PWM input --------------------------------------------------------------------
def duty_from_speed(mm_s: float) -> float:
    """The duty that commands ``mm_s`` (clamped to the full scale)."""
    return min(1.0, max(0.0, 0.5 + 0.5 * mm_s / FULL_SCALE_MM_S))


def speed_from_duty(duty: float) -> float:
    """What a box's PWM input makes of a duty: 0 for no signal (0 or 1: no edges)."""
    if duty <= 0.0 or duty >= 1.0:
        return 0.0
    return (duty - 0.5) * 2.0 * FULL_SCALE_MM_S


# -- the speed frame (main -> nav) ------------------------------------------------
def encode_frame(left: int, right: int, flags: int = 0) -> list[int]:
    words = [FRAME_HEADER | flags & 0xFF, _clamp16(left) & 0xFFFF, _clamp16(right) & 0xFFFF]
    words.append(sum(words) & 0xFFFF)
    return words


def decode_frame(words) -> tuple[int, int, int] | None:
    """(flags, left, right) or None if the words are not a speed frame."""
    if len(words) < FRAME_WORDS:
        return None
    w = list(words[:FRAME_WORDS])
    if w[0] & 0xFF00 != FRAME_HEADER or sum(w[:3]) & 0xFFFF != w[3]:
        return None
    return w[0] & 0xFF, signed(w[1], 16), signed(w[2], 16)


def _clamp16(v) -> int:
    return max(-0x8000, min(0x7FFF, int(v)))


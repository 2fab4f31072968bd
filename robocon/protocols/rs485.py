"""Commands on the RS-485 bus (main board UART1, thesis 3.4.2).

Every message, command or reply, is

    0x55  addr  cmd  len  payload[len]  sum

where ``sum`` is the 8-bit sum of addr..payload. Commands carry the address of
the node they are for; replies carry ``REPLY | addr`` of the node answering and
``cmd`` of the command they answer. Only the addressed node answers, so the bus
is free of collisions as long as the master waits for each reply.
"""

SYNC = 0x55
REPLY = 0x80

ADDR_MECH = 0x01
ADDR_MOTOR_LEFT = 0x10
ADDR_MOTOR_RIGHT = 0x11

CMD_SPEED = 0x01  # payload int16 wheel speed set-point, mm/s (motor boxes)
CMD_STATUS = 0x02  # no payload; reply payload is the node's status
CMD_ACTION = 0x03  # payload uint8 action number (mechanism board)

#: the mechanism board's actions (ACTION payload) and states (STATUS reply: state, action, switches)
ACT_STOP, ACT_READY_FLOOR, ACT_READY_PILLAR, ACT_GRIP, ACT_STOW, ACT_RELEASE = range(6)
ACTION_NAMES = {ACT_STOP: "stop", ACT_READY_FLOOR: "ready floor", ACT_READY_PILLAR: "ready pillar",
                ACT_GRIP: "grip", ACT_STOW: "stow", ACT_RELEASE: "release"}
ACTION_NUMBERS = {name: n for n, name in ACTION_NAMES.items()}
MECH_IDLE, MECH_MOVING, MECH_DONE, MECH_FAILED = range(4)
MECH_STATE_NAMES = {MECH_IDLE: "idle", MECH_MOVING: "moving", MECH_DONE: "done", MECH_FAILED: "failed"}

NODE_NAMES = {ADDR_MECH: "mech", ADDR_MOTOR_LEFT: "motor_left", ADDR_MOTOR_RIGHT: "motor_right"}
CMD_NAMES = {CMD_SPEED: "SPEED", CMD_STATUS: "STATUS", CMD_ACTION: "ACTION"}


def encode(addr: int, cmd: int, payload: bytes = b"") -> bytes:
    body = bytes((addr, cmd, len(payload))) + payload
    return bytes((SYNC,)) + body + bytes((sum(body) & 0xFF,))


def speed_payload(mm_s: int) -> bytes:
    return int(mm_s).to_bytes(2, "big", signed=True)


def speed_from_payload(payload: bytes) -> int:
    return int.from_bytes(payload[:2], "big", signed=True)


class Parser:
    """Byte-at-a-time receiver state machine, as the C on each node runs it."""

    __slots__ = ("_buf",)

    def __init__(self):
        self._buf = bytearray()

    def feed(self, value: int) -> tuple[int, int, bytes] | None:
        """Feed one byte; return (addr, cmd, payload) when a valid message completes."""
        buf = self._buf
        if not buf:
            if value == SYNC:
                buf.append(value)
            return None
        buf.append(value)
        if len(buf) < 4 or len(buf) < 5 + buf[3]:  # sync, addr, cmd, len, payload, sum
            return None
        body = bytes(buf[1:-1])
        ok = sum(body) & 0xFF == buf[-1]
        buf.clear()
        if not ok:
            return None
        return body[0], body[1], body[3:]

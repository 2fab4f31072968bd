"""The vision laptop's serial protocol (thesis 3.6.3: packets that start with 0xFF).

    0xFF  type  len  payload[len]  sum      (sum: 8-bit sum of type..payload)

The laptop sends a RESULT packet after every processed frame, continuously; the
main board reads them only in vision mode and sends nothing back.

RESULT payload (big-endian): flags u8 (bit0 white block seen), block x int16 mm,
block y int16 mm (robot frame: x ahead, y left), line count u8, obstacle count u8,
then that many (x int16 mm, y int16 mm) obstacles' near-edge middles in the robot
frame, nearest first: at most MAX_OBSTACLES (the length byte's limit).
"""

#: the line both ends set (3.6.3's serial link; the laptop's OpenAdrPort, the main board's UART0): 8N1
BAUD = 115_200

START = 0xFF
TYPE_RESULT = 0x01
TYPE_NAMES = {TYPE_RESULT: "RESULT"}
MAX_OBSTACLES = (255 - 7) // 4  # the payload's length is a byte


def encode(ptype: int, payload: bytes = b"") -> bytes:
    body = bytes((ptype, len(payload))) + payload
    return bytes((START,)) + body + bytes((sum(body) & 0xFF,))


def result_payload(block: tuple[int, int] | None, lines: int, obstacles) -> bytes:
    bx, by = block if block is not None else (0, 0)
    out = bytes((1 if block is not None else 0,))
    out += int(bx).to_bytes(2, "big", signed=True) + int(by).to_bytes(2, "big", signed=True)
    out += bytes((lines & 0xFF, len(obstacles)))
    for ox, oy in obstacles:
        out += int(ox).to_bytes(2, "big", signed=True) + int(oy).to_bytes(2, "big", signed=True)
    return out


def result_json(result: dict) -> dict:
    """A ``parse_result`` as JSON keeps it: block [x, y] or None, lines, obstacles [[x, y], ...]."""
    return {"block": list(result["block"]) if result["block"] is not None else None, "lines": result["lines"],
            "obstacles": [list(o) for o in result["obstacles"]]}


def parse_result(payload: bytes) -> dict:
    s16 = lambda i: int.from_bytes(payload[i : i + 2], "big", signed=True)  # noqa: E731
    n = payload[6]
    return {
        "block": (s16(1), s16(3)) if payload[0] & 1 else None,
        "lines": payload[5],
        "obstacles": [(s16(7 + 4 * i), s16(9 + 4 * i)) for i in range(n)],
    }


class Parser:
    """Byte-at-a-time receiver: returns (type, payload) when a packet completes."""

    __slots__ = ("_buf",)

    def __init__(self):
        self._buf = bytearray()

    def feed(self, value: int) -> tuple[int, bytes] | None:
        buf = self._buf
        if not buf:
            if value == START:
                buf.append(value)
            return None
        buf.append(value)
        if len(buf) < 3 or len(buf) < 4 + buf[2]:
            return None
        body = bytes(buf[1:-1])
        ok = sum(body) & 0xFF == buf[-1]
        buf.clear()
        return (body[0], body[2:]) if ok else None

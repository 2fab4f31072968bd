"""The cost floor under the kernel: what CPython charges before any model does any work.

Each figure is the median of several runs:

- one bare event as the board core runs it (a heap push and pop of an event entry,
  a handler call, a predicate check), and one generator resume;
- one register read as firmware makes it (``r.S0SPSR``): a property of the chip's
  register file calling the peripheral's read method, which returns a field;
- one round trip of a small marshal message over a pair of pipes between two
  processes, as the hub and a board process exchange a grant and its answer.

docs/PERFORMANCE.md ("The floor") multiplies them by the work a virtual second of
the match counts. Run:

    .venv/bin/python scripts/bench_floor.py
"""

import marshal
import os
import statistics
import time
from heapq import heappop, heappush

N = 200_000
ROUND_TRIPS = 20_000
RUNS = 5


def _handler(_arg):
    return None


def _predicate():
    return False


def bare_event_us() -> float:
    queue = []
    t0 = time.perf_counter()
    for i in range(N):
        heappush(queue, [i, i, _handler, None])
        entry = heappop(queue)
        entry[2](entry[3])
        _predicate()
    return (time.perf_counter() - t0) / N * 1e6


def resume_us() -> float:
    def superloop():
        while True:
            yield 5_000

    gen = superloop()
    t0 = time.perf_counter()
    for _ in range(N):
        gen.send(None)
    return (time.perf_counter() - t0) / N * 1e6


class _Peripheral:
    __slots__ = ("status",)

    def __init__(self):
        self.status = 0x80

    def read_status(self):
        return self.status


def register_read_us() -> float:
    from robocon.chips.registers import build_register_file

    periph = _Peripheral()
    r = build_register_file("floor", [{"S0SPSR": (periph.read_status, None)}])
    t0 = time.perf_counter()
    for _ in range(N):
        r.S0SPSR  # noqa: B018 - the access is the measurement
    return (time.perf_counter() - t0) / N * 1e6


def pipe_round_trip_us() -> float:
    down_r, down_w = os.pipe()
    up_r, up_w = os.pipe()
    pid = os.fork()
    if pid == 0:
        for _ in range(ROUND_TRIPS):
            os.read(down_r, 65536)
            os.write(up_w, marshal.dumps((0, [], 5_000_000, None)))
        os._exit(0)
    grant = marshal.dumps((1_000_000, [(999_999, "gyro_ain", (2.5,))]))
    t0 = time.perf_counter()
    for _ in range(ROUND_TRIPS):
        os.write(down_w, grant)
        os.read(up_r, 65536)
    elapsed = time.perf_counter() - t0
    os.waitpid(pid, 0)
    for fd in (down_r, down_w, up_r, up_w):
        os.close(fd)
    return elapsed / ROUND_TRIPS * 1e6


def main() -> None:
    for name, fn in (("bare event", bare_event_us), ("generator resume", resume_us),
                     ("register read", register_read_us), ("pipe round trip", pipe_round_trip_us)):
        runs = [fn() for _ in range(RUNS)]
        print(f"{name:17} median {statistics.median(runs):7.3f} us  (min {min(runs):.3f}, max {max(runs):.3f})")


if __name__ == "__main__":
    main()

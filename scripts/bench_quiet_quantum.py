"""What a quantum costs the hub itself: the lockstep's own work when no board has anything to do.

Builds the hub of a match (robocon/sim/hub.py) with the default wiring's links (their real
models, flushed as the hub flushes them) and stand-in nodes in the boards' and devices' places: ``idle`` nodes,
which have no event of their own and so are never granted (the hub's quiet quantum: the
deliveries due, the devices' loop, the world's step, the grants' loop, the links' flushes: none, no link being fed),
and ``granted`` nodes, which ask to be run every quantum and say nothing (the same plus a
grant and a collect per node: the floor under a board that polls every quantum). The world is
an empty PlaybackWorld (it steps and samples nothing); the capture a NullSink. Prints the
wall time a quantum, the median of ``--repeats`` runs of ``--quanta`` quanta each. Run:

    .venv/bin/python scripts/bench_quiet_quantum.py

(docs/PERFORMANCE.md, "Speed (issue 12)": the issue's target is 15 us a quiet quantum in process.)
"""

import argparse
import statistics
import time

from robocon.bus.link import make_link
from robocon.sim import wiring as wiring_mod
from robocon.sim.hub import Hub
from robocon.sim.nodes import LocalNode
from robocon.sim.playback import NullSink, PlaybackWorld
from robocon.units import MS, NEVER


class _Idle:
    def run(self, t1, _deliveries):
        return [], NEVER

    def take_trace(self):
        return None


class _Granted(_Idle):
    def run(self, t1, _deliveries):
        return [], t1  # looked at again next quantum


def per_quantum_us(host, quanta: int) -> float:
    wiring = wiring_mod.load(None)
    links = [make_link(spec, None, 0) for spec in wiring["links"]]
    boards = [LocalNode(name, host()) for name in sorted(wiring["boards"])]
    devices = [LocalNode(name, host()) for name in sorted(wiring["devices"])]
    hub = Hub(boards, devices, links, PlaybackWorld(), NullSink(), 1 * MS)
    t0 = time.perf_counter()
    hub.run(quanta * MS, lambda _t: None)
    return (time.perf_counter() - t0) / quanta * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quanta", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    for label, host in (("idle (a quiet quantum)", _Idle), ("every node granted, silent", _Granted)):
        runs = [per_quantum_us(host, args.quanta) for _ in range(args.repeats)]
        print(f"{label:28} {statistics.median(runs):6.1f} us a quantum (median of {args.repeats}; "
              f"{min(runs):.1f} .. {max(runs):.1f})")


if __name__ == "__main__":
    main()

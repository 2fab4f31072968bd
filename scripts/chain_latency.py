"""How old the heading and the mileage are on each board: the ages docs/FIDELITY.md
("Gyro chain latency") quotes, measured on the scripted turn-and-drive match of
tests/test_chains.py (in process, 1 ms quantum unless ``--quantum-us``; ``--set NAME=VALUE``
adds a setting, e.g. ``--set wiring.lockstep.delivery=physical``).

For each board value and tolerance it prints the smallest age A such that, at every
quantum boundary (the test samples once a quantum), the value is within the tolerance of
the world's truth at some instant of the last A ms; A is a whole number of quanta.

    python scripts/chain_latency.py
    python scripts/chain_latency.py --quantum-us 100 --set wiring.lockstep.delivery=physical
"""

import argparse
import functools
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests import test_chains as chains  # noqa: E402


class _Dirs:
    def mktemp(self, name):
        return Path(tempfile.mkdtemp(prefix=name))


def _age(samples, key, truth, tol, index=None, t_from_ms=0, per_ms=1):
    """In ms; ``per_ms`` samples a millisecond (chains._follows counts its window in samples)."""
    for age in range(0, 50 * per_ms):
        if chains._follows(samples, key, truth, age, tol, t_from_ms=t_from_ms, index=index)[0] == 0.0:
            return f"{age / per_ms:g}"
    return None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quantum-us", type=int, default=1000)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    args = ap.parse_args()
    if args.quantum_us > 1000 or 1000 % args.quantum_us:
        ap.error("--quantum-us must divide 1000 (the ages are counted in samples, one a quantum)")
    from robocon.sim.settings import parse_assignment

    chains.CHAIN_SETTINGS.update(parse_assignment(a) for a in args.set)
    chains.MatchConfig = functools.partial(chains.MatchConfig, quantum_us=args.quantum_us)
    samples, _ = chains.run.__wrapped__(_Dirs())
    start_ms = int(chains.STILL * 1000)
    per_ms = 1000 // args.quantum_us  # samples a ms: --quantum-us divides 1000
    for key in ("nav_deg", "main_deg"):
        for tol in (0.5, 0.2, 0.1):
            age = _age(samples, key, "true_deg", tol, t_from_ms=start_ms, per_ms=per_ms)
            print(f"{key:9s} within {tol:.1f} deg: {age} ms")
    for side, name in enumerate(("left", "right")):
        age = _age(samples, "nav_mm", "travel", 2 * chains.COUNT_MM, index=side, per_ms=per_ms)
        print(f"mileage {name:5s} within 2 counts: {age} ms")


if __name__ == "__main__":
    main()

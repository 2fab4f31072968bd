"""What one more lockstep quantum costs, in instructions: issue 12's measure, repeatable.

Issue 12 measures the per-quantum work as the difference between the same virtual time run
at two quanta. In wall time that difference (a few tens of microseconds a quantum) drowns in
this machine's noise (single runs of one command move by 10-40 %), so this counts the
instructions instead: ``valgrind --tool=callgrind`` runs the same in-process match at
``--quanta A B`` and reports

    (instructions at B - instructions at A) / (extra quanta)

An instruction count does not depend on what else the machine is doing. It is repeatable
only with the run's own sources of variation fixed, which this script does: the hash seed
(PYTHONHASHSEED=0) and one thread for OpenCV and the BLAS (their worker threads spin for as
long as the wall clock lets them, and valgrind counts every thread). ``--rate`` converts to
microseconds at a rate measured on this machine (instructions of a native run of the same
command divided by its user time, the fastest of five: see docs/PERFORMANCE.md).

    .venv/bin/python scripts/bench_quantum_cost.py                      # this checkout
    .venv/bin/python scripts/bench_quantum_cost.py --tree /tmp/other    # another checkout

Each run takes about two minutes (valgrind is some 50 times slower); the two run at once.
"""

import argparse
import os
import re
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# the match, run from the given tree's sources whatever is installed (an editable install's
# finder would otherwise import this checkout's)
_RUN = """
import sys, tempfile
tree, duration, quantum = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in repr(f).lower()]
sys.path.insert(0, tree)
from robocon.sim.match import MatchConfig, run_match
run_match(MatchConfig(duration_s=duration, mode="inprocess", out=tempfile.mkdtemp(), quantum_us=quantum))
"""

QUIET = {"PYTHONHASHSEED": "0", "OPENCV_FOR_THREADS_NUM": "1", "OMP_NUM_THREADS": "1",
         "OPENBLAS_NUM_THREADS": "1"}


def instructions(tree: str, duration: float, quantum_us: int) -> int:
    """Instructions of one in-process match, counted by callgrind."""
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp, "run.py")
        script.write_text(_RUN)
        done = subprocess.run(
            ["valgrind", "--tool=callgrind", f"--callgrind-out-file={tmp}/cg.out", sys.executable, str(script),
             tree, str(duration), str(quantum_us)],
            env={**os.environ, **QUIET}, capture_output=True, text=True, check=False)
    found = re.search(r"Collected : (\d+)", done.stderr)
    if done.returncode != 0 or found is None:
        sys.exit(f"bench_quantum_cost: the run at {quantum_us} us failed:\n{done.stderr[-2000:]}")
    return int(found.group(1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tree", default=str(ROOT), help="the checkout to measure (default: this one)")
    ap.add_argument("--duration", type=float, default=2.0, help="virtual seconds (default 2)")
    ap.add_argument("--quanta", type=int, nargs=2, default=(1000, 250), metavar=("A", "B"),
                    help="the two quanta in us (default 1000 250)")
    ap.add_argument("--rate", type=float, default=0.0,
                    help="instructions a second of this machine, to print microseconds as well")
    args = ap.parse_args()
    a, b = args.quanta
    with ThreadPoolExecutor(2) as pool:
        ia, ib = pool.map(lambda q: instructions(args.tree, args.duration, q), (a, b))
    extra = round(args.duration * 1e6 / b) - round(args.duration * 1e6 / a)
    per = (ib - ia) / extra
    print(f"{a} us: {ia} instructions; {b} us: {ib}; {extra} more quanta")
    line = f"{per:.0f} instructions an extra quantum"
    if args.rate:
        line += f", {per / args.rate * 1e6:.1f} us at {args.rate:.3g} instructions/s"
    print(line)


if __name__ == "__main__":
    main()

"""One robocon command in two checkouts, side by side: A B A B ..., whole-process figures.

Each run is timed by ``/usr/bin/time -v`` (wall, user + sys of the process and the board
processes it waited for, peak memory of the largest); the runs alternate so that a noisy
machine's load falls on both alike, and the figures to quote are the medians and the
median of the pair-by-pair ratios (B / A). Each tree runs with its own ``robocon`` on
``PYTHONPATH`` and the same interpreter; nothing is written outside ``--work`` and the trees'
byte-code caches. Each side runs once first, uncounted: it writes those caches (as an installed
package has them; ``PYTHONDONTWRITEBYTECODE``, which some shells set, is dropped, since without the
caches every run compiles its tree again, and the larger tree pays more) and warms the disk cache.

    .venv/bin/python scripts/bench_ab.py --a /tmp/skeleton --b . --pairs 3 -- \\
        match --duration 201 --no-progress

(docs/PERFORMANCE.md, "The robot drives itself (issue 8)", the speed floor.) A command's
``--out`` is given by the script, one folder a run. ``--a-args`` / ``--b-args`` add options to
one side's command, so that one checkout can be set against itself (docs/PERFORMANCE.md,
"Session 14", the placement)::

    .venv/bin/python scripts/bench_ab.py --a . --b . --a-args "--affinity off" --pairs 6 -- \\
        match --duration 10 --no-progress
"""

import argparse
import os
import re
import shlex
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

TIME = "/usr/bin/time"
FIELDS = {
    "wall_s": re.compile(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (.+)"),
    "user_s": re.compile(r"User time \(seconds\): ([\d.]+)"),
    "sys_s": re.compile(r"System time \(seconds\): ([\d.]+)"),
    "peak_mb": re.compile(r"Maximum resident set size \(kbytes\): (\d+)"),
}


def _seconds(clock: str) -> float:
    parts = [float(p) for p in clock.strip().split(":")]
    total = 0.0
    for p in parts:
        total = total * 60 + p
    return total


def run_once(tree: Path, command: list, out: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    args = [TIME, "-v", sys.executable, "-m", "robocon.cli", *command, "--out", str(out)]
    done = subprocess.run(args, cwd=tree, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"bench_ab: {tree}: exit {done.returncode}: {done.stderr.strip().splitlines()[-1:]}")
    got = {}
    for name, pattern in FIELDS.items():
        m = pattern.search(done.stderr)
        if m is None:
            raise SystemExit(f"bench_ab: /usr/bin/time gave no {name}")
        got[name] = _seconds(m.group(1)) if name == "wall_s" else float(m.group(1))
    got["cpu_s"] = got.pop("user_s") + got.pop("sys_s")
    got["peak_mb"] /= 1024
    return got


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--a", required=True, type=Path, help="the checkout before (A)")
    p.add_argument("--b", required=True, type=Path, help="the checkout after (B)")
    p.add_argument("--pairs", type=int, default=3)
    p.add_argument("--work", type=Path, help="where the runs write (default: a temporary folder)")
    p.add_argument("--a-args", default="", help="options added to A's command (one string, split as a shell does)")
    p.add_argument("--b-args", default="", help="options added to B's command")
    p.add_argument("command", nargs=argparse.REMAINDER, help="after --: the robocon command and its options")
    args = p.parse_args()
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    work = args.work or Path(tempfile.mkdtemp(prefix="bench_ab_"))
    runs = {"A": [], "B": []}
    for side, tree, extra in (("A", args.a, args.a_args), ("B", args.b, args.b_args)):
        run_once(tree.resolve(), command + shlex.split(extra), work / f"{side}-warm-up")
    for i in range(args.pairs):
        for side, tree, extra in (("A", args.a, args.a_args), ("B", args.b, args.b_args)):
            r = run_once(tree.resolve(), command + shlex.split(extra), work / f"{side}{i}")
            runs[side].append(r)
            print(f"pair {i + 1} {side}: wall {r['wall_s']:.2f} s, cpu {r['cpu_s']:.2f} s, peak {r['peak_mb']:.0f} MB",
                  flush=True)
    for key in ("wall_s", "cpu_s", "peak_mb"):
        a = [r[key] for r in runs["A"]]
        b = [r[key] for r in runs["B"]]
        ratio = statistics.median(y / x for x, y in zip(a, b))
        print(f"{key}: A median {statistics.median(a):.2f}, B median {statistics.median(b):.2f}, "
              f"pair ratio median {ratio:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

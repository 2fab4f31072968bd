"""Kernel benchmark: the walking-skeleton match in both modes at two quanta.

Prints, for each configuration, the wall time, the start-up time, the real-time
factor (virtual seconds per wall second of the simulation loop, start-up
excluded) and the peak resident memory of all the match's processes together
(sampled from /proc every 50 ms of wall time). Run:

    .venv/bin/python scripts/bench_kernel.py --duration 60
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _tree_rss_kb(root: int) -> int:
    """Resident memory of ``root`` and all its descendants, in kB."""
    children: dict[int, list[int]] = {}
    rss: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            status = Path(f"/proc/{entry}/status").read_text()
        except OSError:
            continue
        fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
        pid, ppid = int(entry), int(fields["PPid"])
        children.setdefault(ppid, []).append(pid)
        rss[pid] = int(fields.get("VmRSS", "0 kB").split()[0])
    total, stack = 0, [root]
    while stack:
        pid = stack.pop()
        total += rss.get(pid, 0)
        stack.extend(children.get(pid, []))
    return total


def run(mode: str, quantum_us: int, duration: float) -> dict:
    out = Path(tempfile.mkdtemp(prefix="bench-"))
    cmd = [sys.executable, "-m", "robocon.cli", "match", "--no-progress", "--mode", mode,
           "--quantum-us", str(quantum_us), "--duration", str(duration), "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL)
    peak = 0
    while proc.poll() is None:
        peak = max(peak, _tree_rss_kb(proc.pid))
        time.sleep(0.05)
    if proc.returncode != 0:
        raise SystemExit(f"match failed: {' '.join(cmd)}")
    s = json.loads((out / "summary.json").read_text())
    return {"mode": mode, "quantum_us": quantum_us, "virtual_s": s["duration_s"], "wall_s": s["wall_s"],
            "startup_s": s["startup_s"], "realtime_factor": s["realtime_factor"], "peak_mb": round(peak / 1024)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--quanta", default="1000,100")
    args = ap.parse_args()
    print(f"{'mode':13} {'Q us':>5} {'virtual s':>9} {'wall s':>7} {'start s':>7} {'RTF':>6} {'peak MB':>7}")
    for q in (int(v) for v in args.quanta.split(",")):
        for mode in ("multiprocess", "inprocess"):
            r = run(mode, q, args.duration)
            print(f"{r['mode']:13} {r['quantum_us']:>5} {r['virtual_s']:>9g} {r['wall_s']:>7.2f} "
                  f"{r['startup_s']:>7.2f} {r['realtime_factor']:>6.2f} {r['peak_mb']:>7}", flush=True)


if __name__ == "__main__":
    main()

"""The planned path's two forms driven (docs/PLANNING.md, "The two forms driven"): scenario
``plan`` (three legs across the halves) with ``main.path_form = polyline`` and ``arcs``, the
same seed, in process, side by side. For each: when the robot came to rest at the last leg's
end, and the tracking's own error (the main board's path error, the estimate's distance from
the segment it runs, every 20 ms: its largest, its mean, and how many times it rose to a peak
above --peak mm: the swings an oscillating path makes the tracking take).
Run:

    .venv/bin/python scripts/plan_forms.py --out out/plan_forms
"""

import argparse
import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from robocon.sim.match import MatchConfig, run_match
from robocon.sim.worldlog import WorldLogReader

DURATION_S = 75.0


def run(form: str, out: str, seed: int) -> dict:
    s = run_match(MatchConfig(duration_s=DURATION_S, mode="inprocess", out=out, scenario="plan", seed=seed,
                              settings={"main.path_form": form}))
    return {"form": form, "motion": s["boards"]["main"]["motion"], "plans": s["boards"]["main"]["plans"]["made"]}


def measure(out: Path, peak_mm: float) -> dict:
    log = WorldLogReader(out / "world.jsonl")
    poses = [(w.t_ns / 1e9, *w.poses["robot"][:2]) for w in log.world()]
    end = poses[-1]
    rest = next(t for t, x, y in reversed(poses) if abs(x - end[1]) > 1.0 or abs(y - end[2]) > 1.0)
    e = [abs(v[3]) for _t, v in log.trace("main")]
    peaks = sum(1 for a, b, c in zip(e, e[1:], e[2:]) if b > a and b >= c and b > peak_mm)
    return {"at_rest_s": round(rest, 2), "error_max_mm": round(max(e)), "error_mean_mm": round(sum(e) / len(e), 1),
            f"peaks_over_{peak_mm:g}_mm": peaks}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/plan_forms")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--peak", type=float, default=20.0, help="path error (mm) a peak must exceed to count")
    args = ap.parse_args()
    forms = ("polyline", "arcs")
    with ProcessPoolExecutor(2) as pool:
        runs = list(pool.map(run, forms, [f"{args.out}/{f}" for f in forms], [args.seed] * 2))
    for r in runs:
        r.update(measure(Path(args.out) / r["form"], args.peak))
        print(json.dumps(r))


if __name__ == "__main__":
    main()

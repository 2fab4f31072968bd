"""Runs a minute of `robocon reproduce`: the local pool against a local Ray, at 1 and 2 workers.

    .venv/bin/python scripts/bench_ray.py [--runs 4] [--scale 0.05] [--repeats 3] [--work DIR]

The campaign is gyro-drift (``--runs`` runs, each window shortened by ``--scale``: 9 s at 0.05)
with the tests' short set-up (tests/quick.py: zeroing 0.2 s, start 0.3 s), so that a run is
seconds of wall, a match like any other. Each measurement is a fresh process (the pool forks
its workers, which a process that has run Ray should not do) timing the whole
``runner.reproduce`` call with ``time.perf_counter``; the configurations alternate, repeat by
repeat, so that the shared machine's load falls on all alike: quote the medians. Also measured:

- the local Ray's start-up and shutdown with no task (what ``--ray local`` adds to a campaign);
- the bytes a run returns (its files) and the driver's cost a task: many tasks, each returning
  that many bytes, written into a folder as cluster.py writes a run's files, kept in flight;
  the tasks a second the driver sustains bounds a cluster's (docs/PERFORMANCE.md, "Campaigns on
  Ray", works the estimate).

Not a test (docs/PERFORMANCE.md quotes it); it writes only under ``--work``.
"""

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.quick import QUICK_START  # noqa: E402

NAME = "gyro-drift"
SETS = QUICK_START  # a short zeroing and an early start, as the tests run
CONFIGS = [("pool", 1), ("pool", 2), ("ray", 1), ("ray", 2)]


def child_campaign(how: str, workers: int, runs: int, scale: float, out: str) -> dict:
    from robocon.reproduce import experiments, runner

    virtual_s = sum(t.duration_s for t in runner.plan(experiments.get(NAME), runs, 0, out, SETS, scale))
    start = time.perf_counter()
    table = runner.reproduce(NAME, runs=runs, seed=0, workers=workers, out=out, sets=SETS,
                             duration_scale=scale, progress=False, ray="local" if how == "ray" else None)
    wall = time.perf_counter() - start
    assert not table["failed"], table["failed"]
    files = [p for p in Path(out, NAME, runner.RUNS_DIR).rglob("*") if p.is_file()]
    return {"wall_s": wall, "run_bytes": sum(p.stat().st_size for p in files) / runs,
            "capture_bytes": sum(p.stat().st_size for p in files if p.name == "capture.rbcap") / runs,
            "virtual_s": virtual_s}


def child_startup(workers: int) -> dict:
    from robocon.reproduce import cluster

    start = time.perf_counter()
    with cluster.session(cluster.LOCAL, workers):
        up = time.perf_counter()
    return {"start_s": up - start, "stop_s": time.perf_counter() - up}


def _payload(nbytes: int) -> tuple[dict, dict]:
    """A task shaped as cluster.run_shipped's answer: a result and one file of ``nbytes``."""
    return {"error": None}, {"capture.rbcap": bytes(nbytes)}


def child_overhead(nbytes: int, tasks: int, out: str) -> dict:
    """Tasks a second the driver gets back and writes, ``tasks`` of them, 8 in flight on 2 CPUs."""
    from robocon.reproduce import cluster

    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    got = {}
    with cluster.session(cluster.LOCAL, 2) as (ray, _):
        remote = ray.remote(num_cpus=1)(_payload)
        for size in (0, nbytes):
            ray.get([remote.remote(size) for _ in range(4)])  # the workers up, the function shipped
            start = time.perf_counter()
            pending = [remote.remote(size) for _ in range(8)]
            left = tasks - len(pending)
            while pending:
                (ref,), pending = ray.wait(pending, num_returns=1)
                _result, files = ray.get(ref)
                for name, data in files.items():
                    (folder / name).write_bytes(data)
                if left:
                    pending.append(remote.remote(size))
                    left -= 1
            got[f"tasks_per_s_{size}"] = tasks / (time.perf_counter() - start)
    return got


def _child(*args) -> dict:
    done = subprocess.run([sys.executable, __file__, "--child", *map(str, args)], capture_output=True, text=True,
                          cwd=Path(__file__).parents[1])
    if done.returncode != 0:
        raise SystemExit(f"bench_ray: {args}: exit {done.returncode}: {done.stderr.strip()[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> int:
    if sys.argv[1:2] == ["--child"]:
        kind, *rest = sys.argv[2:]
        if kind == "campaign":
            got = child_campaign(rest[0], int(rest[1]), int(rest[2]), float(rest[3]), rest[4])
        elif kind == "startup":
            got = child_startup(int(rest[0]))
        else:
            got = child_overhead(int(rest[0]), int(rest[1]), rest[2])
        print(json.dumps(got))
        return 0
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=4, help="runs a campaign (default 4)")
    p.add_argument("--scale", type=float, default=0.05, help="duration scale of a run (default 0.05: 9 s)")
    p.add_argument("--repeats", type=int, default=3, help="times each configuration runs (default 3)")
    p.add_argument("--tasks", type=int, default=200, help="tasks of the driver's overhead (default 200)")
    p.add_argument("--work", help="folder for the runs (default: a temporary one)")
    args = p.parse_args()
    work = Path(args.work or tempfile.mkdtemp(prefix="bench_ray-"))
    walls = {c: [] for c in CONFIGS}
    sizes = {}
    for r in range(args.repeats):
        for how, workers in CONFIGS:
            got = _child("campaign", how, workers, args.runs, args.scale, work / f"{how}{workers}-{r}")
            walls[(how, workers)].append(got["wall_s"])
            sizes = got
            print(f"repeat {r + 1} {how} workers {workers}: {got['wall_s']:.1f} s, "
                  f"{60 * args.runs / got['wall_s']:.2f} runs/min", flush=True)
    ups = [_child("startup", 2) for _ in range(args.repeats)]
    nbytes = round(sizes["run_bytes"])
    over = _child("overhead", nbytes, args.tasks, work / "overhead")
    virtual_run_s = sizes["virtual_s"] / args.runs
    print(f"\n{args.runs} runs of {virtual_run_s:.2f} virtual s each ({NAME}, scale {args.scale:g}); "
          f"medians of {args.repeats}:")
    print("| workers | pool: s, runs/min | Ray local: s, runs/min | Ray less its start-up: runs/min |")
    print("|---|---|---|---|")
    start_s = statistics.median(u["start_s"] + u["stop_s"] for u in ups)
    for workers in (1, 2):
        pool = statistics.median(walls[("pool", workers)])
        ray = statistics.median(walls[("ray", workers)])
        print(f"| {workers} | {pool:.1f}, {60 * args.runs / pool:.2f} | {ray:.1f}, {60 * args.runs / ray:.2f} | "
              f"{60 * args.runs / (ray - start_s):.2f} |")
    print(f"\nlocal Ray start-up {statistics.median(u['start_s'] for u in ups):.2f} s, shutdown "
          f"{statistics.median(u['stop_s'] for u in ups):.2f} s (medians of {args.repeats})")
    print(f"a run's files: {sizes['run_bytes'] / 1e6:.2f} MB (capture {sizes['capture_bytes'] / 1e6:.2f} MB), "
          f"{sizes['run_bytes'] / virtual_run_s / 1e3:.0f} kB a virtual second")
    print(f"driver, {args.tasks} tasks 8 in flight on 2 CPUs: {over['tasks_per_s_0']:.0f} tasks/s returning nothing, "
          f"{over[f'tasks_per_s_{nbytes}']:.0f} tasks/s returning {nbytes / 1e6:.2f} MB each and writing it")
    return 0


if __name__ == "__main__":
    sys.exit(main())

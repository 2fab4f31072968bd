"""`robocon reproduce --ray`: the runs as Ray tasks give the local pool's report byte for byte and
the same run files; without Ray, with a cluster that does not answer or with an experiment that
runs no matches, one line and exit 2. Skipped without Ray (`pip install 'robocon[cluster]'`).

The runs are the cheapest match experiment's (gyro-drift: the robot stands still), two of them,
shortened as tests/reproduce/test_reproduce.py shortens them; a local Ray takes about 10 s to
start on a 2-core machine, `ray start --head` about 6 s; the file takes about 30 s."""

import contextlib
import json
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("ray")

from robocon.cli import main  # noqa: E402
from robocon.reproduce import cluster, runner  # noqa: E402
from tests.quick import QUICK_START  # noqa: E402
from tests.reproduce.test_reproduce import SCALE  # noqa: E402

NAME = "gyro-drift"
ARGS = [NAME, "--runs", "2", "--seed", "5", "--no-progress", "--duration-scale", str(SCALE),
        *[a for k, v in QUICK_START.items() for a in ("--set", f"{k}={v}")]]
WALL_CLOCK = {"wall_s", "startup_s", "realtime_factor"}  # summary.json's, different in any two runs


def _run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def _files(out: Path) -> dict:
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}


def _same_runs(a: dict, b: dict) -> None:
    assert sorted(a) == sorted(b)
    assert sum(1 for k in a if k.endswith("capture.rbcap")) == 2
    for name in a:
        if name.endswith("summary.json"):
            sa, sb = json.loads(a[name]), json.loads(b[name])
            assert {k: v for k, v in sa.items() if k not in WALL_CLOCK} == \
                {k: v for k, v in sb.items() if k not in WALL_CLOCK}, name
        else:
            assert a[name] == b[name], name  # captures, world logs, pictures, NAME.json/.md/.png


@pytest.fixture(scope="module")
def pool(tmp_path_factory) -> dict:
    """The runs on the local pool: the files every other way must write."""
    out = tmp_path_factory.mktemp("pool")
    assert main(["reproduce", *ARGS, "--workers", "2", "--out", str(out)]) == 0
    return _files(out)


def test_a_local_ray_gives_the_pool_s_table_and_files(capsys, tmp_path, pool, monkeypatch):
    ran = []  # the runs went through Ray, not the pool
    real = cluster.execute
    monkeypatch.setattr(cluster, "execute", lambda *a, **k: ran.append(len(a[2])) or real(*a, **k))
    code, stdout, err = _run(capsys, "reproduce", *ARGS, "--ray", "local", "--workers", "2", "--out", str(tmp_path))
    assert code == 0 and f"{NAME}.json" in stdout and not err, err
    assert ran == [2]
    ray = _files(tmp_path)
    assert pool[f"{NAME}.json"] == ray[f"{NAME}.json"]
    assert "wall" not in pool[f"{NAME}.json"].decode()  # the wall-clock time is the CLI's line, not the JSON's
    _same_runs(pool, ray)
    # the local pool in this process after Ray has run in it: its workers are not forks of a process
    # holding Ray's threads (one crashed in _raylet.so once, and broke the pool), and give the same files
    methods = []
    real_context = runner.get_context
    monkeypatch.setattr(runner, "get_context", lambda method: methods.append(method) or real_context(method))
    code, _, err = _run(capsys, "reproduce", *ARGS, "--workers", "2", "--out", str(tmp_path / "after"))
    assert code == 0, err
    assert methods == ["forkserver"]
    _same_runs(pool, _files(tmp_path / "after"))


def test_a_campaign_in_process_leaves_its_caller_s_own_children_alone(capsys, tmp_path):
    """The driver reaps what is left of its local Ray, not every child of the process it runs in
    (a program that runs a campaign in process, as this test does, may have its own)."""
    own = subprocess.Popen(["sleep", "300"])
    try:
        code, _, err = _run(capsys, "reproduce", NAME, "--runs", "1", "--no-progress", "--duration-scale", "0.01",
                            *[a for k, v in QUICK_START.items() for a in ("--set", f"{k}={v}")],
                            "--ray", "local", "--workers", "1", "--out", str(tmp_path))
        assert code == 0, err
        assert own.poll() is None
    finally:
        own.kill()
        own.wait()


def test_without_ray_the_option_says_how_to_get_it(capsys, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    code, _, err = _run(capsys, "reproduce", *ARGS, "--ray", "local", "--out", str(tmp_path / "out"))
    assert code == 2 and len(err.strip().splitlines()) == 1 and "pip install 'robocon[cluster]'" in err, err
    assert not (tmp_path / "out").exists()


def test_an_experiment_without_matches_is_refused(capsys, tmp_path):
    code, _, err = _run(capsys, "reproduce", "table-7.1", "--ray", "local", "--out", str(tmp_path / "out"))
    assert code == 2 and len(err.strip().splitlines()) == 1 and "runs no matches" in err, err
    assert not (tmp_path / "out").exists()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module", autouse=True)
def unanswered(tmp_path_factory):
    """The CLI against an address nothing listens at, in a process of its own (the connect's
    bounds are read when Ray is imported), started before this file's first test so that its
    seconds of waiting for the network overlap the others; a thread times it. Token
    authentication off, so that the connect reaches the network whether or not this machine has
    a token (without one it fails at once, also in one line)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")}
    env["RAY_AUTH_MODE"] = "disabled"
    address = f"127.0.0.1:{_free_port()}"
    out = tmp_path_factory.mktemp("unanswered") / "out"
    got = {"address": address, "out": out}

    def run():
        start = time.perf_counter()
        got["done"] = subprocess.run([sys.executable, "-m", "robocon.cli", "reproduce", *ARGS, "--ray", address,
                                      "--out", str(out)], capture_output=True, text=True, env=env,
                                     cwd=Path(__file__).parents[2], timeout=10 * cluster.CONNECT_BUDGET_S)
        got["took"] = time.perf_counter() - start

    thread = threading.Thread(target=run)
    thread.start()
    yield got, thread
    thread.join()


def test_a_cluster_that_does_not_answer_is_one_line_within_the_bounded_connect(unanswered):
    got, thread = unanswered
    thread.join()
    done, address = got["done"], got["address"]
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert f"--ray {address}: cannot connect" in done.stderr, done.stderr
    # bounded: Ray's own default is 20 attempts of 41 s; 3 times the budget leaves room for a loaded machine
    assert got["took"] < 3 * cluster.CONNECT_BUDGET_S, got["took"]
    assert not got["out"].exists()


@pytest.fixture
def running_cluster(tmp_path):
    """A Ray cluster of this machine alone (`ray start --head --block`), stopped by its process."""
    port = _free_port()
    ray_cli = Path(sys.executable).with_name("ray")
    proc = subprocess.Popen([str(ray_cli), "start", "--head", "--port", str(port), "--num-cpus", "2",
                             "--include-dashboard", "false", "--object-store-memory",
                             str(cluster.OBJECT_STORE_BYTES), "--block"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        for line in proc.stdout:  # ends when it is up (or when it exits)
            if "--block" in line:
                break
        if proc.poll() is not None:
            pytest.fail(f"ray start exited with {proc.returncode}")
        yield f"127.0.0.1:{port}", proc
    finally:
        proc.terminate()  # --block: it stops the cluster's processes and then itself
        proc.wait(timeout=60)


def test_a_running_cluster_gives_the_same_table_and_keeps_running(capsys, tmp_path, pool, running_cluster):
    address, proc = running_cluster
    code, _, err = _run(capsys, "reproduce", *ARGS, "--ray", address, "--out", str(tmp_path))
    assert code == 0, err
    _same_runs(pool, _files(tmp_path))
    assert proc.poll() is None  # the driver left the cluster running


def _none_left(procs) -> None:
    """None of ``procs`` (psutil processes) still runs: gone or a zombie; ``is_running`` tells the
    same process from a pid used again."""
    import psutil

    def alive(p) -> bool:
        with contextlib.suppress(psutil.NoSuchProcess):
            return p.is_running() and p.status() != psutil.STATUS_ZOMBIE
        return False

    left = [p for p in procs if alive(p)]
    assert not left, [(p.pid, p.name()) for p in left]


def _cmdline(p) -> str:
    """A process's command line, or "" if it has gone meanwhile."""
    import psutil

    with contextlib.suppress(psutil.Error):
        return " ".join(p.cmdline())
    return ""


@contextlib.contextmanager
def _local_campaign(out, *runs):
    """`robocon reproduce NAME ... --ray local` (``runs``: its --runs and --workers) in a process
    group of its own; killed if the block leaves it running."""
    argv = [str(Path(sys.executable).parent / "robocon"), "reproduce", NAME, *runs, "--no-progress",
            "--duration-scale", "0.05", "--ray", "local", "--out", str(out),
            *[a for k, v in QUICK_START.items() for a in ("--set", f"{k}={v}")]]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def _sigterm(proc, watch=lambda: None) -> str:
    """SIGTERM to the campaign, ``watch()`` called while it stops; it must exit 143 with one line
    and no traceback. Returns its stderr."""
    import signal

    proc.send_signal(signal.SIGTERM)
    give_up = time.monotonic() + 60
    while proc.poll() is None and time.monotonic() < give_up:
        watch()
        time.sleep(0.02)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143 and err.strip().splitlines()[-1] == "robocon: interrupted by SIGTERM", err
    assert "Traceback" not in err
    return err


def test_sigterm_stops_a_ray_campaign_in_one_line_its_runs_stopped_and_ray_gone(tmp_path):
    """SIGTERM to the campaign: exit 143, one line; each running task is cancelled as a Ctrl-C
    stops a match (Ray sends its worker SIGINT), so each local run keeps its folder, stopped; no
    process of the local Ray is left."""
    psutil = pytest.importorskip("psutil")
    out = tmp_path / "out"
    logs = [out / NAME / "runs" / "still" / f"{i:02d}" / "world.jsonl" for i in (1, 2)]
    with _local_campaign(out, "--runs", "2", "--workers", "2") as proc:
        give_up = time.monotonic() + 120
        while not all(p.exists() and p.stat().st_size > 40_000 for p in logs):
            assert proc.poll() is None and time.monotonic() < give_up, "the runs never got going"
            time.sleep(0.05)
        ray_procs = psutil.Process(proc.pid).children(recursive=True)  # this campaign's Ray, not another's
        assert any("raylet" in _cmdline(p) for p in ray_procs)
        _sigterm(proc)
    for log in logs:
        assert json.loads((log.parent / "summary.json").read_text())["stopped"]["signal"] == "SIGINT"
    _none_left(ray_procs)


def test_sigterm_while_the_local_ray_starts_is_one_line_and_leaves_no_process(tmp_path):
    """SIGTERM while `ray.init` is still starting the local Ray (its GCS up, its node not yet
    made, so no session folder to know it by): exit 143 and one line, nothing written, and no
    process of that Ray left (the children that appeared since ray.init began are reaped)."""
    psutil = pytest.importorskip("psutil")
    out = tmp_path / "out"
    seen = {}  # pid -> psutil.Process: every descendant seen while the campaign ran
    with _local_campaign(out, "--runs", "1") as proc:

        def look() -> list:
            with contextlib.suppress(psutil.NoSuchProcess):
                kids = psutil.Process(proc.pid).children(recursive=True)
                seen.update({p.pid: p for p in kids})
                return kids
            return []

        give_up = time.monotonic() + 60
        while not any("gcs_server" in _cmdline(p) for p in look()):
            assert proc.poll() is None and time.monotonic() < give_up, "Ray never began to start"
            time.sleep(0.02)
        _sigterm(proc, watch=look)
    assert not (out / NAME / "runs").exists()
    _none_left(seen.values())

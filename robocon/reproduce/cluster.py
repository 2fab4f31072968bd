"""Run an experiment's runs as Ray tasks: on a Ray started here (``--ray local``) or on a cluster (``--ray ADDRESS``).

The same tasks as the local pool (runner.plan: the same seeds), each a Ray task of one CPU
that runs its match with ``runner.run_task`` and measures it where it runs. A worker's disk is
not the driver's on a cluster, so the task runs in a temporary folder on the worker and returns
its result and its files' bytes (the files ``robocon.sim.match.run_files`` names); the driver
writes them into the task's own folder, so the output folder is the one the local pool
writes. ``--ray local`` takes the same path (one code path to test).

No run file records its folder: the capture's header holds ``MatchConfig.simulated()``, which
leaves the output folder out (sim/match.py), and the world log, the trajectory and the result
hold none, so a run in ``/tmp/robocon-run-XXXX`` writes the bytes a run in
``OUT/NAME/runs/<row>/<run>`` does (tests/reproduce/test_ray.py compares them). summary.json
differs between any two runs by its wall-clock fields (``wall_s``, ``startup_s``,
``realtime_factor``), on the pool as here; the report's JSON holds no wall-clock time.

``workers``: with ``local``, the CPUs the local Ray gets (default the machine's cores); with an
ADDRESS, the most tasks in flight at once (default the cluster's CPUs when it is joined). Either
way the driver keeps at most that many tasks submitted, so that what waits to be fetched is
bounded (the object store stays small) and Ctrl-C has few to cancel.

An ADDRESS is one Ray's ``ray.init(address=...)`` takes: ``auto`` or ``HOST:PORT`` of a cluster
this machine is a node of (the head, or a machine joined with ``ray start --address``), or
``ray://HOST:10001`` (Ray Client, ``pip install 'ray[client]'``). Every node needs this robocon
installed (the same commit: the firmware runs there). The driver disconnects afterwards and
leaves the cluster running.

A cluster that does not answer is one line within about ``CONNECT_BUDGET_S`` seconds: by
default Ray 2.61 retries a GCS that is not there 20 times (RAY_NUM_REDIS_GET_RETRIES), each
5 s to connect the channel, 5 s for its pubsub and 30 s for the cluster ID (observed: 41 s an
attempt). ``CONNECT_ENV`` makes it one attempt (RAY_gcs_server_port_wait_time_s, read by
ray/_private/node.py at the call) of 3 + 3 + 4 s (RAY_gcs_rpc_server_connect_timeout_s and
RAY_py_gcs_connect_timeout_s, read by Ray's C++ core when ``ray`` is imported: set before the
import, so in a process that imported Ray before only the first holds). Each is set only where
the environment has not set it and only to join a cluster (a local Ray's processes would inherit
them), and removed from the environment after the connect; but the two Ray's core reads at its
import keep, in that core, the values it read for the rest of the campaign (only the connect
uses them). Lowering RAY_gcs_rpc_server_reconnect_timeout_s
instead is no use: past it Ray's core terminates the process.

Ray is an optional extra (``pip install 'robocon[cluster]'``), imported here only.
"""

import contextlib
import dataclasses
import logging
import os
import signal
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

from robocon.reproduce.runner import PlanError, Task, note_ray_ran, run_finished, run_task

LOCAL = "local"
INSTALL = "pip install 'robocon[cluster]'"
#: the local Ray's object store: a run's files pass through it (a few MB each), and the
#: default (30 % of memory) would hold 7 GB of a 24 GB machine for nothing
OBJECT_STORE_BYTES = 150 * 1024 ** 2
CONNECT_ENV = {"RAY_gcs_server_port_wait_time_s": "1", "RAY_gcs_rpc_server_connect_timeout_s": "3",
               "RAY_py_gcs_connect_timeout_s": "4"}
CONNECT_BUDGET_S = 3 + 3 + 4


class ClusterError(PlanError):
    """Ray is not installed, or the cluster cannot be reached (one line for the user)."""


@contextmanager
def _connect_bounds(address: str):
    """CONNECT_ENV for the block, where the environment has not set them; only to join a cluster
    (a local Ray's processes would inherit them) and only for the connect (a Ray started later in
    this process likewise)."""
    added = [] if address == LOCAL else [name for name in CONNECT_ENV if name not in os.environ]
    os.environ.update({name: CONNECT_ENV[name] for name in added})
    try:
        yield
    finally:
        for name in added:
            os.environ.pop(name, None)


def _import_ray():
    try:
        import psutil  # noqa: F401  (the local Ray's processes reaped: _shutdown_local)
        import ray
    except ImportError as exc:
        raise ClusterError(f"--ray needs {exc.name or 'Ray'}, of an optional extra: {INSTALL}") from None
    return ray


@contextmanager
def _stderr_held():
    """File descriptor 2 into a temporary file for the block: Ray's C++ core writes its connect
    retries there, not through Python. Yields the file; the caller decides what to pass on."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        try:
            yield held
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)


def _connect(ray, address: str, workers: int | None) -> None:
    quiet = {"logging_level": logging.ERROR, "log_to_driver": False}
    sigterm = signal.getsignal(signal.SIGTERM)  # ray.init puts its own (sys.exit): the CLI's says what it kept
    note_ray_ran()
    try:
        if address == LOCAL:  # "local": a new Ray here, even with RAY_ADDRESS set
            before = _children()
            try:
                ray.init(address=LOCAL, num_cpus=workers, include_dashboard=False,
                         object_store_memory=OBJECT_STORE_BYTES, **quiet)
            except SystemExit:  # a SIGTERM while Ray starts: its own handler exits, silently, with 15
                _shutdown_local(ray, started_after=before)
                if callable(sigterm):
                    sigterm(signal.SIGTERM, None)  # the CLI's: raises, and it says what it kept (143)
                raise
            return
        with _stderr_held() as held:
            try:
                ray.init(address=address, **quiet)
            except (ConnectionError, ValueError, RuntimeError, TimeoutError) as exc:
                # ConnectionError: nothing answers there, or its token is not ours (AuthenticationError);
                # ValueError: not an address, or Ray Client without ray[client]
                ray.shutdown()  # what the failed connect left half made
                detail = " ".join(str(exc).split())
                raise ClusterError(f"--ray {address}: cannot connect: {detail}") from None
            held.seek(0)
            said = held.read()
        if said:
            sys.stderr.write(said.decode(errors="replace"))
    finally:
        if signal.getsignal(signal.SIGTERM) is not sigterm:
            signal.signal(signal.SIGTERM, sigterm)


@contextmanager
def session(address: str, workers: int | None):
    """Ray started (``local``) or joined (an ADDRESS) for the block; yields the most tasks to keep
    in flight. A ClusterError before anything is written when Ray is missing or does not answer."""
    if not address.strip():
        raise ClusterError("--ray: give `local` or a cluster's ADDRESS")
    with _connect_bounds(address):
        ray = _import_ray()
        _connect(ray, address, workers)
    try:
        yield ray, workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
    finally:
        if address == LOCAL:
            _shutdown_local(ray)
        else:
            ray.shutdown()  # a cluster is only left


#: how long (wall s) the local Ray's processes get to go after ray.shutdown, then after SIGTERM
REAP_S = (1.0, 5.0)


def _children() -> set:
    import psutil

    return {child.pid for child in psutil.Process().children()}


def _session_folder(ray) -> str | None:
    """The local Ray's session folder, once ray.init has made its node (None before that)."""
    worker = ray._private.worker
    node = getattr(worker.global_worker, "node", None) or getattr(worker, "_global_node", None)
    return node.get_session_dir_path() if node is not None else None


def _local_ray_processes(ray, started_after: set | None = None) -> list:
    """The processes of the Ray this process started: its children that name the Ray's session
    folder in their arguments (the GCS, the raylet, the monitors: each does) and all theirs (the
    raylet's agents and workers). Not every child: a program that runs campaigns in process may
    have its own, and a second local Ray has its own session folder. A Ray stopped while
    ray.init was still making its node has no session folder yet: then its processes are the
    children that appeared since ``started_after`` (the children before ray.init)."""
    import psutil

    try:
        session = _session_folder(ray)
    except AttributeError:  # a Ray whose internals moved: only what appeared during ray.init, if known
        session = None
    if session is None and started_after is None:
        return []
    mine = []
    for child in psutil.Process().children():
        with contextlib.suppress(psutil.Error):
            if (any(session in arg for arg in child.cmdline()) if session is not None
                    else child.pid not in started_after):
                mine += [child, *child.children(recursive=True)]
    return mine


def _shutdown_local(ray, started_after: set | None = None) -> None:
    """ray.shutdown, and no process of the local Ray left behind: it stops the processes it started
    (the GCS, the raylet), but the raylet's agents (DashboardAgent, RuntimeEnvAgent) find their
    parent gone only when they next look, up to a minute later, orphans of a campaign that has
    ended; so what is left of them after REAP_S[0] is terminated, and after REAP_S[1] more killed.
    ``started_after``: the children before ray.init, for a Ray stopped while it was starting."""
    import psutil

    procs = _local_ray_processes(ray, started_after)
    ray.shutdown()
    _, alive = psutil.wait_procs(procs, timeout=REAP_S[0])
    for proc in alive:
        with contextlib.suppress(psutil.Error):
            proc.terminate()
    _, alive = psutil.wait_procs(alive, timeout=REAP_S[1])
    for proc in alive:
        with contextlib.suppress(psutil.Error):
            proc.kill()


def run_shipped(task: Task, in_place: bool = False) -> tuple[dict, dict]:
    """Run one task: in a temporary folder of the worker's machine, returning its result and its
    files' bytes; or, ``in_place`` (a local Ray: the driver's disk), in its own folder, returning
    its result and no bytes."""
    from robocon.sim.match import run_files

    if in_place:
        return run_task(task), {}
    with tempfile.TemporaryDirectory(prefix="robocon-run-") as tmp:
        result = run_task(dataclasses.replace(task, out=tmp))
        files = {name: (Path(tmp) / name).read_bytes() for name in run_files() if (Path(tmp) / name).is_file()}
    return result, files


def _keep(task: Task, files: dict) -> None:
    folder = Path(task.out)
    folder.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        (folder / name).write_bytes(data)


@contextmanager
def _signal_exceptions_kept():
    """What the SIGTERM handler raises, raised as it was: a signal that arrives inside ray.wait or
    ray.get comes out as a plain KeyboardInterrupt (Ray's core checks for signals and raises its
    own), which would turn the CLI's SIGTERM (exit 143) into a SIGINT (130)."""
    previous = signal.getsignal(signal.SIGTERM)
    if not callable(previous):
        yield
        return
    raised = []

    def handler(signum, frame):
        try:
            previous(signum, frame)
        except BaseException as exc:
            raised.append(exc)
            raise

    signal.signal(signal.SIGTERM, handler)
    try:
        yield
    except KeyboardInterrupt as exc:
        if raised and exc is not raised[-1]:
            raise raised[-1] from None
        raise
    finally:
        signal.signal(signal.SIGTERM, previous)


#: how long an interrupted campaign waits for its running tasks to stop on their own (wall s)
CANCEL_GRACE_S = 10.0


def execute(ray, in_flight: int, tasks: list[Task], progress: bool = True, local: bool = False) -> list[dict]:
    """Run the tasks as Ray tasks, at most ``in_flight`` at once; the results in the tasks' order,
    each run's files in its folder (``local``: a local Ray's tasks run in it, on the same disk; a
    cluster's ship their files back). Ctrl-C (or a task that raises) cancels the rest: a local
    run stops as a match does, its files kept; a cluster's run in progress is lost with its
    worker's temporary folder."""
    from robocon.sim.progress import ProgressBar

    # one try a run, as on the pool: a worker that died (out of memory) is the run's failure, not a retry
    remote = ray.remote(num_cpus=1, max_retries=0)(run_shipped)
    if local:  # the tasks run in their own folders; the workers' working folder need not be the driver's
        tasks = [dataclasses.replace(t, out=str(Path(t.out).resolve())) for t in tasks]
    results = [None] * len(tasks)
    pending = {}  # ObjectRef -> the task's index
    queue = iter(range(len(tasks)))

    def submit() -> None:
        n = next(queue, None)
        if n is not None:
            pending[remote.remote(tasks[n], local)] = n

    try:
        with _signal_exceptions_kept(), ProgressBar(sum(t.duration_s for t in tasks), enabled=progress) as bar:
            for _ in range(in_flight):
                submit()
            done_s = 0.0
            while pending:
                (ref,), _ = ray.wait(list(pending), num_returns=1)
                n = pending.pop(ref)
                result, files = ray.get(ref)
                _keep(tasks[n], files)
                results[n] = result
                submit()
                done_s = run_finished(bar, tasks[n], result, done_s)
    except BaseException:
        # a KeyboardInterrupt in each running task first (Ray sends its worker SIGINT, which the
        # run's hub takes as a Ctrl-C: it stops at a quantum boundary and keeps its files), then,
        # after CANCEL_GRACE_S of wall time, the worker killed under what is still running
        # Only what has not finished is cancelled: Ray 2.61's core can abort the driver when a
        # cancel meets a task's reply being taken in ("Check failed: it != submissible_tasks_.end()
        # Tried to complete task that was not pending"; ray-project/ray#54798 mended the retry
        # side of that race, not this one). The finished tasks the loop had not yet taken are
        # most of that risk; a reply that comes between the wait and the cancel still meets it.
        # fetch_local=False: a cluster's finished task counts as finished where its result is.
        _, running = ray.wait(list(pending), num_returns=len(pending), timeout=0, fetch_local=False)
        for ref in running:
            ray.cancel(ref)
        _, running = ray.wait(running, num_returns=len(running), timeout=CANCEL_GRACE_S, fetch_local=False)
        for ref in running:
            ray.cancel(ref, force=True)
        raise
    return results

"""Evaluation sweeps and demonstration collection on a Ray cluster.

The driver (this process) opens the output folder exactly as ``m4d eval`` and ``m4d collect``
do, through the same Rust log and dataset writer: it refuses a folder that holds another run,
resumes one with ``resume=True``, and is the one writer of ``results.jsonl`` and of the
dataset's ``index.json``. Workers are Ray actors, one per CPU of the cluster, each of which
builds its own envs and GL context inside its process (no Rust object is ever pickled); they
are handed (task, agent, trial) episodes or collection seeds one at a time and send back the
episode's record as JSON, or the episode file's bytes. A record is appended as soon as it
arrives, so a driver killed at any point loses nothing finished; a worker killed mid-episode
loses only that episode, which is run again on another worker.

Per-seed records are those of ``m4d eval`` (and the episode files those of ``m4d collect``):
the same seeds give the same episodes wherever they run. Ray is an optional dependency
(``pip install 'm4diffuser[cluster]'``).

From the command line::

    python -m m4diffuser.cluster eval --address HOST:PORT --tasks reach-easy --agents expert --trials 50 --out DIR
    python -m m4diffuser.cluster collect --address HOST:PORT --task reach-easy --episodes 350 --out DIR
"""

from __future__ import annotations

import collections
import json
import os
import socket
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from m4diffuser import _core
from m4diffuser._sweep import TABLE_III_TASKS, agent_paths, finish_sweep
from m4diffuser.errors import ConfigError, EpisodeError

#: Environment variables handed to every worker: the GL backend and the checkpoint root.
FORWARDED_ENV = ("MUJOCO_GL", "M4D_CHECKPOINTS", "PYOPENGL_PLATFORM")

#: How often one episode is tried on a fresh worker after its worker died, before giving up.
MAX_ATTEMPTS = 3


def _ray() -> Any:
    try:
        import ray
    except ImportError:
        raise ConfigError("m4diffuser.cluster needs Ray: pip install 'm4diffuser[cluster]'") from None
    return ray


def connect(address: str = "local", num_cpus: int | None = None) -> None:
    """Connects this process to the Ray cluster at ``address`` (``"HOST:PORT"`` of a head
    started with ``ray start --head``, ``"auto"`` for the one this machine runs, or
    ``"local"`` to start a one-machine cluster in this process with ``num_cpus`` CPUs). The
    variables of :data:`FORWARDED_ENV` that are set here reach every worker. Does nothing when
    Ray is already initialised."""
    ray = _ray()
    if ray.is_initialized():
        return
    env_vars = {name: os.environ[name] for name in FORWARDED_ENV if name in os.environ}
    runtime_env = {"env_vars": env_vars} if env_vars else None
    if address == "local":
        ray.init(num_cpus=num_cpus, runtime_env=runtime_env, include_dashboard=False, log_to_driver=False)
        return
    _check_reachable(address)
    try:
        ray.init(address=address, runtime_env=runtime_env, log_to_driver=False)
    except ConnectionError as error:
        hint = ""
        if "auth" in str(error).lower():
            hint = (
                " (a cluster started with `ray start` checks a token: set RAY_AUTH_MODE=token here,"
                " with the head's token in ~/.ray/auth_token or RAY_AUTH_TOKEN)"
            )
        raise ConfigError(f"cannot reach the Ray cluster at {address!r}{hint}: {error}") from None


#: How long :func:`connect` waits for a head's port to answer before it gives up.
CONNECT_TIMEOUT_S = 10.0


def _check_reachable(address: str) -> None:
    """Refuses, within :data:`CONNECT_TIMEOUT_S`, a ``HOST:PORT`` whose port does not answer
    (Ray itself retries for minutes, deaf to SIGTERM, when nothing listens or the host is
    unknown). Other forms (``"auto"``, ``ray://...``) are left to Ray."""
    host, sep, port = address.rpartition(":")
    if not sep or not host or "/" in address or not port.isdigit():
        return
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as error:
        raise ConfigError(
            f"cannot reach the Ray cluster at {address!r}: nothing answered on port {port} of {host} "
            f"within {CONNECT_TIMEOUT_S:.0f} s ({error}); is its head running (`ray start --head --port {port}`)?"
        ) from None


def _worker_count(workers: int | None, jobs: int) -> int:
    ray = _ray()
    cpus = int(ray.cluster_resources().get("CPU", 0))
    if cpus < 1:
        raise ConfigError("the Ray cluster has no CPU to run a worker on")
    if workers is not None and workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    return max(1, min(workers or cpus, jobs))


class _SweepActor:
    """A worker of a sweep: its Rust sweep worker is made on first use, inside the actor."""

    def __init__(self, settings_json: str):
        self._settings = settings_json
        self._worker: Any = None

    def pid(self) -> int:
        return os.getpid()

    def run(self, task: str, agent: int, trial: int) -> str:
        if self._worker is None:
            self._worker = _core.SweepWorker(self._settings)
        return self._worker.run(task, agent, trial)


class _CollectActor:
    """A worker of a collection: its Rust collector (and env) is made on first use."""

    def __init__(self, spec_json: str):
        self._spec = spec_json
        self._collector: Any = None

    def pid(self) -> int:
        return os.getpid()

    def record(self, seed: int) -> tuple[bytes | None, bool, bool, int]:
        if self._collector is None:
            self._collector = _core.Collector(self._spec)
        return self._collector.record(seed)


def _run_jobs(
    actor_class: type,
    init_arg: str,
    method: str,
    jobs: Sequence[tuple[Any, ...]],
    workers: int,
    on_result: Callable[[tuple[Any, ...], Any], None],
) -> None:
    """Hands ``jobs`` to ``workers`` actors, one job at a time each, and passes every result
    to ``on_result`` as it arrives. A job whose worker died is queued again (first in line) on
    a fresh worker, up to :data:`MAX_ATTEMPTS` times; an error raised by the job itself ends
    the run with that error."""
    ray = _ray()
    remote = ray.remote(num_cpus=1, max_restarts=0, max_task_retries=0)(actor_class)
    queue = collections.deque(jobs)
    idle = [remote.remote(init_arg) for _ in range(workers)]
    in_flight: dict[Any, tuple[Any, tuple[Any, ...]]] = {}
    deaths: collections.Counter[tuple[Any, ...]] = collections.Counter()
    try:
        while queue or in_flight:
            while idle and queue:
                actor, job = idle.pop(), queue.popleft()
                in_flight[getattr(actor, method).remote(*job)] = (actor, job)
            (ready,), _ = ray.wait(list(in_flight), num_returns=1)
            actor, job = in_flight.pop(ready)
            try:
                result = ray.get(ready)
            except ray.exceptions.RayActorError as died:
                deaths[job] += 1
                if deaths[job] >= MAX_ATTEMPTS:
                    raise EpisodeError(f"job {job}: its worker died {deaths[job]} times (last: {died})") from None
                ray.kill(actor, no_restart=True)
                queue.appendleft(job)
                idle.append(remote.remote(init_arg))
                continue
            on_result(job, result)
            idle.append(actor)
    finally:
        for actor in idle + [a for a, _ in in_flight.values()]:
            ray.kill(actor, no_restart=True)


def evaluate(
    tasks: Iterable[str] | None = None,
    agents: Iterable[str] = ("expert",),
    trials: int = 50,
    seed: int = 100_000,
    controller: str = "rem-qp",
    object: str = "banana",
    placement: str = "nominal",
    out: str | os.PathLike[str] | None = None,
    resume: bool = False,
    address: str = "local",
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """The sweep of :func:`m4diffuser.evaluate` (and ``m4d eval``) on the Ray cluster at
    ``address`` (see :func:`connect`), one worker per cluster CPU (at most ``workers``).
    Records are appended to ``out/results.jsonl`` as they arrive; at the end ``out`` holds
    ``results.json``, ``table.md`` and ``success.png`` as ``m4d eval`` writes them. Returns
    the records in task, agent, trial order. ``progress(finished, total)`` is called after
    every episode."""

    if out is None:
        raise ValueError("a cluster sweep needs an output folder (out=...): it is where the records are kept")
    tasks = list(TABLE_III_TASKS if tasks is None else tasks)
    agents = list(agents)
    paths = agent_paths(agents)
    settings = json.dumps(
        {
            "tasks": tasks,
            "agents": [paths[a] for a in agents],
            "trials": trials,
            "spec": {
                "controller": controller,
                "object": object,
                "placement": placement,
                "seed_base": seed,
                "render": False,
                "image_size": 96,
            },
        }
    )
    log = _core.SweepLog(settings, os.fspath(out), resume)
    try:
        pending = [tuple(job) for job in log.pending()]
        total, finished = log.total, log.total - len(pending)
        if pending:
            connect(address)

            def on_result(job: tuple[Any, ...], record_json: str) -> None:
                nonlocal finished
                log.append(record_json)
                finished += 1
                if progress is not None:
                    progress(finished, total)

            _run_jobs(_SweepActor, settings, "run", pending, _worker_count(workers, len(pending)), on_result)
        return finish_sweep(os.fspath(out), json.loads(log.records_json()), tasks, agents, paths)
    finally:
        # the log holds the folder's lock: let it go now, even while a traceback keeps this frame
        log = None


def collect(
    task: str,
    episodes: int,
    out: str | os.PathLike[str],
    seed: int = 0,
    agent: str = "expert",
    controller: str = "rem-qp",
    object: str = "banana",
    placement: str = "nominal",
    size: int = 96,
    cameras: Sequence[str] = ("wrist", "front", "rear"),
    goal_noise: float = 0.0,
    driver: str | None = None,
    keep_failures: bool = False,
    resume: bool = False,
    address: str = "local",
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Records demonstrations of ``task`` for seeds ``seed .. seed + episodes`` as
    ``m4d collect`` does (the same options and the same episode files), on the Ray cluster at
    ``address``. Workers send each episode's file back; this process writes it and the index
    (one writer), so ``out`` needs to be on this machine only. With ``resume=True`` the seeds
    already in ``out`` are not recorded again. Returns the counts: ``episodes`` in the dataset,
    ``written`` now, ``failed`` (not kept), ``kept`` from before."""
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    if not 0 <= seed <= 2**64 - episodes:
        raise ValueError(f"seed={seed} with episodes={episodes}: episode seeds must lie in 0 to 2**64 - 1")
    spec = json.dumps(
        {
            "task": task,
            "agent": agent,
            "controller": controller,
            "object": object,
            "placement": placement,
            "size": size,
            "cameras": list(cameras),
            "goal_noise": goal_noise,
            "driver": driver,
            "keep_failures": keep_failures,
        }
    )
    log = _core.DatasetLog(spec, os.fspath(out), resume)
    try:
        pending = [(s,) for s in range(seed, seed + episodes) if not log.has(s)]
        counts = {"written": 0, "failed": 0, "kept": episodes - len(pending)}
        if pending:
            connect(address)

            def on_result(job: tuple[Any, ...], result: tuple[bytes | None, bool, bool, int]) -> None:
                episode = result[0]
                if episode is None:
                    counts["failed"] += 1
                else:
                    log.add(episode)
                    counts["written"] += 1
                if progress is not None:
                    progress(counts["kept"] + counts["written"] + counts["failed"], episodes)

            _run_jobs(_CollectActor, spec, "record", pending, _worker_count(workers, len(pending)), on_result)
        return {"episodes": len(log.seeds()), **counts}
    finally:
        # the writer holds the dataset's lock: let it go now, even while a traceback keeps this frame
        log = None


def _print_progress(started: float) -> Callable[[int, int], None]:
    def report(finished: int, total: int) -> None:
        print(f"{finished}/{total} episodes, {time.monotonic() - started:.1f} s", flush=True)

    return report


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m m4diffuser.cluster eval|collect ...``."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m m4diffuser.cluster", description=__doc__.split("\n\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--address", default="auto", help="the Ray head (HOST:PORT), 'auto', or 'local' (default: auto)")
    common.add_argument("--workers", type=int, default=None, help="at most this many workers (default: one per cluster CPU)")
    common.add_argument("--controller", default="rem-qp")
    common.add_argument("--object", default="banana")
    common.add_argument("--placement", default="nominal")
    common.add_argument("--out", required=True, help="output folder")
    common.add_argument("--resume", action="store_true", help="carry on the run in --out without redoing finished episodes")
    ev = commands.add_parser("eval", parents=[common], help="the sweep of m4d eval")
    ev.add_argument("--tasks", default=None, help="comma separated (default: the five tasks of Table III)")
    ev.add_argument("--agents", default="expert", help="comma separated")
    ev.add_argument("--trials", type=int, default=50)
    ev.add_argument("--seed", type=int, default=100_000)
    co = commands.add_parser("collect", parents=[common], help="the demonstration collection of m4d collect")
    co.add_argument("--task", required=True)
    co.add_argument("--episodes", type=int, required=True)
    co.add_argument("--seed", type=int, default=0)
    co.add_argument("--agent", default="expert")
    co.add_argument("--size", type=int, default=96)
    co.add_argument("--cameras", default="wrist,front,rear")
    co.add_argument("--goal-noise", type=float, default=0.0)
    co.add_argument("--driver", default=None)
    co.add_argument("--keep-failures", action="store_true")
    args = parser.parse_args(argv)
    started = time.monotonic()
    from m4diffuser.errors import M4DError

    try:
        if args.command == "eval":
            records = evaluate(
                tasks=None if args.tasks is None else args.tasks.split(","),
                agents=args.agents.split(","),
                trials=args.trials,
                seed=args.seed,
                controller=args.controller,
                object=args.object,
                placement=args.placement,
                out=args.out,
                resume=args.resume,
                address=args.address,
                workers=args.workers,
                progress=_print_progress(started),
            )
            with open(os.path.join(args.out, "table.md")) as table:
                print(table.read(), end="")
            print(f"{len(records)} episodes in {args.out}; {time.monotonic() - started:.1f} s wall")
        else:
            counts = collect(
                task=args.task,
                episodes=args.episodes,
                out=args.out,
                seed=args.seed,
                agent=args.agent,
                controller=args.controller,
                object=args.object,
                placement=args.placement,
                size=args.size,
                cameras=args.cameras.split(","),
                goal_noise=args.goal_noise,
                driver=args.driver,
                keep_failures=args.keep_failures,
                resume=args.resume,
                address=args.address,
                workers=args.workers,
                progress=_print_progress(started),
            )
            print(
                f"{args.out}: {counts['episodes']} episodes in the dataset ({counts['written']} written now, "
                f"{counts['failed']} failed and skipped, {counts['kept']} kept from before); "
                f"{time.monotonic() - started:.1f} s wall"
            )
    except (M4DError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

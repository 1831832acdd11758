"""The built-in task agents (scripted expert, decoupled planner), trained diffusion policies
and evaluation sweeps."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterable
from typing import Any

import gymnasium
import numpy as np

from m4diffuser import _core
from m4diffuser._sweep import (
    BUILTIN_AGENTS,
    POLICY_AGENTS,
    TABLE_III_TASKS,
    agent_paths,
    checkpoint_root,
    finish_sweep,
)
from m4diffuser.env import PROPRIO_FIELDS
from m4diffuser.errors import ConfigError


def resolve_agent(name: str, task: str | None = None) -> str:
    """The name ``m4d eval`` would use for agent ``name`` in ``task``: built-in names as they
    are, a policy name as the path of its checkpoint folder (under ``M4D_CHECKPOINTS``, else the
    checkpoints shipped with the source tree), any other string as a checkpoint path. Given a
    task, the path is that of the checkpoint acting in it (a policy may have one per task)."""
    if name in BUILTIN_AGENTS:
        return name
    if name in POLICY_AGENTS:
        name = str(checkpoint_root() / name)
    return str(_core.checkpoint_dir(name, task))


class Agent:
    """A built-in agent (``"expert"`` or ``"planner"``) acting in a task env.

    Both read the simulator's state, so an agent is bound to the env it was made for; ``act``
    ignores the observation it is given and returns the flat action for the env's current
    state. Call :meth:`reset` after every ``env.reset``. Unknown names, envs without a task and
    envs in another action mode than the agent's raise :class:`m4diffuser.ConfigError`.
    """

    def __init__(self, name: str, env: gymnasium.Env):
        self._env = env.unwrapped._env
        self._agent = _core.Agent(name, self._env)

    @property
    def name(self) -> str:
        """The agent's name."""
        return self._agent.name

    @property
    def action_mode(self) -> str:
        """The action mode the agent sends."""
        return self._agent.action_mode

    def reset(self, seed: int | None = None) -> None:
        """Starts a new episode."""
        self._agent.reset(_seed(seed))

    def act(self, obs: Any = None) -> np.ndarray:
        """The action for the env's current state."""
        return self._agent.act(self._env)

    __call__ = act


class PolicyAgent:
    """A trained diffusion policy (``"m4diffuser"``, ``"dp-multi-remqp"``, ``"dp-multi"``,
    ``"dp-single"`` or the path of a checkpoint folder written by ``m4d train``).

    It acts on observation dicts alone (camera images of its ``views`` at ``image_size`` and
    the proprioception), so it works with any env or vector-env copy that renders them. It keeps
    an observation history and a queue of actions from its last sampled chunk: call
    :meth:`reset` after every ``env.reset``. A policy trained per task (a folder with one
    checkpoint per task) needs the ``task``, taken from ``env`` when one is given. Given an
    ``env``, its cameras, image size and action mode are checked up front
    (:class:`m4diffuser.ConfigError` if they do not fit).
    """

    def __init__(self, name: str, env: gymnasium.Env | None = None, task: str | None = None):
        if task is None and env is not None:
            task = env.unwrapped.config["task"]
        self._policy = _core.Policy(name, resolve_agent(name, task))
        if env is not None:
            self._check(env.unwrapped.config)

    def _check(self, config: dict[str, Any]) -> None:
        problems = []
        if not (config["render"] and config["observe_images"]):
            problems.append("the env does not render camera images (render=True)")
        missing = [v for v in self.views if v not in config["cameras"]]
        if missing:
            problems.append(f"the env lacks the cameras {missing}")
        size = self.image_size
        if (config["image_width"], config["image_height"]) != (size, size):
            problems.append(
                f"the env renders {config['image_width']}x{config['image_height']} images, not {size}x{size} (image_size={size})"
            )
        if config["action_mode"] != self.action_mode:
            problems.append(f"it sends '{self.action_mode}' actions but the env's action_mode is '{config['action_mode']}'")
        if problems:
            raise ConfigError(f"policy '{self.name}' does not fit the env: " + "; ".join(problems))

    @property
    def name(self) -> str:
        """The agent's name."""
        return self._policy.name

    @property
    def action_mode(self) -> str:
        """The action mode the policy sends."""
        return self._policy.action_mode

    @property
    def views(self) -> list[str]:
        """The camera views it reads, in order."""
        return self._policy.views

    @property
    def image_size(self) -> int:
        """The side of the square camera images it reads (px)."""
        return self._policy.image_size

    @property
    def config(self) -> dict[str, Any]:
        """The config it was trained with."""
        return json.loads(self._policy.config_json)

    def reset(self, seed: int | None = None) -> None:
        """Starts a new episode (the sampling noise restarts from ``seed``)."""
        self._policy.reset(_seed(seed))

    def act(self, obs: dict[str, Any]) -> np.ndarray:
        """The next action for observation ``obs`` (a dict as the envs return it)."""
        try:
            images = [_uint8_image(obs["rgb"][view], view) for view in self.views]
            proprio = np.concatenate([np.asarray(obs[k], dtype=np.float64).reshape(-1) for k in PROPRIO_FIELDS])
        except KeyError as missing:
            raise ValueError(f"policy '{self.name}' needs the observation field {missing}") from None
        if not np.all(np.isfinite(proprio)):
            bad = next(k for k in PROPRIO_FIELDS if not np.all(np.isfinite(np.asarray(obs[k], dtype=np.float64))))
            raise ValueError(f"observation field '{bad}' holds a non-finite value: {np.asarray(obs[bad]).tolist()}")
        return self._policy.act(images, proprio)

    __call__ = act


def make_agent(name: str, env: gymnasium.Env) -> Agent | PolicyAgent:
    """The agent ``name`` for ``env``: a built-in :class:`Agent` (``"expert"``,
    ``"planner"``) or a trained :class:`PolicyAgent` (a policy name or checkpoint path)."""
    if name in BUILTIN_AGENTS:
        return Agent(name, env)
    return PolicyAgent(name, env)


def _seed(seed: int | None) -> int:
    """An episode seed: None as 0, else a whole number in 0 to 2**64 - 1 (ValueError otherwise)."""
    if seed is None:
        return 0
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) < 2**64:
        raise ValueError(f"seed must be a whole number in 0 to 2**64 - 1, got {seed!r}")
    return int(seed)


def _uint8_image(image: Any, view: str) -> np.ndarray:
    """A camera image as uint8 without a silent cast: uint8 arrays as they are; integer or
    float arrays only when every value is a whole number in 0 to 255 (ValueError naming the
    view otherwise: a float image on [0, 1] or an int64 one would be wrapped or truncated)."""
    array = np.asarray(image)
    if array.dtype == np.uint8:
        return np.ascontiguousarray(array)
    if array.dtype.kind not in "iuf":
        raise ValueError(f"image '{view}': expected uint8 pixels, got dtype {array.dtype}")
    if array.size and not (
        np.all(np.isfinite(array)) and array.min() >= 0 and array.max() <= 255 and np.all(array == np.round(array))
    ):
        raise ValueError(
            f"image '{view}': expected uint8 pixels (whole numbers 0 to 255); got dtype {array.dtype} with values "
            f"from {array.min()} to {array.max()}"
        )
    return np.ascontiguousarray(array, dtype=np.uint8)


def _names(option: str, value: str | Iterable[str]) -> list[str]:
    """A list of names from one name or an iterable of them (a lone string is one name, not its
    letters); a name given twice or a non-string is refused, naming it."""
    names = [value] if isinstance(value, str) else list(value)
    for k, name in enumerate(names):
        if not isinstance(name, str):
            raise ValueError(f"{option}: {name!r} is not a name")
        if name in names[:k]:
            raise ValueError(f"{option}: {name!r} is listed twice; expected each once")
    if not names:
        raise ValueError(f"{option}: expected at least one name")
    return names


def evaluate(
    tasks: Iterable[str] | None = None,
    agents: Iterable[str] = ("expert",),
    trials: int = 50,
    seed: int = 100_000,
    controller: str = "rem-qp",
    object: str = "banana",
    placement: str = "nominal",
    jobs: int = 2,
    out: str | os.PathLike[str] | None = None,
    resume: bool = False,
    cluster: str | None = None,
) -> list[dict[str, Any]]:
    """Runs tasks x agents x trials (trial ``k`` with seed ``seed + k``) on ``jobs`` threads:
    the sweep of ``m4d eval``, in Rust with the GIL released. Returns one record per episode,
    as ``m4d eval`` writes them to ``results.json`` (task, agent, trial, seed, success,
    collided, collision_pairs, steps, sim_time, truncation, final_phase, base_path,
    qp_failures, and the episode's wall-clock ``wall_s``), in the order of ``tasks``, then
    ``agents``, then trials. Agents are built-in names, trained policy names or checkpoint
    paths; policies get camera images at their size. Given ``out``, the sweep's log is kept
    there, ``resume=True`` carries on an interrupted sweep, and the folder ends with
    ``results.json``, ``table.md`` and ``success.png`` as ``m4d eval`` writes them; without
    it, a temporary folder is used. Given ``cluster`` (a Ray address, see
    :func:`m4diffuser.cluster.connect`), the episodes run on that cluster's workers, one per
    CPU, instead of ``jobs`` threads here (``out`` is then needed)."""
    tasks = _names("tasks", TABLE_III_TASKS if tasks is None else tasks)
    agents = _names("agents", agents)
    for name, value in (("trials", trials), ("jobs", jobs), ("seed", seed)):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{name} must be a whole number, got {value!r}")
    if trials < 1 or not 1 <= jobs <= 256:
        raise ValueError(f"trials must be at least 1 and jobs 1 to 256, got trials={trials}, jobs={jobs}")
    if not 0 <= seed <= 2**64 - trials:
        raise ValueError(f"seed={seed} with trials={trials}: trial seeds must lie in 0 to 2**64 - 1")
    if cluster is not None:
        from m4diffuser import cluster as ray_cluster

        return ray_cluster.evaluate(tasks, agents, trials, seed, controller, object, placement, out, resume, address=cluster)
    paths = agent_paths(agents)

    def sweep(folder: str) -> list[dict[str, Any]]:
        records = json.loads(
            _core.run_sweep(tasks, list(paths.values()), trials, seed, controller, object, placement, jobs, folder, resume)
        )
        return finish_sweep(folder, records, tasks, agents, paths)

    if out is not None:
        return sweep(os.fspath(out))
    with tempfile.TemporaryDirectory(prefix="m4d-evaluate-") as folder:
        return sweep(folder)

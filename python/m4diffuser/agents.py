"""The built-in task agents (scripted expert, decoupled planner) and evaluation sweeps."""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Iterable

import gymnasium
import numpy as np

from m4diffuser import _core

#: The five tasks of the paper's Table III, in its row order.
TABLE_III_TASKS = ("reach-easy", "reach-kitchen", "pick-place-easy", "pick-place-kitchen", "open-door-kitchen")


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
        self._agent.reset(0 if seed is None else int(seed))

    def act(self, obs: Any = None) -> np.ndarray:
        """The action for the env's current state."""
        return self._agent.act(self._env)

    __call__ = act


def make_agent(name: str, env: gymnasium.Env) -> Agent:
    """The built-in agent ``name`` for ``env`` (see :class:`Agent`)."""
    return Agent(name, env)


def evaluate(
    tasks: Iterable[str] | None = None,
    agents: Iterable[str] = ("expert",),
    trials: int = 50,
    seed: int = 100_000,
    controller: str = "rem-qp",
    object: str = "banana",
    placement: str = "nominal",
    jobs: int = 2,
) -> list[dict[str, Any]]:
    """Runs tasks x agents x trials (trial ``k`` with seed ``seed + k``) on ``jobs`` threads
    and returns one record per episode, as ``m4d eval`` writes them to ``results.json``: task,
    agent, trial, seed, success, collided, collision_pairs, steps, sim_time, truncation,
    final_phase, base_path, qp_failures. The episodes run in Rust with the GIL released."""
    tasks = list(TABLE_III_TASKS if tasks is None else tasks)
    agents = list(agents)
    if trials < 1 or jobs < 1:
        raise ValueError(f"trials and jobs must be at least 1, got trials={trials}, jobs={jobs}")
    modes = {agent: _core.agent_action_mode(agent) for agent in agents}

    def run(job: tuple[str, str, int]) -> dict[str, Any]:
        task, agent, trial = job
        config = {"task": task, "object": object, "placement": placement, "action_mode": modes[agent], "render": False}
        outcome = json.loads(_core.run_agent_episode(json.dumps(config), agent, seed + trial, controller))
        return {"task": task, "agent": agent, "trial": trial, **outcome}

    jobs_list = [(task, agent, trial) for task in tasks for agent in agents for trial in range(trials)]
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(run, jobs_list))

"""A native vector env: copies of one environment stepped together in Rust threads, with the
GIL released while they run, following Gymnasium's vector API (next-step autoreset)."""

from __future__ import annotations

import json
from typing import Any

import gymnasium
import numpy as np
from gymnasium.vector.utils import batch_space

from m4diffuser import _core
from m4diffuser.env import M4DEnv, as_actions, observation_space
from m4diffuser.errors import ConfigError


class M4DVectorEnv(gymnasium.vector.VectorEnv):
    """``num_envs`` copies of an :class:`m4diffuser.M4DEnv` configuration, one Rust thread each."""

    def __init__(
        self,
        num_envs: int,
        max_episode_steps: int | None = None,
        controller: str | None = None,
        image_size: int | None = None,
        **config: Any,
    ):
        if image_size is not None:
            config.setdefault("image_width", image_size)
            config.setdefault("image_height", image_size)
        if max_episode_steps is not None:
            config["max_episode_steps"] = max_episode_steps
        # one single env describes the spaces; it is closed at once
        probe = M4DEnv(controller=controller, **{**config, "render": False})
        single_config = {
            **probe.config,
            "render": config.get("render", True),
            "observe_images": config.get("observe_images", True),
        }
        probe.close()
        self._vec = _core.VecEnv(json.dumps(single_config), num_envs, controller)
        self.num_envs = num_envs
        self.single_observation_space = observation_space(single_config)
        self.single_action_space = probe.action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.metadata = {"autoreset_mode": gymnasium.vector.AutoresetMode.NEXT_STEP, "render_modes": []}
        self._rngs = [gymnasium.utils.seeding.np_random(i)[0] for i in range(num_envs)]

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        if options:
            raise ConfigError(f"reset options are not supported yet: {sorted(options)}")
        if seed is None:
            seeds = [int(s) for s in np.random.default_rng().integers(0, 2**63 - 1, self.num_envs)]
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            if len(seed) != self.num_envs:
                raise ConfigError(f"{len(seed)} seeds for {self.num_envs} envs")
            seeds = [int(s) for s in seed]
        # the episode seeds M4DEnv draws: each env's np_random, seeded like gymnasium's
        self._rngs = [gymnasium.utils.seeding.np_random(s)[0] for s in seeds]
        obs, infos = self._vec.reset([self._draw(i) for i in range(self.num_envs)])
        return obs, self._with_object_arrays(infos)

    @staticmethod
    def _with_object_arrays(infos: dict[str, Any]) -> dict[str, Any]:
        for key in ("phase", "truncation", "action_clipped"):
            values = infos[key]
            array = np.empty(len(values), dtype=object)
            array[:] = values
            infos[key] = array
        return infos

    def _draw(self, i: int) -> int:
        return int(self._rngs[i].integers(0, 2**63 - 1))

    def step(self, actions):
        values = as_actions(actions, self.action_space.shape, "one action row per env")
        pending = self._vec.pending_reset
        reset_seeds = [self._draw(i) if pending[i] else 0 for i in range(self.num_envs)]
        obs, rewards, terminated, truncated, infos = self._vec.step(values, reset_seeds)
        return obs, rewards, terminated, truncated, self._with_object_arrays(infos)

    def close_extras(self, **kwargs):
        # a construction that failed leaves no native env to close
        vec = getattr(self, "_vec", None)
        if vec is not None:
            vec.close()


def make_vec(env_id: str, num_envs: int, **kwargs: Any) -> M4DVectorEnv:
    """A native vector env of a registered ``m4diffuser/...`` id."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
        raise ValueError(f"num_envs must be a whole number of at least 1, got {num_envs!r}")
    spec = gymnasium.spec(env_id)
    if spec.entry_point != "m4diffuser.env:M4DEnv":
        raise ConfigError(f"{env_id} is not an m4diffuser environment")
    options = {**spec.kwargs, **kwargs}
    options.setdefault("max_episode_steps", spec.max_episode_steps)
    return M4DVectorEnv(num_envs, **options)

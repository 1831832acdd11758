"""Gymnasium environments over the Rust ``m4diffuser._core.Env``."""

from __future__ import annotations

import json
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from m4diffuser import _core
from m4diffuser.errors import ActionError, ConfigError

#: Observation fields of the proprioceptive part and their sizes.
PROPRIO_FIELDS = dict(_core.proprio_layout())


def as_actions(action, shape: tuple[int, ...], layout: str) -> np.ndarray:
    """``action`` as a contiguous float64 array of ``shape``, or an :class:`ActionError`.

    Only real numbers are actions: strings (even numeric ones), complex numbers and objects are
    refused rather than converted.
    """
    try:
        raw = np.asarray(action)
    except (TypeError, ValueError) as error:
        raise ActionError(f"action cannot be read as an array: {error}") from None
    if raw.dtype.kind not in "biuf":
        raise ActionError(f"action has dtype {raw.dtype} ({raw.dtype.kind!r}), expected real numbers ({layout})")
    values = raw.astype(np.float64, copy=False)
    if values.shape != shape:
        raise ActionError(f"action has shape {values.shape}, expected {shape} ({layout})")
    return np.ascontiguousarray(values)


def check_config_numbers(config: dict[str, Any], prefix: str = "") -> None:
    """Raises :class:`ConfigError` naming the first NaN or infinite number in ``config``
    (JSON, which carries the config to Rust, has no such numbers)."""
    for key, value in config.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            check_config_numbers(value, f"{name}.")
        elif isinstance(value, float) and not np.isfinite(value):
            raise ConfigError(f"{name} = {value}: expected a finite number")
        elif isinstance(value, (list, tuple)):
            for k, item in enumerate(value):
                if isinstance(item, float) and not np.isfinite(item):
                    raise ConfigError(f"{name}[{k}] = {item}: expected a finite number")


def observation_space(c: dict[str, Any]) -> spaces.Dict:
    """The observation space of an env with the Rust ``EnvConfig`` ``c``."""
    fields: dict[str, spaces.Space] = {}
    if c["render"] and c["observe_images"]:
        shape = (c["image_height"], c["image_width"], 3)
        fields["rgb"] = spaces.Dict({name: spaces.Box(0, 255, shape, dtype=np.uint8) for name in c["cameras"]})
    for name, size in PROPRIO_FIELDS.items():
        fields[name] = spaces.Box(-np.inf, np.inf, (size,), dtype=np.float64)
    if c["lidar"]:
        fields["lidar"] = spaces.Box(0.0, np.inf, (2 * c["lidar_beams"],), dtype=np.float32)
    return spaces.Dict(fields)


def _render_size(width: Any, height: Any, buffer: tuple[int, int]) -> tuple[int, int]:
    """``render()``'s frame size, checked at construction: whole numbers from 1 px to the
    model's offscreen buffer (:class:`ConfigError` naming the argument otherwise)."""
    size = []
    for name, value, largest in (("render_width", width, buffer[0]), ("render_height", height, buffer[1])):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 1 <= value <= largest:
            raise ConfigError(
                f"{name}={value!r}: expected a whole number of pixels from 1 to {largest} (the scene's offscreen buffer)"
            )
        size.append(int(value))
    return size[0], size[1]


class M4DEnv(gymnasium.Env):
    """The simulated DARKO robot in one of the shipped scenes, as a Gymnasium environment.

    Keyword arguments are fields of the Rust ``EnvConfig`` (``scene``, ``object``,
    ``action_mode``, ``cameras``, ``image_width``, ``image_height``, ``profile``, ``lidar`` ...);
    ``image_size`` sets both image sides and ``controller`` names a whole-body controller preset
    (``baseline``, ``elim-slacks``, ``baseline-icn``, ``rem-qp``) for the ``ee_goal`` and
    ``ee_twist`` action modes. Unknown names raise :class:`m4diffuser.ConfigError`.
    ``render()`` (``render_mode="rgb_array"``) returns the scene's third-person camera at
    ``render_width`` x ``render_height`` px (at most the scene's offscreen buffer, 1280 x 960),
    with the robot's cameras beside it when ``render_robot_cameras=True``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        render_mode: str | None = None,
        controller: str | None = None,
        image_size: int | None = None,
        render_width: int = 640,
        render_height: int = 480,
        render_robot_cameras: bool = False,
        **config: Any,
    ):
        if render_mode not in (None, "rgb_array"):
            raise ConfigError(f"render_mode={render_mode!r} is not supported; valid: None, 'rgb_array'")
        self._render_robot_cameras = bool(render_robot_cameras)
        if image_size is not None:
            config.setdefault("image_width", image_size)
            config.setdefault("image_height", image_size)
        # episode limits belong to the TimeLimit wrapper (max_episode_steps at registration)
        config.setdefault("max_episode_steps", 10**9)
        self.render_mode = render_mode
        check_config_numbers(config)
        self._env = _core.Env(json.dumps(config), controller)
        self._config = json.loads(self._env.config_json())
        self._render_size = _render_size(render_width, render_height, self._env.offscreen_size())
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self._env.env_dt)}
        low, high = self._env.action_bounds()
        self.action_space = spaces.Box(low=low, high=high, dtype=np.float64)
        self.observation_space = observation_space(self._config)

    @property
    def config(self) -> dict[str, Any]:
        """The effective Rust ``EnvConfig``."""
        return dict(self._config)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if options:
            raise ConfigError(f"reset options are not supported yet: {sorted(options)}")
        episode_seed = int(self.np_random.integers(0, 2**63 - 1))
        return self._env.reset(episode_seed)

    def step(self, action):
        return self._env.step(as_actions(action, self.action_space.shape, self._env.action_layout))

    def render(self):
        """The scene's third-person camera at ``render_width`` x ``render_height`` (as
        Gymnasium's MuJoCo envs render), with the robot's cameras beside it, scaled to its
        height, when the env was made with ``render_robot_cameras=True`` (and renders them)."""
        if self.render_mode != "rgb_array":
            return None
        frame = self._env.render_view(*self._render_size)
        if not self._render_robot_cameras:
            return frame
        height = frame.shape[0]
        views = [frame]
        for image in self._env.render():
            rows = np.arange(height) * image.shape[0] // height
            cols = np.arange(height * image.shape[1] // image.shape[0]) * image.shape[0] // height
            views.append(image[rows][:, cols])
        return np.concatenate(views, axis=1)

    def mujoco_model(self) -> bytes:
        """The compiled model in MuJoCo's binary format (MJB), with the visual profile and
        hidden geoms as this env draws them:
        ``mujoco.MjModel.from_binary_path("env.mjb", {"env.mjb": env.mujoco_model()})``."""
        return self._env.mujoco_model()

    def mujoco_state(self) -> np.ndarray:
        """The full physics state (``mjSTATE_INTEGRATION``), for ``mujoco.mj_setState`` on a
        copy of :meth:`mujoco_model`: MuJoCo's own tools (``mujoco.Renderer``, the viewer) then
        show this env's scene as it is."""
        return self._env.mujoco_state()

    def close(self):
        self._env.close()

"""Type stubs of the Rust extension module ``m4diffuser._core``."""

import os
from typing import Any, Self, TypeAlias, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "__version__",
    "scenes",
    "controller_presets",
    "builtin_agents",
    "policy_agents",
    "tasks",
    "table_iii_tasks",
    "proprio_layout",
    "default_config_json",
    "episode_steps",
    "run_wbc_episode",
    "run_sweep",
    "write_sweep_report",
    "dataset_index",
    "read_episode",
    "proprio_value_names",
    "checkpoint_dir",
    "Agent",
    "SweepLog",
    "SweepWorker",
    "DatasetLog",
    "Collector",
    "Policy",
    "Env",
    "VecEnv",
    "M4DError",
    "ConfigError",
    "RenderError",
    "EpisodeError",
]

__version__: str

class M4DError(Exception): ...
class ConfigError(M4DError): ...
class RenderError(M4DError): ...
class EpisodeError(M4DError): ...

def scenes() -> list[str]:
    """Names of the scenes the package ships."""

def controller_presets() -> list[str]:
    """Names of the whole-body controller presets."""

def builtin_agents() -> list[str]:
    """Names of the built-in agents (any other agent name is a trained policy)."""

def policy_agents() -> list[str]:
    """Names of the trained policies of Table III, shipped under ``checkpoints/<name>``."""

def tasks() -> list[str]:
    """Names of every registered task, in the order of registration."""

def table_iii_tasks() -> list[str]:
    """Names of the five tasks of Table III, in its row order."""

def proprio_layout() -> list[tuple[str, int]]:
    """The proprioception fields in the order policies read them, with their lengths."""

def default_config_json() -> str:
    """The default env configuration as JSON."""

def episode_steps(config_json: str) -> int:
    """The env steps an episode of this configuration lasts (its task's or scene's time limit)."""

def run_wbc_episode(controller: str, seed: int, object: str = "banana") -> dict[str, Any]:
    """One episode of the four-phase controller benchmark (Tables I and II): its metrics."""

_Obs: TypeAlias = dict[str, Any]
_Info: TypeAlias = dict[str, Any]

@final
class Env:
    """A simulated scene with the DARKO robot; one per thread or process."""

    def __new__(cls, config_json: str = "{}", controller: str | None = None) -> Self: ...
    def config_json(self) -> str: ...
    def reset(self, seed: int) -> tuple[_Obs, _Info]: ...
    def step(self, action: npt.NDArray[np.float64]) -> tuple[_Obs, float, bool, bool, _Info]: ...
    def render(self) -> list[npt.NDArray[np.uint8]]: ...
    def render_view(self, width: int, height: int, camera: str = ...) -> npt.NDArray[np.uint8]: ...
    def close(self) -> None: ...
    @property
    def closed(self) -> bool: ...
    def action_bounds(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    @property
    def action_layout(self) -> str: ...
    @property
    def env_dt(self) -> float: ...
    def offscreen_size(self) -> tuple[int, int]: ...
    def mujoco_model(self) -> bytes: ...
    def mujoco_state(self) -> npt.NDArray[np.float64]: ...
    def state(self) -> dict[str, Any]: ...

@final
class VecEnv:
    """Envs stepped together, each on its own Rust thread, with the GIL released."""

    def __new__(cls, config_json: str, num_envs: int, controller: str | None = None) -> Self: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def pending_reset(self) -> list[bool]: ...
    def reset(self, seeds: list[int]) -> tuple[_Obs, _Info]: ...
    def step(
        self, actions: npt.NDArray[np.float64], reset_seeds: list[int]
    ) -> tuple[_Obs, npt.NDArray[np.float64], npt.NDArray[np.bool_], npt.NDArray[np.bool_], _Info]: ...
    def close(self) -> None: ...

def checkpoint_dir(name: str, task: str | None = None) -> str:
    """The checkpoint of a policy name (under ``M4D_CHECKPOINTS`` or ``checkpoints/``) or path
    that acts in ``task`` (a folder of one checkpoint per task needs the task)."""

def run_sweep(
    tasks: list[str],
    agents: list[str],
    trials: int,
    seed: int,
    controller: str,
    object: str,
    placement: str,
    jobs: int,
    out: str,
    resume: bool,
) -> str:
    """The evaluation sweep of ``m4d eval`` into the folder ``out``, run with the GIL released:
    every record as JSON."""

@final
class Policy:
    """A trained diffusion policy loaded from a checkpoint folder."""

    def __new__(cls, name: str, path: str) -> Self: ...
    @property
    def name(self) -> str: ...
    @property
    def action_mode(self) -> str: ...
    @property
    def views(self) -> list[str]: ...
    @property
    def image_size(self) -> int: ...
    @property
    def config_json(self) -> str: ...
    def reset(self, seed: int) -> None: ...
    def act(self, images: list[npt.NDArray[np.uint8]], proprio: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...

@final
class Agent:
    """A built-in agent (expert, planner) bound to the task env it was made for."""

    def __new__(cls, name: str, env: Env) -> Self: ...
    @property
    def name(self) -> str: ...
    @property
    def action_mode(self) -> str: ...
    def reset(self, seed: int) -> None: ...
    def act(self, env: Env) -> npt.NDArray[np.float64]: ...

def write_sweep_report(out: str | os.PathLike[str], records_json: str, tasks: list[str], agents: list[str]) -> str:
    """Writes ``results.json``, ``table.md`` and ``success.png`` of the records into ``out``
    as ``m4d eval`` does; returns the table."""

@final
class SweepLog:
    """A sweep folder opened by a cluster driver: the episodes left and the log records are
    appended to."""

    def __new__(cls, settings_json: str, out: str | os.PathLike[str], resume: bool) -> Self: ...
    def pending(self) -> list[tuple[str, int, int]]: ...
    @property
    def total(self) -> int: ...
    def append(self, record_json: str) -> None: ...
    def records_json(self) -> str: ...

@final
class SweepWorker:
    """A cluster worker's side of a sweep: runs episodes, returns their records as JSON."""

    def __new__(cls, settings_json: str) -> Self: ...
    def run(self, task: str, agent: int, trial: int) -> str: ...

@final
class DatasetLog:
    """A dataset folder opened by a cluster driver, the one writer of its index."""

    def __new__(cls, spec_json: str, out: str | os.PathLike[str], resume: bool) -> Self: ...
    def has(self, seed: int) -> bool: ...
    def seeds(self) -> list[int]: ...
    def add(self, episode: bytes) -> int: ...

@final
class Collector:
    """A cluster worker's side of a collection: records episodes, returns their files' bytes."""

    def __new__(cls, spec_json: str) -> Self: ...
    def record(self, seed: int) -> tuple[bytes | None, bool, bool, int]: ...

def dataset_index(dir: str | os.PathLike[str]) -> str:
    """The checked ``index.json`` of a recorded dataset, as JSON."""

def read_episode(dir: str | os.PathLike[str], seed: int) -> dict[str, Any]:
    """Episode ``seed`` of a recorded dataset, checked against its checksum: ``meta`` (JSON),
    ``rgb`` (camera -> steps x H x W x 3), ``proprio``, ``ee_goal``, ``joint_velocity``, ``phase``."""

def proprio_value_names() -> list[str]:
    """The names of the 19 proprioception values of a recorded step."""

"""m4diffuser: the simulated DARKO mobile manipulator from Python.

The environments, controllers and policies are implemented in Rust (``m4diffuser._core``);
this package wraps them as Gymnasium environments registered as ``m4diffuser/<Name>-v0``.
"""

# first: loads the installed mujoco package's libmujoco, which the extension links
from m4diffuser import _mujoco_library  # noqa: F401
from m4diffuser._core import __version__, controller_presets, run_wbc_episode, scenes
from m4diffuser.agents import POLICY_AGENTS, TABLE_III_TASKS, Agent, PolicyAgent, evaluate, make_agent
from m4diffuser.env import M4DEnv
from m4diffuser.errors import ActionError, ConfigError, EpisodeError, M4DError, RenderError
from m4diffuser.registration import ENVIRONMENTS, register_all
from m4diffuser.vector import M4DVectorEnv, make_vec

register_all()

__all__ = [
    "__version__",
    "scenes",
    "controller_presets",
    "run_wbc_episode",
    "M4DEnv",
    "Agent",
    "PolicyAgent",
    "POLICY_AGENTS",
    "make_agent",
    "evaluate",
    "TABLE_III_TASKS",
    "M4DVectorEnv",
    "make_vec",
    "ENVIRONMENTS",
    "M4DError",
    "ConfigError",
    "RenderError",
    "EpisodeError",
    "ActionError",
]

"""Registration of the environments with Gymnasium as ``m4diffuser/<Name>-v0``."""

import json

import gymnasium

from m4diffuser import _core


def _camel_case(task: str) -> str:
    """``pick-place-easy`` -> ``PickPlaceEasy``."""
    return "".join(part.capitalize() for part in task.split("-"))


#: The keyword arguments each registered id stands for: the two scenes, and every task of the
#: Rust task registry (``_core.tasks()``). The task ids default to the paper's hybrid action
#: space (``ee_goal`` through ReM-QP); pass ``action_mode="joint_velocity"`` for the Diffusion
#: Policy baseline's.
_KWARGS = {
    "m4diffuser/TwoTable-v0": {"scene": "two_table"},
    "m4diffuser/Kitchen-v0": {"scene": "kitchen"},
    "m4diffuser/TwoTableEeGoal-v0": {"scene": "two_table", "action_mode": "ee_goal"},
    "m4diffuser/KitchenEeGoal-v0": {"scene": "kitchen", "action_mode": "ee_goal"},
    **{f"m4diffuser/{_camel_case(task)}-v0": {"task": task, "action_mode": "ee_goal"} for task in _core.tasks()},
}

#: Registered ids: their keyword arguments and their episode length in 10 Hz steps (the task's
#: time limit, or a scene's, as the Rust ``EnvConfig`` defines it).
ENVIRONMENTS = {env_id: (kwargs, _core.episode_steps(json.dumps(kwargs))) for env_id, kwargs in _KWARGS.items()}


def register_all() -> None:
    """Registers every id once; later calls do nothing."""
    for env_id, (kwargs, max_episode_steps) in ENVIRONMENTS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point="m4diffuser.env:M4DEnv", max_episode_steps=max_episode_steps, kwargs=kwargs)

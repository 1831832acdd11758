"""Registration of the environments with Gymnasium as ``m4diffuser/<Name>-v0``."""

import json

import gymnasium

from m4diffuser import _core

#: The keyword arguments each registered id stands for. The task ids default to the paper's
#: hybrid action space (``ee_goal`` through ReM-QP); pass ``action_mode="joint_velocity"`` for
#: the Diffusion Policy baseline's.
_KWARGS = {
    "m4diffuser/TwoTable-v0": {"scene": "two_table"},
    "m4diffuser/Kitchen-v0": {"scene": "kitchen"},
    "m4diffuser/TwoTableEeGoal-v0": {"scene": "two_table", "action_mode": "ee_goal"},
    "m4diffuser/KitchenEeGoal-v0": {"scene": "kitchen", "action_mode": "ee_goal"},
    "m4diffuser/WbcTwoTable-v0": {"task": "wbc-two-table", "action_mode": "ee_goal"},
    "m4diffuser/ReachEasy-v0": {"task": "reach-easy", "action_mode": "ee_goal"},
    "m4diffuser/ReachKitchen-v0": {"task": "reach-kitchen", "action_mode": "ee_goal"},
    "m4diffuser/PickPlaceEasy-v0": {"task": "pick-place-easy", "action_mode": "ee_goal"},
    "m4diffuser/PickPlaceKitchen-v0": {"task": "pick-place-kitchen", "action_mode": "ee_goal"},
    "m4diffuser/OpenDoorKitchen-v0": {"task": "open-door-kitchen", "action_mode": "ee_goal"},
}

#: Registered ids: their keyword arguments and their episode length in 10 Hz steps (the task's
#: time limit, or a scene's, as the Rust ``EnvConfig`` defines it).
ENVIRONMENTS = {env_id: (kwargs, _core.episode_steps(json.dumps(kwargs))) for env_id, kwargs in _KWARGS.items()}


def register_all() -> None:
    """Registers every id once; later calls do nothing."""
    for env_id, (kwargs, max_episode_steps) in ENVIRONMENTS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point="m4diffuser.env:M4DEnv", max_episode_steps=max_episode_steps, kwargs=kwargs)

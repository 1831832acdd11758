"""Registration of the environments with Gymnasium as ``m4diffuser/<Name>-v0``."""

import gymnasium

#: Registered ids and the keyword arguments they stand for.
ENVIRONMENTS = {
    "m4diffuser/TwoTable-v0": {"scene": "two_table"},
    "m4diffuser/Kitchen-v0": {"scene": "kitchen"},
    "m4diffuser/TwoTableEeGoal-v0": {"scene": "two_table", "action_mode": "ee_goal"},
    "m4diffuser/KitchenEeGoal-v0": {"scene": "kitchen", "action_mode": "ee_goal"},
}

#: Episode length of every registered id (60 s at 10 Hz).
MAX_EPISODE_STEPS = 600


def register_all() -> None:
    """Registers every id once; later calls do nothing."""
    for env_id, kwargs in ENVIRONMENTS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point="m4diffuser.env:M4DEnv", max_episode_steps=MAX_EPISODE_STEPS, kwargs=kwargs)

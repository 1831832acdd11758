"""Sync, async and native vector envs agree step for step on the same seeds, autoresets included."""

import gymnasium as gym
import numpy as np
import pytest

import m4diffuser

ENV_ID = "m4diffuser/TwoTable-v0"
KWARGS = {"image_size": 24, "max_episode_steps": 3}


def make_one():
    return gym.make(ENV_ID, **KWARGS)


def run(vec, steps=7):
    obs, _ = vec.reset(seed=5)
    trace = [obs]
    rng = np.random.default_rng(1)
    low, high = vec.single_action_space.low, vec.single_action_space.high
    for _ in range(steps):
        actions = low + (high - low) * rng.random((vec.num_envs,) + low.shape)
        obs, rewards, terminated, truncated, _ = vec.step(actions)
        trace.append({**obs, "rewards": rewards, "terminated": terminated, "truncated": truncated})
    vec.close()
    return trace


def assert_same(a, b, where):
    for step, (x, y) in enumerate(zip(a, b, strict=True)):
        for key in x:
            if isinstance(x[key], dict):
                for camera in x[key]:
                    np.testing.assert_array_equal(x[key][camera], y[key][camera], err_msg=f"{where} step {step} {key}/{camera}")
            else:
                np.testing.assert_array_equal(x[key], y[key], err_msg=f"{where} step {step} {key}")


def test_three_vector_flavours_agree():
    sync = run(gym.vector.SyncVectorEnv([make_one, make_one]))
    native = run(m4diffuser.make_vec(ENV_ID, 2, image_size=24, max_episode_steps=3))
    assert_same(sync, native, "sync vs native")
    assert sync[3]["truncated"].all(), "the time limit ends the episodes at step 3"
    asynchronous = run(gym.vector.AsyncVectorEnv([make_one, make_one], context="spawn"))
    assert_same(sync, asynchronous, "sync vs async")


def test_native_vector_env_rejects_bad_actions():
    vec = m4diffuser.make_vec(ENV_ID, 2, image_size=24)
    vec.reset(seed=0)
    with pytest.raises(ValueError):
        vec.step(np.zeros((3, 12)))
    with pytest.raises(ValueError):
        vec.step(np.full((2, 12), np.nan))
    vec.close()
    vec.close()

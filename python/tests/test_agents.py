"""The expert and the planner from Python, and evaluation sweeps."""

import gymnasium as gym
import numpy as np
import pytest

import m4diffuser


def run(env, agent, seed):
    obs, info = env.reset(seed=seed)
    agent.reset(seed)
    while True:
        action = agent.act(obs)
        assert env.action_space.contains(action.astype(env.action_space.dtype)) or action.shape == env.action_space.shape
        obs, reward, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return terminated, info


def test_the_expert_solves_a_task_through_gymnasium():
    env = gym.make("m4diffuser/ReachEasy-v0", render=False)
    agent = m4diffuser.make_agent("expert", env)
    assert (agent.name, agent.action_mode) == ("expert", "ee_goal")
    terminated, info = run(env, agent, 3)
    assert terminated and info["success"] and not info["collided"]
    env.close()


def test_the_planner_acts_in_joint_velocity_mode():
    env = gym.make("m4diffuser/ReachKitchen-v0", render=False, action_mode="joint_velocity")
    agent = m4diffuser.Agent("planner", env)
    terminated, info = run(env, agent, 2)
    assert terminated and info["success"], info
    env.close()


def test_bad_agents_are_refused_with_the_valid_choices():
    env = gym.make("m4diffuser/ReachEasy-v0", render=False)
    with pytest.raises(m4diffuser.ConfigError, match="valid: expert, planner"):
        m4diffuser.make_agent("oracle", env)
    with pytest.raises(m4diffuser.ConfigError, match="joint_velocity"):
        m4diffuser.make_agent("planner", env)
    env.close()
    scene = gym.make("m4diffuser/TwoTableEeGoal-v0", render=False)
    with pytest.raises(m4diffuser.ConfigError, match="task"):
        m4diffuser.make_agent("expert", scene)
    scene.close()


def test_evaluate_returns_deterministic_records():
    records = m4diffuser.evaluate(tasks=["reach-easy", "open-door-kitchen"], agents=["expert"], trials=2, jobs=2)
    assert [(r["task"], r["trial"]) for r in records] == [
        ("reach-easy", 0),
        ("reach-easy", 1),
        ("open-door-kitchen", 0),
        ("open-door-kitchen", 1),
    ]
    assert all(r["success"] and r["seed"] == 100_000 + r["trial"] for r in records)
    again = m4diffuser.evaluate(tasks=["reach-easy"], agents=["expert"], trials=1, jobs=1)
    assert _without_wall_time(again[0]) == _without_wall_time(records[0])
    with pytest.raises(m4diffuser.ConfigError, match="unknown task 'juggle'; valid: .*reach-easy"):
        m4diffuser.evaluate(tasks=["juggle"], trials=1)
    with pytest.raises(m4diffuser.ConfigError, match="valid: expert, planner"):
        m4diffuser.evaluate(agents=["oracle"], trials=1)
    with pytest.raises(ValueError):
        m4diffuser.evaluate(trials=0)
    assert m4diffuser.TABLE_III_TASKS[0] == "reach-easy"
    assert np.isfinite([r["sim_time"] for r in records]).all()


def _without_wall_time(record):
    """A sweep record without its wall-clock time (the one field that is not deterministic)."""
    return {k: v for k, v in record.items() if k != "wall_s"}

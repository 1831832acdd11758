"""Trained diffusion policies from Python: the shipped checkpoints act on Gymnasium
observations, run in sweeps, and refuse envs and inputs that do not fit them."""

import shutil

import gymnasium as gym
import numpy as np
import pytest

import m4diffuser


def policy_env(agent, **kwargs):
    return gym.make(
        "m4diffuser/ReachEasy-v0",
        render=True,
        image_size=agent.image_size,
        action_mode=agent.action_mode,
        **kwargs,
    )


def test_the_shipped_policy_acts_on_gymnasium_observations_deterministically():
    agent = m4diffuser.PolicyAgent("m4diffuser", task="reach-easy")
    assert (agent.name, agent.action_mode, agent.views) == ("m4diffuser", "ee_goal", ["wrist", "front", "rear"])
    env = policy_env(agent)
    m4diffuser.make_agent("m4diffuser", env)  # fits the env: no error
    runs = []
    for _ in range(2):
        obs, _ = env.reset(seed=100_000)
        agent.reset(100_000)
        actions = []
        for _ in range(12):  # more than one chunk of action_steps
            action = agent.act(obs)
            assert action.shape == env.action_space.shape and np.isfinite(action).all()
            actions.append(action)
            obs, reward, terminated, truncated, info = env.step(action)
            assert not truncated
        runs.append(np.stack(actions))
    np.testing.assert_array_equal(runs[0], runs[1])
    env.close()


def test_policies_refuse_envs_and_inputs_that_do_not_fit():
    agent = m4diffuser.PolicyAgent("m4diffuser", task="reach-easy")
    blind = gym.make("m4diffuser/ReachEasy-v0", render=False)
    with pytest.raises(m4diffuser.ConfigError, match="render"):
        m4diffuser.make_agent("m4diffuser", blind)
    blind.close()
    wrong_size = gym.make("m4diffuser/ReachEasy-v0", render=True, image_size=agent.image_size + 8)
    with pytest.raises(m4diffuser.ConfigError, match=f"{agent.image_size}x{agent.image_size}"):
        m4diffuser.make_agent("m4diffuser", wrong_size)
    wrong_size.close()
    with pytest.raises(m4diffuser.ConfigError, match="valid: expert, planner, m4diffuser"):
        m4diffuser.PolicyAgent("no/such/checkpoint")
    env = policy_env(agent)
    obs, _ = env.reset(seed=1)
    agent.reset(1)
    bad = dict(obs, rgb={k: v[:-1] for k, v in obs["rgb"].items()})
    with pytest.raises(ValueError, match="shape"):
        agent.act(bad)
    with pytest.raises(ValueError, match="arm_qpos"):
        agent.act({k: v for k, v in obs.items() if k != "arm_qpos"})
    assert np.isfinite(agent.act(obs)).all()  # still usable
    env.close()


def test_evaluate_runs_policy_agents():
    records = m4diffuser.evaluate(tasks=["reach-easy"], agents=["m4diffuser", "expert"], trials=1, jobs=2)
    assert [r["agent"] for r in records] == ["m4diffuser", "expert"]
    assert records[0]["steps"] > 0 and records[1]["success"]
    again = m4diffuser.evaluate(tasks=["reach-easy"], agents=["m4diffuser"], trials=1, jobs=1)
    assert _without_wall_time(again[0]) == _without_wall_time(records[0])


def test_a_policy_trained_per_task_acts_with_the_checkpoint_of_its_task(tmp_path):
    shipped = m4diffuser.agents.resolve_agent("dp-single", "reach-easy")
    shutil.copytree(shipped, tmp_path / "reach-easy")
    folder = str(tmp_path)
    with pytest.raises(m4diffuser.ConfigError, match="one checkpoint per task .reach-easy.: name the task"):
        m4diffuser.PolicyAgent(folder)
    with pytest.raises(m4diffuser.ConfigError, match="no checkpoint for the task 'open-door-kitchen'"):
        m4diffuser.PolicyAgent(folder, task="open-door-kitchen")
    agent = m4diffuser.PolicyAgent(folder, task="reach-easy")
    assert agent.config == m4diffuser.PolicyAgent("dp-single").config
    env = policy_env(agent)
    assert m4diffuser.make_agent(folder, env).config == agent.config  # the task comes from the env
    env.close()
    records = m4diffuser.evaluate(tasks=["reach-easy"], agents=[folder], trials=1, jobs=1)
    assert records[0]["steps"] > 0
    with pytest.raises(m4diffuser.ConfigError, match="open-door-kitchen"):
        m4diffuser.evaluate(tasks=["open-door-kitchen"], agents=[folder], trials=1)


def _without_wall_time(record):
    """A sweep record without its wall-clock time (the one field that is not deterministic)."""
    return {k: v for k, v in record.items() if k != "wall_s"}


def test_the_shipped_homer_agent_runs_in_evaluate_and_is_refused_as_a_policy_agent(tmp_path):
    records = m4diffuser.evaluate(tasks=["reach-easy"], agents=["homer"], trials=1, out=str(tmp_path / "eval"))
    assert [r["agent"] for r in records] == ["homer"] and records[0]["steps"] > 0
    with pytest.raises(m4diffuser.ConfigError, match="HoMeR checkpoint"):
        m4diffuser.PolicyAgent("homer")


def test_a_homer_folder_is_refused_as_a_policy_agent_naming_where_it_runs(tmp_path):
    for part in ("keypose", "dense"):
        (tmp_path / part).mkdir()
        (tmp_path / part / "config.json").write_text("{}")
    with pytest.raises(m4diffuser.ConfigError, match="HoMeR checkpoint: it runs in m4diffuser.evaluate"):
        m4diffuser.PolicyAgent(str(tmp_path))

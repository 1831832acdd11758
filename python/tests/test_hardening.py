"""Bad input from Python is a clear exception naming what is wrong; nothing half-happens and the
interpreter never dies."""

import gc
import os
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import m4diffuser

MJCF = Path(__file__).resolve().parents[2] / "mjcf"


def test_non_finite_and_oversized_config_values_name_their_field():
    with pytest.raises(m4diffuser.ConfigError, match="physics_dt = nan"):
        m4diffuser.M4DEnv(physics_dt=float("nan"), render=False)
    with pytest.raises(m4diffuser.ConfigError, match="physics_dt"):
        m4diffuser.M4DEnv(physics_dt=1.0, control_dt=1.0, env_dt=1.0, render=False)
    with pytest.raises(m4diffuser.ConfigError, match="lidar_beams"):
        m4diffuser.M4DEnv(lidar=True, lidar_beams=10**12, render=False)


def test_an_offscreen_buffer_mujoco_cannot_make_raises_instead_of_killing_python(tmp_path):
    tree = tmp_path / "mjcf"
    shutil.copytree(MJCF, tree)
    common = tree / "scenes" / "common.xml"
    common.write_text(common.read_text().replace('offwidth="1280" offheight="960"', 'offwidth="100000" offheight="100000"'))
    with pytest.raises(m4diffuser.M4DError, match="offwidth"):
        m4diffuser.M4DEnv(mjcf=str(tree / "scenes" / "two_table.xml"), image_size=4096)


def test_a_chosen_egl_device_that_is_not_there_is_an_error():
    code = "import m4diffuser; m4diffuser.M4DEnv(image_size=16)"
    for value in ["abc", "99"]:
        env = {**os.environ, "MUJOCO_EGL_DEVICE_ID": value, "MUJOCO_GL": "egl"}
        result = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
        assert result.returncode != 0
        assert "MUJOCO_EGL_DEVICE_ID" in result.stderr and repr(value).replace("'", '"') in result.stderr, result.stderr


def test_actions_must_be_real_numbers():
    env = gym.make("m4diffuser/TwoTable-v0", render=False)
    env.reset(seed=0)
    n = env.action_space.shape[0]
    for bad in (["0.1"] * n, np.zeros(n, dtype=complex) + 0.1j, [None] * n):
        with pytest.raises(m4diffuser.ActionError, match="expected real numbers"):
            env.step(bad)
    env.close()


def test_a_nan_row_steps_no_env_of_the_batch_and_names_the_row():
    vec = m4diffuser.make_vec("m4diffuser/TwoTable-v0", 3, render=False)
    vec.reset(seed=1)
    actions = np.zeros((3,) + vec.single_action_space.shape)
    actions[1, 4] = np.nan
    with pytest.raises(m4diffuser.ActionError, match="row 1"):
        vec.step(actions)
    actions[1, 4] = 0.0
    _, _, _, _, info = vec.step(actions)
    np.testing.assert_array_equal(info["step"], [1, 1, 1])  # the rejected batch stepped none
    for key in ("action_clipped", "truncation", "phase"):
        assert len(info[key]) == 3, key
    assert list(info["truncation"]) == [None, None, None]
    vec.close()


def test_a_failed_vector_env_construction_leaves_no_error_behind():
    unraisable = []
    previous, sys.unraisablehook = sys.unraisablehook, unraisable.append
    try:
        with pytest.raises(m4diffuser.ConfigError):
            m4diffuser.make_vec("m4diffuser/TwoTable-v0", 2, no_such_field=1)
        gc.collect()
    finally:
        sys.unraisablehook = previous
    assert not unraisable, [u.exc_value for u in unraisable]


def test_a_policy_refuses_a_non_finite_observation_naming_the_field():
    agent = m4diffuser.PolicyAgent("m4diffuser", task="reach-easy")
    env = gym.make("m4diffuser/ReachEasy-v0", image_size=agent.image_size)
    obs, _ = env.reset(seed=100_000)
    agent.reset(100_000)
    for field in ("ee_pose", "base_pose"):
        bad = {**obs, field: np.full_like(obs[field], np.inf)}
        with pytest.raises(ValueError, match=f"'{field}'"):
            agent.act(bad)
    assert np.isfinite(agent.act(obs)).all()  # the history was not touched
    env.close()


def test_evaluate_checks_its_ranges():
    with pytest.raises(ValueError, match="jobs 1 to 256"):
        m4diffuser.evaluate(agents=["expert"], tasks=["reach-easy"], trials=1, jobs=100_000)
    with pytest.raises(ValueError, match="trial seeds"):
        m4diffuser.evaluate(agents=["expert"], tasks=["reach-easy"], trials=2, seed=2**64 - 1)


def test_names_numbers_seeds_and_images_of_the_wrong_kind_raise_value_error():
    from m4diffuser.agents import _uint8_image

    with pytest.raises(ValueError, match="agents: 'expert' is listed twice"):
        m4diffuser.evaluate(tasks="reach-easy", agents=["expert", "expert"], trials=1)
    with pytest.raises(ValueError, match="trials must be a whole number"):
        m4diffuser.evaluate(tasks="reach-easy", agents="expert", trials=1.5)
    with pytest.raises(ValueError, match="num_envs"):
        m4diffuser.make_vec("m4diffuser/ReachEasy-v0", -1)
    with pytest.raises(ValueError, match="expected uint8 pixels"):
        _uint8_image(np.full((4, 4, 3), 1e9), "wrist")
    with pytest.raises(ValueError, match="expected uint8 pixels"):
        _uint8_image(np.full((4, 4, 3), 300, dtype=np.int64), "wrist")
    assert _uint8_image(np.full((4, 4, 3), 7, dtype=np.int64), "wrist").dtype == np.uint8
    env = gym.make("m4diffuser/ReachEasy-v0", render=False)
    agent = m4diffuser.make_agent("expert", env)
    with pytest.raises(ValueError, match="seed must be a whole number"):
        agent.reset(-1)
    # a lone string is one name, not its letters
    records = m4diffuser.evaluate(tasks="reach-easy", agents="expert", trials=1)
    assert [r["agent"] for r in records] == ["expert"]


def test_an_agent_path_without_a_checkpoint_says_what_is_missing(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(m4diffuser.ConfigError, match="empty: holds no checkpoint"):
        m4diffuser.evaluate(tasks="reach-easy", agents=str(empty), trials=1)
    loop = tmp_path / "loop"
    loop.symlink_to(loop)
    with pytest.raises(m4diffuser.ConfigError, match="loop: cannot be followed"):
        m4diffuser.evaluate(tasks="reach-easy", agents=str(loop), trials=1)
    with pytest.raises(m4diffuser.ConfigError, match="unknown agent 'm4difuser'"):
        m4diffuser.evaluate(tasks="reach-easy", agents="m4difuser", trials=1)


def test_a_cluster_address_where_nothing_answers_fails_quickly_naming_it(tmp_path):
    import time

    for address in ("127.0.0.1:6481", "no-such-host.invalid:6379"):
        started = time.monotonic()
        with pytest.raises(m4diffuser.ConfigError, match=f"cannot reach the Ray cluster at '{address}'"):
            m4diffuser.evaluate(tasks="reach-easy", agents="expert", trials=1, cluster=address, out=str(tmp_path / "s"))
        assert time.monotonic() - started < 30

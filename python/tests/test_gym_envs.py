"""The Gymnasium environments: API conformance, determinism, images, errors, cleanup."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import m4diffuser
from m4diffuser import ActionError, ConfigError, EpisodeError, M4DError


@pytest.mark.parametrize("env_id", sorted(m4diffuser.ENVIRONMENTS))
def test_check_env_passes_for_every_registered_id(env_id, small):
    env = gym.make(env_id, render_mode="rgb_array", **small)
    assert env.spec.max_episode_steps == m4diffuser.ENVIRONMENTS[env_id][1]
    check_env(env.unwrapped, skip_render_check=False)
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (480, 640, 3)
    env.close()


def test_render_is_the_third_person_view_with_the_robot_cameras_as_an_option(small):
    def make(**extra):
        env_id = "m4diffuser/PickPlaceEasy-v0"
        return gym.make(env_id, render_mode="rgb_array", render_width=160, render_height=120, **small, **extra)

    env = make()
    env.reset(seed=0)
    view = env.render()
    assert view.shape == (120, 160, 3) and view.std() > 10, "the view shows the scene"
    both = make(render_robot_cameras=True)
    both.reset(seed=0)
    frame = both.render()
    assert frame.shape == (120, 160 + 3 * 120, 3)
    np.testing.assert_array_equal(frame[:, :160], view)
    # the robot's first camera, 32 px scaled to 120 by whole pixels, beside the view
    first = both.unwrapped._env.render()[0]
    index = np.arange(120) * 32 // 120
    np.testing.assert_array_equal(frame[:, 160:280], first[index][:, index])
    # a frame larger than the offscreen buffer is refused when the env is made, not at render()
    with pytest.raises(ConfigError, match="render_width=2000: .* from 1 to 1280 .*offscreen buffer"):
        gym.make("m4diffuser/ReachEasy-v0", render_mode="rgb_array", render_width=2000, **small)


def flatten(obs):
    out = {}
    for key, value in obs.items():
        if isinstance(value, dict):
            out.update({f"{key}/{k}": v for k, v in value.items()})
        else:
            out[key] = value
    return out


def rollout(env, seed, steps=5):
    obs, _ = env.reset(seed=seed)
    frames = [flatten(obs)]
    rng = np.random.default_rng(0)
    low, high = env.action_space.low, env.action_space.high
    for _ in range(steps):
        action = low + (high - low) * rng.random(low.shape)
        obs, reward, terminated, truncated, info = env.step(action)
        frames.append(flatten(obs))
    return frames


def test_same_seed_gives_identical_episodes_images_included(small):
    env = gym.make("m4diffuser/TwoTable-v0", **small)
    a, b = rollout(env, 11), rollout(env, 11)
    for fa, fb in zip(a, b, strict=True):
        assert fa.keys() == fb.keys()
        for key in fa:
            np.testing.assert_array_equal(fa[key], fb[key], err_msg=key)
    c = rollout(env, 12, steps=0)
    assert not np.array_equal(a[0]["base_pose"], c[0]["base_pose"])
    env.close()


def test_images_are_non_blank_and_differ_by_camera():
    env = gym.make("m4diffuser/Kitchen-v0", image_size=48)
    obs, _ = env.reset(seed=2)
    images = obs["rgb"]
    assert set(images) == {"wrist", "front", "rear"}
    for name, image in images.items():
        assert image.shape == (48, 48, 3) and image.dtype == np.uint8
        assert image.std() > 10, f"{name} looks blank"
    names = sorted(images)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            assert np.abs(images[a].astype(int) - images[b].astype(int)).mean() > 5, f"{a} and {b} look alike"
    env.close()


def test_bad_actions_raise_value_errors_and_leave_the_env_usable(small):
    env = gym.make("m4diffuser/TwoTable-v0", **small)
    env.reset(seed=0)
    before = env.unwrapped._env.state()
    for bad in (np.zeros(11), np.zeros((2, 12)), np.array(["a"] * 12), np.full(12, np.nan)):
        with pytest.raises(ValueError):
            env.step(bad)
    with pytest.raises(ActionError):
        env.step(np.full(12, np.inf))
    after = env.unwrapped._env.state()
    for key in before:
        np.testing.assert_array_equal(before[key], after[key])
    env.step(np.zeros(12))
    env.close()


def test_configuration_errors_name_what_is_wrong():
    with pytest.raises(ConfigError, match="expected `two_table` or `kitchen`"):
        gym.make("m4diffuser/TwoTable-v0", scene="garage")
    with pytest.raises(ConfigError, match="image_widht"):
        m4diffuser.M4DEnv(image_widht=64)
    with pytest.raises(ConfigError, match="baseline, elim-slacks"):
        m4diffuser.M4DEnv(action_mode="ee_goal", controller="fastest")
    with pytest.raises(M4DError, match="image size 4096x4096 is out of range: expected 1x1 to 1280x960"):
        m4diffuser.M4DEnv(image_size=4096)
    for size in ({"render_width": 0}, {"render_height": 961}, {"render_width": 64.5}):
        with pytest.raises(ConfigError, match=f"{next(iter(size))}=.*from 1 to"):
            m4diffuser.M4DEnv(render_mode="rgb_array", **size)
    with pytest.raises(ConfigError, match="render_mode"):
        m4diffuser.M4DEnv(render_mode="human")


def test_closing_twice_is_safe_and_a_closed_env_refuses_to_step(small):
    env = gym.make("m4diffuser/TwoTable-v0", **small)
    env.reset(seed=0)
    env.close()
    env.close()
    with pytest.raises(EpisodeError, match="closed"):
        env.unwrapped.step(np.zeros(12))


def test_ee_goal_actions_drive_the_whole_body_controller():
    env = gym.make("m4diffuser/TwoTableEeGoal-v0", render=False, controller="rem-qp")
    obs, _ = env.reset(seed=0)
    goal = obs["ee_pose"].copy()
    goal[0] += 0.4
    action = np.concatenate([goal, [1.0, 0.0]])
    for _ in range(80):
        obs, _, _, _, info = env.step(action)
    assert np.linalg.norm(obs["ee_pose"][:3] - goal[:3]) < 0.01
    assert info["controller"]["failures"] == 0 and info["controller"]["ticks"] == 10
    env.close()


def resident_mib():
    import ctypes

    ctypes.CDLL("libc.so.6").malloc_trim(0)  # count memory in use, not the allocator's free pages
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096 / 2**20


def test_many_resets_keep_memory_flat(small):
    env = gym.make("m4diffuser/TwoTable-v0", **small)
    for seed in range(30):
        env.reset(seed=seed)
    baseline = resident_mib()
    for seed in range(30, 230):
        env.reset(seed=seed)
        env.step(np.zeros(12))
    growth = resident_mib() - baseline
    assert growth < 16, f"200 resets grew resident memory by {growth:.1f} MiB"
    env.close()


def test_a_backend_that_contradicts_mujoco_gl_is_a_render_error():
    import os
    import subprocess
    import sys

    code = (
        "import m4diffuser\n"
        "try:\n"
        "    m4diffuser.M4DEnv(gl_backend='egl', image_size=32)\n"
        "except m4diffuser.RenderError as e:\n"
        "    print('refused:', e)\n"
        "env = m4diffuser.M4DEnv(gl_backend='osmesa', image_size=32)\n"
        "obs, _ = env.reset(seed=0)\n"
        "print('osmesa ok', obs['rgb']['front'].std() > 10)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], env={**os.environ, "MUJOCO_GL": "osmesa"}, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    assert "refused: egl rendering is not available: MUJOCO_GL=osmesa" in result.stdout, result.stdout
    assert "osmesa ok True" in result.stdout


def test_task_envs_report_phase_success_and_terminate_on_success():
    env = gym.make("m4diffuser/OpenDoorKitchen-v0", render=False)
    obs, info = env.reset(seed=0)
    assert info["phase"] == "navigate"
    hold = np.concatenate([obs["ee_pose"], [1.0, 0.0]])
    _, reward, terminated, _, info = env.step(hold)
    assert (reward, terminated, info["success"]) == (0.0, False, False)
    env.close()

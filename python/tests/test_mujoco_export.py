"""An env's model and state, handed to MuJoCo's own Python bindings, give the env's physics and
the env's pictures."""

import json
import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402

from m4diffuser import _core  # noqa: E402

CAMERAS = ["wrist", "front", "rear"]


@pytest.fixture
def moved_env():
    config = {"task": "pick-place-easy", "image_width": 48, "image_height": 48, "cameras": CAMERAS}
    env = _core.Env(json.dumps(config))
    env.reset(4)
    low, high = env.action_bounds()
    rng = np.random.default_rng(0)
    for _ in range(3):
        env.step(rng.uniform(low, high) * 0.5)
    yield env
    env.close()


def mujoco_copy(env):
    model = mujoco.MjModel.from_binary_path("env.mjb", {"env.mjb": env.mujoco_model()})
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, env.mujoco_state(), mujoco.mjtState.mjSTATE_INTEGRATION)
    mujoco.mj_forward(model, data)
    return model, data


def test_the_exported_model_and_state_hold_the_envs_robot_where_it_is(moved_env):
    model, data = mujoco_copy(moved_env)
    state = moved_env.state()
    assert data.time == pytest.approx(state["time"]) and data.time > 0
    base = [data.joint(name).qpos[0] for name in ("base_x", "base_y", "base_yaw")]
    np.testing.assert_allclose(base, state["base_pose"])
    arm = [data.joint(f"joint{i + 1}").qpos[0] for i in range(7)]
    np.testing.assert_allclose(arm, state["arm_qpos"])
    # the task's obstacles sit where the env put them, not where the scene file parks them
    assert np.abs(data.body("obstacle_0").xpos[:2]).max() < 5


def test_mujocos_renderer_draws_the_envs_images_pixel_for_pixel(moved_env):
    model, data = mujoco_copy(moved_env)
    renderer = mujoco.Renderer(model, 48, 48)
    try:
        for camera, ours in zip(CAMERAS, moved_env.render(), strict=True):
            renderer.update_scene(data, camera=camera)
            np.testing.assert_array_equal(renderer.render(), ours, err_msg=camera)
    finally:
        renderer.close()


def test_a_closed_env_refuses_to_export(moved_env):
    moved_env.close()
    with pytest.raises(_core.EpisodeError, match="closed"):
        moved_env.mujoco_model()
    with pytest.raises(_core.EpisodeError, match="closed"):
        moved_env.mujoco_state()


def test_the_gymnasium_env_exports_its_scene_too():
    import gymnasium as gym

    import m4diffuser  # noqa: F401  (registers the ids)

    env = gym.make("m4diffuser/PickPlaceEasy-v0", image_size=32).unwrapped
    env.reset(seed=2)
    try:
        _, data = mujoco_copy(env)
        base = [data.joint(name).qpos[0] for name in ("base_x", "base_y", "base_yaw")]
        np.testing.assert_allclose(base, env._env.state()["base_pose"])
        assert data.time == pytest.approx(env.mujoco_state()[0]) and data.time > 0
    finally:
        env.close()

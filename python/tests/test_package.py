"""The package imports, registers its ids and exposes the exception tree."""

import gymnasium as gym

import m4diffuser


def test_scenes_presets_and_ids_are_listed():
    assert m4diffuser.scenes() == ["two_table", "kitchen"]
    assert m4diffuser.controller_presets() == ["baseline", "elim-slacks", "baseline-icn", "rem-qp", "diff-ik"]
    for env_id in m4diffuser.ENVIRONMENTS:
        assert env_id in gym.registry


def test_exceptions_derive_from_m4derror():
    for error in (m4diffuser.ConfigError, m4diffuser.RenderError, m4diffuser.EpisodeError, m4diffuser.ActionError):
        assert issubclass(error, m4diffuser.M4DError)
    assert issubclass(m4diffuser.ActionError, ValueError)
    assert m4diffuser.M4DError.__module__ == "m4diffuser"


def test_the_controller_benchmark_runs_from_python():
    result = m4diffuser.run_wbc_episode("rem-qp", 0)
    assert result["success"], result["failure"]
    assert set(result["phase_times"]) == {"nav_a", "desk_a", "nav_b", "desk_b"}
    assert abs(sum(result["phase_times"].values()) - result["total_time"]) < 1e-9
    assert result["trajectory_ee"].shape[1] == 3 and result["qp_failures"] == 0
    with __import__("pytest").raises(m4diffuser.ConfigError, match="valid: baseline"):
        m4diffuser.run_wbc_episode("fastest", 0)


def test_episode_lengths_come_from_the_rust_time_limits():
    steps = {env_id: n for env_id, (_, n) in m4diffuser.ENVIRONMENTS.items()}
    assert steps["m4diffuser/WbcTwoTable-v0"] == 1800  # 180 s at 10 Hz
    assert steps["m4diffuser/PickPlaceEasy-v0"] == steps["m4diffuser/PickPlaceKitchen-v0"] == 900
    assert steps["m4diffuser/ReachEasy-v0"] == steps["m4diffuser/OpenDoorKitchen-v0"] == 600
    assert steps["m4diffuser/TwoTable-v0"] == 600  # a scene without a task: 60 s
    for env_id, n in steps.items():
        assert gym.spec(env_id).max_episode_steps == n


def test_agent_and_task_names_come_from_rust():
    assert m4diffuser.POLICY_AGENTS == ("m4diffuser", "dp-multi-remqp", "dp-multi", "dp-single", "homer")
    assert m4diffuser.TABLE_III_TASKS == (
        "reach-easy",
        "reach-kitchen",
        "pick-place-easy",
        "pick-place-kitchen",
        "open-door-kitchen",
    )
    assert set(m4diffuser.agents.BUILTIN_AGENTS) == {"expert", "planner"}
    task_ids = {kwargs["task"]: env_id for env_id, (kwargs, _) in m4diffuser.ENVIRONMENTS.items() if "task" in kwargs}
    assert list(task_ids) == m4diffuser._core.tasks()
    assert task_ids["wbc-two-table"] == "m4diffuser/WbcTwoTable-v0"
    assert task_ids["open-door-kitchen"] == "m4diffuser/OpenDoorKitchen-v0"

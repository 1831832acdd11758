//! The scripted expert solves every task of Table III through ReM-QP, without collisions, and
//! the same seed gives the same episode.

mod common;

use common::headless_config;
use m4d_env::episode::run_episode;
use m4d_env::{ActionMode, Agent, Env, EnvConfig, ObjectKind, ScriptedExpert, TaskId};

fn expert_env(task: TaskId) -> Env {
    Env::new(EnvConfig { task: Some(task), action_mode: ActionMode::EeGoal, ..headless_config() }).unwrap()
}

#[test]
fn the_expert_solves_each_task_for_a_fixed_seed() {
    for task in TaskId::TABLE_III {
        let mut env = expert_env(task);
        let mut expert = ScriptedExpert::new(task, ObjectKind::Banana);
        let mut phases = Vec::new();
        let outcome = run_episode(&mut env, &mut expert, 3, |t| {
            if phases.last().map(String::as_str) != Some(t.phase) {
                phases.push(t.phase.to_owned());
            }
            Ok(())
        })
        .unwrap();
        assert!(outcome.success, "{}: {outcome:?} (phases {phases:?}, stage {})", task.name(), expert.stage());
        assert!(!outcome.collided, "{}: {:?}", task.name(), outcome.collision_pairs);
        assert!(outcome.sim_time < task.time_limit(), "{}", task.name());
        assert!(outcome.base_path > 0.5, "{}: the base drove {:.2} m", task.name(), outcome.base_path);
        assert!(phases.len() >= 2, "{}: the phases move on: {phases:?}", task.name());
    }
}

#[test]
fn the_expert_handles_unseen_objects_and_shifted_placements() {
    let cases = [
        (TaskId::PickPlaceEasy, ObjectKind::Croissant, m4d_env::Placement::Shifted),
        (TaskId::ReachEasy, ObjectKind::Eggplant, m4d_env::Placement::Nominal),
    ];
    for (task, object, placement) in cases {
        let config =
            EnvConfig { task: Some(task), object, placement, action_mode: ActionMode::EeGoal, ..headless_config() };
        let mut env = Env::new(config).unwrap();
        let mut expert = ScriptedExpert::new(task, object);
        let outcome = run_episode(&mut env, &mut expert, 5, |_| Ok(())).unwrap();
        assert!(outcome.success, "{object:?} {placement:?}: {outcome:?}");
    }
}

#[test]
fn expert_episodes_are_deterministic() {
    let task = TaskId::OpenDoorKitchen;
    let run = || {
        let mut env = expert_env(task);
        let mut expert = ScriptedExpert::new(task, ObjectKind::Banana);
        let mut digests = Vec::new();
        let outcome = run_episode(&mut env, &mut expert, 11, |t| {
            digests.push(t.step.obs.digest());
            Ok(())
        })
        .unwrap();
        (outcome, digests)
    };
    let (a, da) = run();
    let (b, db) = run();
    assert_eq!(a, b);
    assert_eq!(da, db);
}

#[test]
fn an_agent_of_another_action_mode_is_refused() {
    let task = TaskId::ReachEasy;
    let mut env = Env::new(EnvConfig { task: Some(task), ..headless_config() }).unwrap();
    let mut expert = ScriptedExpert::new(task, ObjectKind::Banana);
    assert_eq!(expert.action_mode(), ActionMode::EeGoal);
    let error = run_episode(&mut env, &mut expert, 0, |_| Ok(())).unwrap_err().to_string();
    assert!(error.contains("ee_goal") && error.contains("joint_velocity"), "{error}");
}

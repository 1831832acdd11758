//! The scripted expert solves every task of Table III through ReM-QP, without collisions, and
//! the same seed gives the same episode.

mod common;

use common::headless_config;
use m4d_agents::{Agent, ScriptedExpert};
use m4d_agents::{no_hook, run_episode};
use m4d_env::{ActionMode, Env, EnvConfig, ObjectKind, TaskId};

fn expert_env(task: TaskId) -> Env {
    Env::new(EnvConfig { task: Some(task), action_mode: ActionMode::EeGoal, ..headless_config() }).unwrap()
}

#[test]
fn the_expert_solves_each_task_for_a_fixed_seed() {
    for task in TaskId::table_iii() {
        let mut env = expert_env(task);
        let mut expert = ScriptedExpert::new(task, ObjectKind::Banana);
        let mut phases = Vec::new();
        let outcome = run_episode(&mut env, &mut expert, 3, |t| -> m4d_agents::Result<()> {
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
        // the eggplant rolled away from where the expert planned its grasp until its contacts
        // resisted rolling (this seed failed then, and 23 of the 50 pick-place-easy episodes
        // from it)
        (TaskId::PickPlaceEasy, ObjectKind::Eggplant, m4d_env::Placement::Nominal),
    ];
    for (task, object, placement) in cases {
        let config =
            EnvConfig { task: Some(task), object, placement, action_mode: ActionMode::EeGoal, ..headless_config() };
        let mut env = Env::new(config).unwrap();
        let mut expert = ScriptedExpert::new(task, object);
        // the first evaluation seed; the heavy eggplant stalls the expert's navigation in 2 of
        // 20 reach-easy episodes (seeds 5 and 16 of 0-19, docs/paper.md), so this is one
        // example, not a rate
        let outcome = run_episode(&mut env, &mut expert, 100_000, no_hook).unwrap();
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
        let outcome = run_episode(&mut env, &mut expert, 11, |t| -> m4d_agents::Result<()> {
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
    let error = run_episode(&mut env, &mut expert, 0, no_hook).unwrap_err().to_string();
    assert!(error.contains("ee_goal") && error.contains("joint_velocity"), "{error}");
}

/// The TCP goal of an `ee_goal` action.
fn goal_of(action: m4d_env::Action) -> m4d_env::physics::Pose {
    match action {
        m4d_env::Action::EeGoal(goal) => goal.pose,
        other => panic!("the expert sent {other:?}"),
    }
}

#[test]
fn the_labeller_plans_anew_for_a_base_that_strayed_and_waits_out_a_stalled_step() {
    let task = TaskId::PickPlaceEasy;
    let mut env = expert_env(task);
    let (obs, _) = env.reset(3).unwrap();
    let mut expert = ScriptedExpert::new(task, ObjectKind::Banana);
    let mut labeller = ScriptedExpert::labeller(task, ObjectKind::Banana);
    // both plan the same route from the start
    assert_eq!(goal_of(expert.act(&obs, env.physics()).unwrap()), goal_of(labeller.act(&obs, env.physics()).unwrap()));

    // another agent has driven the base well off that route (to the left of the start)
    env.physics_mut().set_base_pose([0.0, 1.2, 0.0]);
    env.physics_mut().forward();
    let strayed = goal_of(labeller.act(&obs, env.physics()).unwrap());
    // the labeller's goal is that of a plan made from there; the expert keeps its old route
    let mut fresh = ScriptedExpert::labeller(task, ObjectKind::Banana);
    assert_eq!(strayed, goal_of(fresh.act(&obs, env.physics()).unwrap()));
    assert_ne!(strayed, goal_of(expert.act(&obs, env.physics()).unwrap()));

    // the robot then stands still past the navigation step's timeout: the expert gives the step
    // up for the next, the labeller keeps labelling it
    let mut obs = obs;
    while env.physics().time() < 60.0 {
        let hold = m4d_env::Action::EeGoal(m4d_env::EeGoalAction {
            pose: env.physics().ee_pose(),
            gripper: 1.0,
            cam_pan: 0.0,
        });
        obs = env.step(&hold).unwrap().obs;
        env.physics_mut().set_base_pose([0.0, 1.2, 0.0]);
        env.physics_mut().forward();
    }
    expert.act(&obs, env.physics()).unwrap();
    let label = goal_of(labeller.act(&obs, env.physics()).unwrap());
    assert_ne!(expert.stage(), "navigate");
    assert_eq!(labeller.stage(), "navigate");
    // and its goals stay within 0.85 m of the TCP, as the demonstrations' do
    let tcp = env.physics().ee_pose().pos;
    let reach = (0..3).map(|i| (label.pos[i] - tcp[i]).powi(2)).sum::<f64>().sqrt();
    assert!(reach <= 0.85 + 1e-9, "the label is {reach} m from the TCP");
}

#[test]
fn the_labeller_follows_the_driver_into_a_later_phase() {
    let task = TaskId::PickPlaceEasy;
    let mut env = expert_env(task);
    let (obs, _) = env.reset(3).unwrap();
    let mut labeller = ScriptedExpert::labeller(task, ObjectKind::Banana);
    labeller.act(&obs, env.physics()).unwrap();
    assert_eq!(labeller.stage(), "navigate");

    // the driver has brought the banana to the container by a way of its own: the task is in
    // its place phase, and the labels are those of placing, not of driving to Table A
    let physics = env.physics_mut();
    let site = physics.scene().site(task.goal_site().unwrap()).unwrap();
    let [x, y, z] = physics.data().site_xpos()[site];
    let joint = physics.scene().object(ObjectKind::Banana).joint;
    physics.set_free_body_pose(joint, m4d_env::Pose { pos: [x, y, z + 0.05], quat: [1.0, 0.0, 0.0, 0.0] });
    physics.forward();
    assert_eq!(task.status(env.physics(), ObjectKind::Banana).unwrap().phase, m4d_env::task::Phase::Place);
    let label = labeller.act(&obs, env.physics()).unwrap();
    assert_eq!(labeller.stage(), "pre_place");
    let m4d_env::Action::EeGoal(goal) = label else { panic!("the labeller sent {label:?}") };
    assert_eq!(goal.gripper, 0.0, "placing holds the gripper closed until the object is down");
}

//! The tasks: reset layouts, success predicates on hand-built states, collision detection on
//! hand-placed contacts, termination on success.

mod common;

use common::{headless_config, joint_action};
use m4d_env::task::{Mission, Phase, door_angle, object_held, object_in_region};
use m4d_env::{Env, EnvConfig, ObjectKind, Placement, Pose, TaskId};
use mujoco_rs::prelude::MjtObjBase;

fn task_env(task: TaskId) -> Env {
    Env::new(EnvConfig { task: Some(task), ..headless_config() }).unwrap()
}

fn hold(gripper: f64) -> m4d_env::Action {
    joint_action([0.0; 3], [0.0; 7], gripper, 0.0)
}

fn object_joint(env: &Env) -> usize {
    env.physics().id_of("joint", MjtObjBase::mjOBJ_JOINT, "banana").unwrap()
}

#[test]
fn every_task_resets_to_a_sane_deterministic_start() {
    for &task in TaskId::ALL {
        let mut env = task_env(task);
        assert_eq!(env.config().effective_scene(), task.scene());
        let (a, info) = env.reset(4).unwrap();
        let (b, _) = env.reset(4).unwrap();
        assert_eq!(a.digest(), b.digest(), "{}", task.name());
        assert!(env.physics().divergence().is_none());
        let phase = info.phase.expect("tasks report a phase");
        assert!(["nav_a", "navigate"].contains(&phase.as_str()), "{}: {phase}", task.name());
        let held = object_held(env.physics(), ObjectKind::Banana);
        assert_eq!(held, task.starts_holding(), "{}: held = {held}", task.name());
        // the episode runs: holding still for a second neither succeeds nor collides
        for _ in 0..10 {
            let step = env.step(&hold(if task.starts_holding() { 0.0 } else { 1.0 })).unwrap();
            assert!(!step.terminated && !step.truncated && !step.info.collision, "{}: {:?}", task.name(), step.info);
        }
        if task.starts_holding() {
            assert!(object_held(env.physics(), ObjectKind::Banana), "{}: the grasp holds", task.name());
        }
    }
}

#[test]
fn an_object_released_inside_the_container_is_a_success_and_ends_the_episode() {
    let mut env = task_env(TaskId::PickPlaceEasy);
    env.reset(0).unwrap();
    let site = env.physics().id_of("site", MjtObjBase::mjOBJ_SITE, "container_inside").unwrap();
    let centre = env.physics().data().site_xpos()[site];
    let joint = object_joint(&env);
    // on the table next to the container: not a success
    let step = env.step(&hold(1.0)).unwrap();
    assert!(!step.info.success && !object_in_region(env.physics(), ObjectKind::Banana, "container_inside").unwrap());
    // dropped inside: a success once at rest
    let inside = Pose { pos: [centre[0], centre[1], centre[2] - 0.02], quat: [1.0, 0.0, 0.0, 0.0] };
    env.physics_mut().set_free_body_pose(joint, inside);
    env.physics_mut().forward();
    let mut last = None;
    for _ in 0..10 {
        let step = env.step(&hold(1.0)).unwrap();
        let done = step.terminated;
        last = Some(step);
        if done {
            break;
        }
    }
    let step = last.unwrap();
    assert!(step.info.success && step.terminated && step.reward == 1.0, "{:?}", step.info);
    assert_eq!(step.info.phase.as_deref(), Some("place"));
}

#[test]
fn a_held_object_inside_the_goal_is_not_yet_a_success() {
    let mut env = task_env(TaskId::ReachEasy);
    env.reset(0).unwrap();
    let status = TaskId::ReachEasy.status(env.physics(), ObjectKind::Banana).unwrap();
    assert!(!status.success && status.phase == Phase::Navigate);
    assert!(object_held(env.physics(), ObjectKind::Banana));
}

#[test]
fn the_door_counts_as_open_past_sixty_degrees() {
    let mut env = task_env(TaskId::OpenDoorKitchen);
    env.reset(0).unwrap();
    assert!(door_angle(env.physics()).unwrap().abs() < 1e-3);
    assert!(!TaskId::OpenDoorKitchen.status(env.physics(), ObjectKind::Banana).unwrap().success);
    let door = env.physics().id_of("joint", MjtObjBase::mjOBJ_JOINT, "door").unwrap();
    let adr = env.physics().model().jnt_qposadr()[door] as usize;
    env.physics_mut().data_mut().qpos_mut()[adr] = -1.2;
    env.physics_mut().forward();
    let status = TaskId::OpenDoorKitchen.status(env.physics(), ObjectKind::Banana).unwrap();
    assert!(status.success && status.phase == Phase::Open, "{status:?}");
    env.physics_mut().data_mut().qpos_mut()[adr] = -0.5;
    env.physics_mut().forward();
    assert!(!TaskId::OpenDoorKitchen.status(env.physics(), ObjectKind::Banana).unwrap().success);
}

#[test]
fn contacts_with_obstacles_are_collisions_and_the_grasp_is_not() {
    let mut env = task_env(TaskId::ReachEasy);
    env.reset(0).unwrap();
    // the grasped object touches both fingers: allowed
    let step = env.step(&hold(0.0)).unwrap();
    assert!(!step.info.collision, "{:?}", step.info.collision_pairs);
    // an obstacle moved onto the base: a collision naming the pair
    let obstacle = env.physics().id_of("body", MjtObjBase::mjOBJ_BODY, "obstacle_0").unwrap();
    let base = env.physics().base_pose();
    env.physics_mut().set_mocap_pose(obstacle, Pose { pos: [base[0] + 0.5, base[1], 0.0], quat: [1.0, 0.0, 0.0, 0.0] });
    let step = env.step(&hold(0.0)).unwrap();
    assert!(step.info.collision && step.info.collided, "{:?}", step.info);
    assert!(
        step.info.collision_pairs.iter().any(|p| p.geom1 == "chassis" && p.geom2 == "obstacle_0"),
        "{:?}",
        step.info.collision_pairs
    );
    let step = env.step(&hold(0.0)).unwrap();
    assert!(step.info.collided, "collided stays set for the episode");
}

#[test]
fn every_object_rests_where_the_reset_put_it() {
    // the eggplant, an ellipsoid of revolution, rolled along its side across the table (5 cm in
    // six seconds) until its contacts resisted rolling: the expert then closed on where it had been
    for task in [TaskId::PickPlaceEasy, TaskId::PickPlaceKitchen] {
        for object in ObjectKind::ALL {
            let mut env = Env::new(EnvConfig { task: Some(task), object, ..headless_config() }).unwrap();
            env.reset(100_000).unwrap();
            let joint = env.physics().id_of("joint", MjtObjBase::mjOBJ_JOINT, object.name()).unwrap();
            let (start, started) = (env.physics().free_body_pose(joint).pos, env.physics().time());
            for _ in 0..60 {
                env.step(&hold(1.0)).unwrap();
            }
            let end = env.physics().free_body_pose(joint).pos;
            let moved = (end[0] - start[0]).hypot(end[1] - start[1]);
            let seconds = env.physics().time() - started;
            assert!(moved < 0.005, "{} {}: moved {moved:.4} m in {seconds:.1} s", task.name(), object.name());
        }
    }
}

#[test]
fn the_shifted_placement_moves_the_goal() {
    let position = |placement| {
        let mut env =
            Env::new(EnvConfig { task: Some(TaskId::PickPlaceKitchen), placement, ..headless_config() }).unwrap();
        env.reset(0).unwrap();
        let site = env.physics().id_of("site", MjtObjBase::mjOBJ_SITE, "target_zone").unwrap();
        env.physics().data().site_xpos()[site]
    };
    let (nominal, shifted) = (position(Placement::Nominal), position(Placement::Shifted));
    assert!((shifted[0] - nominal[0] - 0.3).abs() < 1e-9, "{nominal:?} -> {shifted:?}");
    assert!(TaskId::parse("pick-place").unwrap_err().to_string().contains("pick-place-easy"));
}

#[test]
fn the_episode_length_is_the_time_limit_of_the_task_or_scene() {
    for task in [TaskId::WbcTwoTable, TaskId::ReachEasy, TaskId::PickPlaceKitchen] {
        let config = EnvConfig { task: Some(task), ..EnvConfig::default() };
        assert_eq!(config.episode_steps(), (task.time_limit() / config.env_dt).round() as usize, "{}", task.name());
    }
    assert_eq!(EnvConfig { task: Some(TaskId::WbcTwoTable), ..EnvConfig::default() }.episode_steps(), 1800);
    assert_eq!(EnvConfig::default().episode_steps(), 600, "a scene: 60 s");
    let capped = EnvConfig { task: Some(TaskId::WbcTwoTable), max_episode_steps: 50, ..EnvConfig::default() };
    assert_eq!(capped.episode_steps(), 50);
}

#[test]
fn the_registry_names_each_task_once_and_reads_its_names_back() {
    let names: Vec<&str> = TaskId::ALL.iter().map(|task| task.name()).collect();
    for (k, name) in names.iter().enumerate() {
        assert!(!names[..k].contains(name), "{name} is registered twice");
        let task = TaskId::parse(name).unwrap();
        assert_eq!(task, TaskId::ALL[k]);
        let json = serde_json::to_string(&task).unwrap();
        assert_eq!(json, format!("\"{name}\""));
        assert_eq!(serde_json::from_str::<TaskId>(&json).unwrap(), task);
    }
    let unknown = serde_json::from_str::<TaskId>("\"pick-place-hard\"").unwrap_err().to_string();
    assert!(unknown.contains("unknown task 'pick-place-hard'") && unknown.contains("reach-easy"), "{unknown}");
    let rows: Vec<&str> = TaskId::table_iii().map(TaskId::name).collect();
    assert_eq!(rows, ["reach-easy", "reach-kitchen", "pick-place-easy", "pick-place-kitchen", "open-door-kitchen"]);
}

#[test]
fn each_mission_agrees_with_the_reset_and_the_scene() {
    for &task in TaskId::ALL {
        let env = task_env(task);
        let scene = env.physics().scene();
        let layout = task.rules().start();
        match task.mission() {
            Mission::Deliver(delivery) => {
                assert_eq!(layout.object, delivery.pickup.map(|pickup| pickup.object), "{}", task.name());
                assert_eq!(task.starts_holding(), delivery.pickup.is_none(), "{}", task.name());
                assert_eq!(task.goal_site(), Some(delivery.goal.site), "{}", task.name());
                let goal = layout.goal.unwrap();
                assert_eq!((goal.0, goal.1), (delivery.goal.body, delivery.goal.stand), "{}", task.name());
                let mut bodies = vec![delivery.goal.body];
                bodies.extend(delivery.pickup.map(|pickup| pickup.table));
                bodies.extend(delivery.approach.map(|approach| approach.landmark));
                for body in bodies {
                    scene.body(body).unwrap_or_else(|e| panic!("{}: {e}", task.name()));
                }
                scene.surface(delivery.goal.survey).unwrap();
                scene.site(delivery.goal.site).unwrap();
            }
            Mission::OpenDoor(door) => {
                assert!(layout.goal.is_none() && task.goal_site().is_none() && !task.starts_holding());
                scene.body(door.appliance).unwrap();
                scene.door().unwrap();
            }
        }
    }
}

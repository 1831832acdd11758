//! The decoupled planner baseline: inverse kinematics, collision-free joint paths, fiducial
//! markers that need a line of sight, and whole episodes.

mod common;

use common::headless_config;
use m4d_agents::planner::{CollisionChecker, Estimate, Marker, inverse_kinematics, observe, plan_arm_path};
use m4d_agents::{Agent, DecoupledPlanner};
use m4d_agents::{no_hook, run_episode};
use m4d_controllers::kinematics::{ARM_START, DarkoKinematics, JointVector, Kinematics};
use m4d_controllers::panda;
use m4d_env::{ActionMode, Env, EnvConfig, ObjectKind, Pose, TaskId};
use mujoco_rs::prelude::MjtObjBase;
use nalgebra::Isometry3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn task_env(task: TaskId) -> Env {
    Env::new(EnvConfig { task: Some(task), action_mode: ActionMode::JointVelocity, ..headless_config() }).unwrap()
}

fn tcp(base: [f64; 3], q: &[f64; 7]) -> Isometry3<f64> {
    let mut full = JointVector::zeros();
    full[0] = base[0];
    full[1] = base[1];
    full[2] = base[2];
    for i in 0..7 {
        full[ARM_START + i] = q[i];
    }
    DarkoKinematics::default().forward(&full)
}

#[test]
fn inverse_kinematics_reaches_poses_of_known_configurations() {
    let base = [0.3, -0.2, 0.4];
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut solved = 0;
    for _ in 0..20 {
        use rand::Rng;
        let q: [f64; 7] = std::array::from_fn(|i| panda::READY[i] + rng.random_range(-0.5..0.5));
        let goal = tcp(base, &q);
        if let Some(solution) = inverse_kinematics(base, &panda::READY, &goal) {
            let reached = tcp(base, &solution);
            assert!((reached.translation.vector - goal.translation.vector).norm() < 0.003);
            assert!(reached.rotation.angle_to(&goal.rotation) < 0.03);
            for (i, q) in solution.iter().enumerate() {
                assert!(*q >= panda::Q_MIN[i] && *q <= panda::Q_MAX[i]);
            }
            solved += 1;
        }
    }
    assert!(solved >= 18, "IK solved {solved} of 20 poses near the ready pose");
    // far out of reach: no solution
    let far = Isometry3::translation(base[0] + 3.0, base[1], 1.0);
    assert!(inverse_kinematics(base, &panda::READY, &far).is_none());
}

#[test]
fn arm_paths_avoid_the_table_and_markers_need_a_line_of_sight() {
    let mut env = task_env(TaskId::PickPlaceEasy);
    env.reset(0).unwrap();
    // put the base next to table A and plan from the ready pose to a pose below the table top
    env.physics_mut().set_base_pose([2.1, 0.0, 0.0]);
    env.physics_mut().set_arm_qpos(panda::READY);
    env.physics_mut().forward();
    let checker = CollisionChecker::new(env.physics(), &["banana"]);
    assert!(checker.is_free(&panda::READY));
    let above = Isometry3::from_parts(
        nalgebra::Translation3::new(2.75, 0.2, 0.95),
        tcp([2.1, 0.0, 0.0], &panda::READY).rotation,
    );
    let goal = inverse_kinematics([2.1, 0.0, 0.0], &panda::READY, &above).expect("above the table is reachable");
    let path = plan_arm_path(&checker, &panda::READY, &goal, &mut ChaCha8Rng::seed_from_u64(3)).expect("a path");
    assert_eq!(path[0], panda::READY);
    assert_eq!(*path.last().unwrap(), goal);
    assert!(path.iter().all(|q| checker.is_free(q)));
    let inside = Isometry3::from_parts(nalgebra::Translation3::new(2.75, 0.2, 0.70), above.rotation);
    let through = inverse_kinematics([2.1, 0.0, 0.0], &panda::READY, &inside).expect("IK ignores the table");
    assert!(!checker.is_free(&through), "a TCP inside the table top collides");
    drop(checker);

    // at the start of reaching, the front camera sees the container marker on Table B
    let mut env = task_env(TaskId::ReachEasy);
    env.reset(0).unwrap();
    let container = env.physics().id_of("body", MjtObjBase::mjOBJ_BODY, "container").unwrap();
    let marker = Marker::Body { body: container, lift: 0.05 };
    let mut estimate = Estimate::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut seen = 0;
    for _ in 0..10 {
        seen += observe(env.physics(), marker, &mut estimate, &mut rng) as usize;
    }
    assert!(seen > 0, "the container ahead is seen");
    let truth = env.physics().data().xpos()[container];
    let p = estimate.pose().unwrap().translation.vector;
    assert!((p - nalgebra::Vector3::from(truth)).norm() < 0.05, "noisy but close: {p:?} vs {truth:?}");
    assert!((p - nalgebra::Vector3::from(truth)).norm() > 0.0, "readings are noisy");
    // an obstacle between the camera and the marker hides it
    let obstacle = env.physics().id_of("body", MjtObjBase::mjOBJ_BODY, "obstacle_0").unwrap();
    let [bx, by, _] = env.physics().base_pose();
    let middle = [(bx + truth[0]) / 2.0, (by + truth[1]) / 2.0, 0.0];
    env.physics_mut().set_mocap_pose(obstacle, Pose { pos: middle, quat: [1.0, 0.0, 0.0, 0.0] });
    env.physics_mut().forward();
    let mut hidden = Estimate::default();
    assert!((0..10).all(|_| !observe(env.physics(), marker, &mut hidden, &mut rng)), "an occluded marker is not seen");
    // and so does turning it away behind the robot
    env.physics_mut().set_mocap_pose(container, Pose { pos: [0.0, -1.5, 0.75], quat: [1.0, 0.0, 0.0, 0.0] });
    env.physics_mut().forward();
    let mut behind = Estimate::default();
    assert!(
        (0..10).all(|_| !observe(env.physics(), marker, &mut behind, &mut rng)),
        "a marker behind the robot is not seen"
    );
    assert_eq!(behind.count(), 0);
}

#[test]
fn the_planner_solves_reaching_and_opening_the_door_for_a_fixed_seed() {
    for task in [TaskId::ReachKitchen, TaskId::OpenDoorKitchen] {
        let mut env = task_env(task);
        let mut planner = DecoupledPlanner::new(task, ObjectKind::Banana);
        assert_eq!(planner.action_mode(), ActionMode::JointVelocity);
        let outcome = run_episode(&mut env, &mut planner, 2, no_hook).unwrap();
        assert!(
            outcome.success,
            "{}: {outcome:?}, stage {}, failure {:?}",
            task.name(),
            planner.stage(),
            planner.failure()
        );
    }
}

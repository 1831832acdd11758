//! The controller's collision dampers keep the chassis and the shoulder off the furniture when an
//! `ee_goal` lies beyond the far side of a table (without them the base drives on under the table
//! top until the shoulder hits its edge), and the sensor mounts that stand proud of the chassis
//! off an obstacle that the goal lies beyond.

mod common;

use m4d_env::{Action, ActionMode, EeGoalAction, Env, EnvConfig, Pose, TaskId};

/// Drives towards a goal 1.0 m beyond Table A's near edge (x = 2.6) for 8 s and returns the
/// colliding geom pairs seen and the closest the base centre came to the edge.
fn reach_far_over_table_a(collision_dampers: bool) -> (Vec<(String, String)>, f64) {
    let config = EnvConfig { action_mode: ActionMode::EeGoal, collision_dampers, ..common::headless_config() };
    let mut env = Env::new(config).unwrap();
    env.reset(0).unwrap();
    env.physics_mut().set_base_pose([1.6, 0.0, 0.0]);
    env.physics_mut().forward();
    let start = env.physics().ee_pose();
    let goal = Pose { pos: [3.6, 0.0, 1.05], quat: start.quat };
    let action = Action::EeGoal(EeGoalAction { pose: goal, gripper: 1.0, cam_pan: 0.0 });
    let mut pairs = Vec::new();
    let mut closest_base_x = f64::NEG_INFINITY;
    for _ in 0..80 {
        let step = env.step(&action).unwrap();
        for pair in step.info.collision_pairs {
            let pair = (pair.geom1, pair.geom2);
            if !pairs.contains(&pair) {
                pairs.push(pair);
            }
        }
        closest_base_x = closest_base_x.max(env.physics().base_pose()[0]);
    }
    (pairs, 2.6 - closest_base_x)
}

#[test]
fn the_shoulder_stops_short_of_the_table_edge_only_with_the_dampers() {
    let (free, free_gap) = reach_far_over_table_a(false);
    let (damped, damped_gap) = reach_far_over_table_a(true);
    println!("without dampers {free:?} (base {free_gap:.3} m from the edge); with {damped:?} ({damped_gap:.3} m)");
    assert!(
        free.iter().any(|(robot, scene)| robot == "link1_c" && scene == "table_a_top"),
        "without dampers the shoulder hits the table: {free:?}"
    );
    // the hand is not damped: it reaches over the table and brushes what lies there
    let watched = damped.iter().filter(|(robot, _)| robot == "link1_c" || robot == "chassis");
    assert_eq!(watched.count(), 0, "with the dampers the shoulder and chassis touch nothing: {damped:?}");
    assert!(damped_gap > free_gap + 0.03, "the base stops further back: {damped_gap:.3} against {free_gap:.3} m");
}

/// The robot geoms on the base: the chassis and the sensor mounts that stand proud of it.
const BASE_GEOMS: [&str; 4] = ["chassis", "front_cam_body", "lidar_front_body", "lidar_rear_body"];

/// In `pick-place-easy`'s first layout, faces the base towards obstacle 0 from 0.9 m off
/// (centre to centre), drives towards a goal 1.0 m beyond it for 8 s and returns the base's
/// geoms that touched an obstacle.
fn drive_at_obstacle(collision_dampers: bool) -> Vec<String> {
    let task = Some(TaskId::PickPlaceEasy);
    let config = EnvConfig { task, action_mode: ActionMode::EeGoal, collision_dampers, ..common::headless_config() };
    let mut env = Env::new(config).unwrap();
    env.reset(0).unwrap();
    let obstacle_body = env.physics().scene().obstacles[0];
    let [ox, oy, _] = env.physics().body_position(obstacle_body);
    env.physics_mut().set_base_pose([ox - 0.9, oy, 0.0]);
    env.physics_mut().forward();
    let start = env.physics().ee_pose();
    let goal = Pose { pos: [ox + 1.0, oy, start.pos[2]], quat: start.quat };
    let action = Action::EeGoal(EeGoalAction { pose: goal, gripper: 1.0, cam_pan: 0.0 });
    let mut touching = Vec::new();
    for _ in 0..80 {
        let step = env.step(&action).unwrap();
        for pair in step.info.collision_pairs {
            let robot = [&pair.geom1, &pair.geom2].into_iter().find(|g| BASE_GEOMS.contains(&g.as_str())).cloned();
            let other_is_obstacle = pair.geom1.starts_with("obstacle_") || pair.geom2.starts_with("obstacle_");
            if let Some(robot) = robot.filter(|r| other_is_obstacle && !touching.contains(r)) {
                touching.push(robot);
            }
        }
    }
    touching
}

#[test]
fn the_sensor_mounts_stop_short_of_an_obstacle_only_with_the_dampers() {
    let free = drive_at_obstacle(false);
    let damped = drive_at_obstacle(true);
    println!("base geoms touching obstacle 0: without dampers {free:?}, with {damped:?}");
    assert!(!free.is_empty(), "without dampers the base drives into the obstacle");
    assert!(damped.is_empty(), "with the dampers no part of the base touches it: {damped:?}");
}

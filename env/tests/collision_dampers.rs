//! The controller's collision dampers keep the chassis and the shoulder off the furniture when an
//! `ee_goal` lies beyond the far side of a table: without them the base drives on under the table
//! top until the shoulder hits its edge.

mod common;

use m4d_env::{Action, ActionMode, EeGoalAction, Env, EnvConfig, Pose};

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

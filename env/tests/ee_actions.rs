//! The `ee_goal` and `ee_twist` action modes drive the robot through the whole-body controller.

mod common;

use m4d_env::{Action, ActionMode, EeGoalAction, EeTwistAction, Env, EnvConfig, EnvError, Pose};

fn env(mode: ActionMode) -> Env {
    let mut env = Env::new(EnvConfig { action_mode: mode, ..common::headless_config() }).unwrap();
    env.reset(0).unwrap();
    env
}

#[test]
fn an_ee_goal_is_reached_by_the_whole_body() {
    let mut env = env(ActionMode::EeGoal);
    let start = env.physics().ee_pose();
    // 1.2 m ahead and 0.3 m to the side: beyond the arm's reach, so the base has to move
    let goal = Pose { pos: [start.pos[0] + 1.2, start.pos[1] + 0.3, start.pos[2] - 0.1], quat: start.quat };
    let action = Action::EeGoal(EeGoalAction { pose: goal, gripper: 1.0, cam_pan: 0.5 });
    let mut last = None;
    for _ in 0..80 {
        last = Some(env.step(&action).unwrap());
    }
    let step = last.unwrap();
    let ee = env.physics().ee_pose();
    let error =
        ((ee.pos[0] - goal.pos[0]).powi(2) + (ee.pos[1] - goal.pos[1]).powi(2) + (ee.pos[2] - goal.pos[2]).powi(2))
            .sqrt();
    assert!(error < 0.01, "TCP {:?} is {error:.4} m from the goal", ee.pos);
    assert!(env.physics().base_pose()[0] > 0.5, "the base moved forward: {:?}", env.physics().base_pose());
    assert!((env.physics().cam_angle() - 0.5).abs() < 0.02, "camera pan {}", env.physics().cam_angle());
    let controller = step.info.controller.expect("controller info");
    assert_eq!((controller.solves.ticks, controller.solves.failures), (10, 0));
    assert!(controller.arrived);
}

#[test]
fn an_ee_twist_moves_the_tcp_along_it() {
    let mut env = env(ActionMode::EeTwist);
    let start = env.physics().ee_pose();
    let action = Action::EeTwist(EeTwistAction { twist: [0.0, 0.1, 0.0, 0.0, 0.0, 0.0], gripper: 1.0, cam_pan: 0.0 });
    for _ in 0..20 {
        env.step(&action).unwrap();
    }
    let end = env.physics().ee_pose();
    let dy = end.pos[1] - start.pos[1];
    assert!((dy - 0.2).abs() < 0.03, "moved {dy:.3} m along y in 2 s at 0.1 m/s");
    assert!((end.pos[0] - start.pos[0]).abs() < 0.02 && (end.pos[2] - start.pos[2]).abs() < 0.02);
}

#[test]
fn a_zero_goal_quaternion_is_rejected_and_changes_nothing() {
    let mut env = env(ActionMode::EeGoal);
    let before = env.physics().snapshot();
    let goal = Pose { pos: [1.0, 0.0, 1.0], quat: [0.0; 4] };
    let error = env.step(&Action::EeGoal(EeGoalAction { pose: goal, gripper: 1.0, cam_pan: 0.0 })).unwrap_err();
    assert!(matches!(error, EnvError::InvalidAction { field: "quaternion", .. }), "{error}");
    assert_eq!(env.physics().snapshot(), before);
    let error = env.step(&Action::JointVelocity(Default::default())).unwrap_err();
    assert!(error.to_string().contains("mode 'joint_velocity' sent to an env in mode 'ee_goal'"), "{error}");
}

#[test]
fn flat_ee_actions_round_trip_and_unnormalised_quaternions_are_normalised() {
    let flat = [1.0, 2.0, 0.9, 2.0, 0.0, 0.0, 0.0, 0.5, 0.1];
    let action = Action::from_flat(ActionMode::EeGoal, &flat).unwrap();
    assert_eq!(action.to_flat(), flat.to_vec());
    let (clipped, fields) = action.clipped();
    assert!(fields.is_empty(), "{fields:?}");
    assert_eq!(clipped.to_flat()[3..7], [1.0, 0.0, 0.0, 0.0]);
    assert!(Action::from_flat(ActionMode::EeTwist, &[0.0; 9]).unwrap_err().to_string().contains("expected 8"));
}

#[test]
fn a_look_ahead_reports_the_goals_command_and_leaves_the_episode_as_it_was() {
    let mut looked = env(ActionMode::EeGoal);
    let mut plain = env(ActionMode::EeGoal);
    let start = looked.physics().ee_pose();
    let goal = |dx: f64| {
        let pose = Pose { pos: [start.pos[0] + dx, start.pos[1] - 0.2, start.pos[2]], quat: start.quat };
        EeGoalAction { pose, gripper: 0.5, cam_pan: 0.3 }
    };
    for step in 0..15 {
        let (label, executed) = (goal(0.8), goal(0.8 + 0.02 * (step % 3) as f64));
        let before = looked.physics().snapshot();
        let command = looked.joint_command_towards(&label).unwrap();
        assert_eq!(looked.physics().snapshot(), before, "step {step}: the look-ahead was undone");
        let a = looked.step(&Action::EeGoal(executed)).unwrap();
        let b = plain.step(&Action::EeGoal(executed)).unwrap();
        // the episode goes on bit for bit as without the look-ahead, solve counts included
        assert_eq!(looked.physics().snapshot(), plain.physics().snapshot(), "step {step}");
        assert_eq!(a.obs.proprio(), b.obs.proprio());
        let solves = |s: &m4d_env::Step| s.info.controller.as_ref().map(|c| (c.solves.ticks, c.solves.failures));
        assert_eq!(solves(&a), solves(&b));
        assert_eq!(looked.controller().stats().ticks, plain.controller().stats().ticks);
        if executed == label {
            assert_eq!(command, looked.last_joint_command(), "step {step}: the label's own command");
        } else {
            assert_ne!(command, looked.last_joint_command(), "step {step}: another goal, another command");
        }
    }
    let mut fresh = Env::new(EnvConfig { action_mode: ActionMode::EeGoal, ..common::headless_config() }).unwrap();
    let error = fresh.joint_command_towards(&goal(0.8)).unwrap_err();
    assert!(matches!(error, EnvError::StepBeforeReset), "{error}");
}

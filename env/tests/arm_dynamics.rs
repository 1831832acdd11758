//! The simulated arm moves like a Panda: every joint reaches its published velocity limit
//! under a saturated command and tracks a velocity step with the servo's stated time constant
//! (kv / kp = 0.03 s; about 35 ms to 63 % of the step), with little overshoot.

use m4d_controllers::panda;
use m4d_env::{ModelSource, Physics, SceneId};
use mujoco_rs::prelude::*;

/// The arm alone: contacts off, so that the test measures the servo and not a collision of a
/// link with the base at an extreme start angle.
fn arm_only() -> Physics {
    let model = ModelSource::Embedded(SceneId::TwoTable).load().expect("scene compiles");
    let mut physics = Physics::new(model, "two_table").expect("robot");
    physics.data_mut().model_opt_mut().disableflags |= MjtDisableBit::mjDSBL_CONTACT as i32;
    physics
}

/// Commands `velocity` to arm joint `joint` (others held) for `seconds`, from a start a little
/// inside the limit it moves away from, and returns (time, joint velocity) per physics step.
fn velocity_response(joint: usize, velocity: f64, seconds: f64) -> Vec<(f64, f64)> {
    let mut physics = arm_only();
    let mut q = panda::READY;
    q[joint] = if velocity > 0.0 { panda::Q_MIN[joint] + 0.15 } else { panda::Q_MAX[joint] - 0.15 };
    physics.set_arm_qpos(q);
    physics.forward();
    let (actuator, dof) = (physics.robot().arm_act[joint].id, physics.robot().arm[joint].dof);
    let steps = (seconds / physics.timestep()).round() as usize;
    (0..steps)
        .map(|_| {
            physics.data_mut().ctrl_mut()[actuator] = velocity;
            physics.step(1);
            (physics.time(), physics.data().qvel()[dof])
        })
        .collect()
}

#[test]
fn a_saturated_command_reaches_each_joints_velocity_limit() {
    for joint in 0..7 {
        for sign in [1.0, -1.0] {
            let limit = panda::QD_MAX[joint];
            let response = velocity_response(joint, sign * limit, 0.6);
            let peak = response.iter().map(|(_, v)| sign * v).fold(f64::NEG_INFINITY, f64::max);
            assert!(
                peak >= 0.95 * limit,
                "joint{} ({sign:+}): peak {peak:.3} rad/s against the limit {limit} rad/s",
                joint + 1
            );
            let settled = response.iter().rev().take(50).map(|(_, v)| sign * v).sum::<f64>() / 50.0;
            assert!((settled - limit).abs() < 0.02 * limit, "joint{}: settles at {settled:.3} rad/s", joint + 1);
        }
    }
}

#[test]
fn a_velocity_step_is_tracked_within_the_servo_time_constant() {
    for joint in 0..7 {
        let step = 0.5;
        let response = velocity_response(joint, step, 0.4);
        let rise = response.iter().find(|(_, v)| *v >= 0.632 * step).map(|(t, _)| *t).expect("reaches 63 %");
        let overshoot = response.iter().map(|(_, v)| *v).fold(f64::NEG_INFINITY, f64::max) / step - 1.0;
        assert!((0.02..=0.05).contains(&rise), "joint{}: 63 % of the step after {:.0} ms", joint + 1, rise * 1e3);
        assert!(overshoot < 0.05, "joint{}: overshoot {:.1} %", joint + 1, overshoot * 100.0);
    }
}

#[test]
fn arm_joints_carry_no_passive_damping() {
    let physics = arm_only();
    for joint in physics.robot().arm {
        assert_eq!(physics.model().dof_damping()[joint.dof], 0.0, "the servos damp the arm, not the joints");
    }
}

//! Every preset bounds each command around the previous one by the acceleration limits, and
//! relaxes the bounds (counted) rather than stopping dead when they cannot hold.

use m4d_controllers::acceleration::{AccelerationLimits, PANDA_ACCELERATION, Relaxation};
use m4d_controllers::controller::{ControllerConfig, Preset, WholeBodyController};
use m4d_controllers::kinematics::{ARM_START, DOF, JointVector, Kinematics, ready_configuration};
use m4d_controllers::panda;
use nalgebra::{Isometry3, Translation3, Vector3};

const DT: f64 = 0.01;

#[test]
fn commands_ramp_within_the_acceleration_limits_for_every_preset() {
    let step = AccelerationLimits::default().step(DT, 1.0);
    for preset in Preset::PAPER {
        let mut controller = WholeBodyController::from_preset(preset);
        let mut q = ready_configuration();
        let start = controller.kinematics().forward(&q);
        // a goal 2 m away and 0.2 m up: the servo asks for its full speed at once
        let goal = Isometry3::from_parts(
            Translation3::from(start.translation.vector + Vector3::new(2.0, 0.5, 0.2)),
            start.rotation,
        );
        let mut previous = JointVector::zeros();
        let mut fastest_base = 0.0_f64;
        for tick in 0..300 {
            let out = controller.tick_to_goal(&q, &goal, &[]);
            assert!(out.status.is_solved(), "{} tick {tick}: {:?}", preset.name(), out.status);
            if out.relaxation != Relaxation::None {
                // a damper demanded more than the limits give; judged below by its count
                previous = out.qdot;
                q += out.qdot * DT;
                continue;
            }
            for k in 0..DOF {
                let change = (out.qdot[k] - previous[k]).abs();
                assert!(change <= step[k] + 1e-9, "{} tick {tick}: velocity {k} changed by {change}", preset.name());
            }
            previous = out.qdot;
            fastest_base = fastest_base.max(out.qdot[0].hypot(out.qdot[1]));
            q += out.qdot * DT;
        }
        // a ramp, not a standstill: the base reaches its speed within the three seconds
        assert!(fastest_base > 0.2, "{}: base speed only {fastest_base:.3} m/s", preset.name());
        let relaxed = controller.stats().acceleration_widened + controller.stats().acceleration_dropped;
        assert!(relaxed <= 3, "{}: {relaxed} of 300 ticks relaxed the bounds", preset.name());
    }
}

#[test]
fn an_infeasible_stop_relaxes_the_bounds_and_is_counted() {
    // joint 4 at full speed towards its upper limit, already inside the damper's stop distance:
    // the damper demands reversal, which the acceleration limit cannot give in one tick
    let mut controller = WholeBodyController::from_preset(Preset::RemQp);
    let mut q = ready_configuration();
    q[ARM_START + 3] = panda::Q_MAX[3] - 0.05;
    let mut moving = JointVector::zeros();
    moving[ARM_START + 3] = panda::QD_MAX[3];
    controller.reset_motion(moving);
    let goal = controller.kinematics().forward(&q);
    let out = controller.tick_to_goal(&q, &goal, &[]);
    assert!(out.status.is_solved(), "{:?}", out.status);
    assert_ne!(out.relaxation, Relaxation::None);
    let joint4 = out.qdot[ARM_START + 3];
    assert!(joint4 <= 0.0, "the damper still holds: joint 4 commanded {joint4}");
    // the other joints keep to their bounds around rest
    for i in [0, 1, 2, 4, 5, 6] {
        let limit =
            PANDA_ACCELERATION[i] * DT * ControllerConfig::default().constraints.acceleration.unwrap().relax_factor;
        assert!(out.qdot[ARM_START + i].abs() <= limit + 1e-9, "joint{} = {}", i + 1, out.qdot[ARM_START + i]);
    }
    let stats = controller.stats();
    assert_eq!(stats.acceleration_widened + stats.acceleration_dropped, 1, "{stats:?}");
    assert_eq!(stats.failures, 0);
}

#[test]
fn without_acceleration_limits_the_first_command_may_jump() {
    let mut config = ControllerConfig::preset(Preset::RemQp);
    config.constraints.acceleration = None;
    let mut controller = WholeBodyController::new(config).unwrap();
    let q = ready_configuration();
    let start = controller.kinematics().forward(&q);
    let goal = Isometry3::from_parts(
        Translation3::from(start.translation.vector + Vector3::new(2.0, 0.0, 0.0)),
        start.rotation,
    );
    let step = AccelerationLimits::default().step(DT, 1.0);
    let out = controller.tick_to_goal(&q, &goal, &[]);
    assert!((0..DOF).any(|k| out.qdot[k].abs() > 2.0 * step[k]), "an unbounded first command: {:?}", out.qdot);
    let bounded = WholeBodyController::from_preset(Preset::RemQp).tick_to_goal(&q, &goal, &[]);
    assert!((0..DOF).all(|k| bounded.qdot[k].abs() <= step[k] + 1e-12), "the bounded one ramps: {:?}", bounded.qdot);
}

#[test]
fn invalid_acceleration_settings_are_refused() {
    let mut config = ControllerConfig::preset(Preset::Baseline);
    config.constraints.acceleration = Some(AccelerationLimits { base: [1.0, -1.0, 2.0], ..Default::default() });
    assert!(WholeBodyController::new(config).unwrap_err().to_string().contains("acceleration.base"));
    let mut controller = WholeBodyController::from_preset(Preset::Baseline);
    assert!(controller.set_period(0.0).unwrap_err().to_string().contains("control period"));
}

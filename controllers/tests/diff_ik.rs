//! The `diff-ik` preset (HoMeR's whole-body controller as mink's differential IK): it reaches
//! a goal pose, keeps the base still where the arm suffices (base damping), and pulls the arm
//! towards its rest pose without moving the TCP (posture task in the task's null space).

use m4d_controllers::controller::{ControllerConfig, Preset, WholeBodyController};
use m4d_controllers::kinematics::{ARM_START, Kinematics, ready_configuration};
use m4d_controllers::panda;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

const DT: f64 = 0.01;

fn errors(controller: &WholeBodyController, q: &m4d_controllers::JointVector, goal: &Isometry3<f64>) -> (f64, f64) {
    let pose = controller.kinematics().forward(q);
    let position = (goal.translation.vector - pose.translation.vector).norm();
    let angle = (goal.rotation * pose.rotation.inverse()).angle();
    (position, angle)
}

#[test]
fn diff_ik_reaches_a_goal_pose_mostly_with_the_arm() {
    let mut controller = WholeBodyController::from_preset(Preset::DiffIk);
    let mut q = ready_configuration();
    let start = controller.kinematics().forward(&q);
    let goal = Isometry3::from_parts(
        Translation3::from(start.translation.vector + Vector3::new(0.15, 0.1, -0.1)),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 0.3) * start.rotation,
    );
    let mut base_path = 0.0;
    let mut reached = None;
    for tick in 0..600 {
        let out = controller.tick_to_goal(&q, &goal, &[]);
        assert!(out.status.is_solved(), "tick {tick}: {:?}", out.status);
        base_path += out.qdot[0].hypot(out.qdot[1]) * DT;
        q += out.qdot * DT;
        let (position, angle) = errors(&controller, &q, &goal);
        if position < 0.01 && angle < 0.05 {
            reached = Some(tick);
            break;
        }
    }
    let tick = reached.unwrap_or_else(|| panic!("not reached: errors {:?}", errors(&controller, &q, &goal)));
    println!("diff-ik reached the goal in {} ticks, base path {base_path:.4} m", tick + 1);
    assert!(tick < 500, "reached only after {tick} ticks");
    // the damped base moves far less than the TCP did (0.21 m)
    assert!(base_path < 0.1, "the base travelled {base_path:.3} m");
    for i in 0..7 {
        assert!((panda::Q_MIN[i]..=panda::Q_MAX[i]).contains(&q[ARM_START + i]), "joint {i} out of its limits");
    }
}

#[test]
fn the_posture_task_moves_the_arm_home_while_the_tcp_holds() {
    let mut controller = WholeBodyController::from_preset(Preset::DiffIk);
    let mut q = ready_configuration();
    q[ARM_START] += 0.4;
    q[ARM_START + 2] -= 0.3;
    let hold = controller.kinematics().forward(&q);
    let home_error = |q: &m4d_controllers::JointVector| -> f64 {
        (0..7).map(|i| (q[ARM_START + i] - panda::READY[i]).powi(2)).sum::<f64>().sqrt()
    };
    let before = home_error(&q);
    for _ in 0..500 {
        let out = controller.tick_to_goal(&q, &hold, &[]);
        q += out.qdot * DT;
    }
    let (position, angle) = errors(&controller, &q, &hold);
    assert!(position < 0.01 && angle < 0.05, "the TCP drifted: {position:.4} m, {angle:.4} rad");
    println!("posture error {before:.3} -> {:.3} rad, TCP drift {position:.4} m", home_error(&q));
    assert!(home_error(&q) < 0.8 * before, "posture error {before:.3} -> {:.3} rad", home_error(&q));
    // without the posture task the arm stays where it was
    let mut config = ControllerConfig::preset(Preset::DiffIk);
    config.posture = None;
    let mut still = WholeBodyController::new(config).unwrap();
    let mut p = ready_configuration();
    p[ARM_START] += 0.4;
    p[ARM_START + 2] -= 0.3;
    for _ in 0..500 {
        let out = still.tick_to_goal(&p, &hold, &[]);
        p += out.qdot * DT;
    }
    assert!((home_error(&p) - before).abs() < 0.05, "{before:.3} -> {:.3}", home_error(&p));
}

#[test]
fn bad_posture_settings_are_refused_by_name() {
    let mut config = ControllerConfig::preset(Preset::DiffIk);
    config.posture.as_mut().unwrap().cost = f64::NAN;
    let error = WholeBodyController::new(config).unwrap_err().to_string();
    assert!(error.contains("posture"), "{error}");
    assert_eq!(Preset::parse("diff-ik").unwrap(), Preset::DiffIk);
    assert!(!Preset::PAPER.contains(&Preset::DiffIk), "Tables I and II keep the paper's four");
}

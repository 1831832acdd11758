//! Closed-loop rollouts on the kinematic model (q += qdot dt): dampers keep joints off their
//! limits, and the ICN preference keeps the arm better conditioned near a singularity.

use m4d_controllers::controller::{ControllerConfig, Preset, WholeBodyController};
use m4d_controllers::kinematics::{ARM_START, Kinematics, Twist};
use m4d_controllers::manipulability::icn;
use m4d_controllers::panda;
use nalgebra::{Isometry3, Translation3, Vector3};

const DT: f64 = 0.01;

use m4d_controllers::kinematics::ready_configuration as ready;

#[test]
fn joint_dampers_stop_the_arm_before_its_limits() {
    // a base that cannot turn and a goal twist that keeps spinning the hand about the vertical
    let mut config = ControllerConfig::preset(Preset::RemQp);
    config.constraints.base_velocity = [1e-6, 1e-6, 1e-6];
    let mut controller = WholeBodyController::new(config).unwrap();
    let mut q = ready();
    let spin = Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let mut closest = f64::INFINITY;
    for _ in 0..3000 {
        let out = controller.tick_twist(&q, &spin, &[]);
        assert!(out.status.is_solved());
        q += out.qdot * DT;
        for i in 0..7 {
            let qi = q[ARM_START + i];
            closest = closest.min(qi - panda::Q_MIN[i]).min(panda::Q_MAX[i] - qi);
        }
    }
    assert!(closest > 0.05, "a joint came within {closest:.4} rad of its limit");
    assert!(closest < 0.5, "the spin should drive some joint into its damper (closest {closest:.3})");
}

fn min_icn_reaching_up(preset: Preset) -> f64 {
    // a goal high above the base, which the arm can only reach stretched (near its singularity)
    let mut controller = WholeBodyController::from_preset(preset);
    let mut q = ready();
    let start = controller.kinematics().forward(&q);
    let goal = Isometry3::from_parts(
        Translation3::from(start.translation.vector + Vector3::new(0.0, 0.0, 0.45)),
        start.rotation,
    );
    let mut lowest = f64::INFINITY;
    for _ in 0..800 {
        let out = controller.tick_to_goal(&q, &goal, &[]);
        assert!(out.status.is_solved());
        q += out.qdot * DT;
        lowest = lowest.min(icn(&controller.kinematics().jacobian(&q)));
    }
    lowest
}

#[test]
fn rem_qp_keeps_the_icn_higher_than_the_baseline_near_a_singularity() {
    let (baseline, rem_qp) = (min_icn_reaching_up(Preset::Baseline), min_icn_reaching_up(Preset::RemQp));
    eprintln!("lowest ICN reaching up: baseline {baseline:.4}, ReM-QP {rem_qp:.4}");
    assert!(rem_qp > baseline, "lowest ICN: ReM-QP {rem_qp:.4} vs baseline {baseline:.4}");
}

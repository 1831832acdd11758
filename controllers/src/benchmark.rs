//! The setup the controller benchmarks share (criterion benches and `m4d bench`), so that both
//! measure the same thing: the reference case, a slightly perturbed ready pose and a goal 0.9 m
//! away, which activates base motion, the manipulability and ICN preferences and several
//! constraints; and the controllers whose control tick is timed.

use nalgebra::{Isometry3, Translation3, Vector3};

use crate::controller::{ControllerConfig, IcnGradient, Preset};
use crate::kinematics::{ARM_START, DarkoKinematics, JointVector, Kinematics};
use crate::panda;

/// Configuration and goal of the reference case.
pub fn reference_case() -> (JointVector, Isometry3<f64>) {
    let mut q = JointVector::zeros();
    q[2] = 0.3;
    for i in 0..7 {
        q[ARM_START + i] = panda::READY[i] + 0.1 * (i as f64).sin();
    }
    let ee = DarkoKinematics::default().forward(&q);
    let goal =
        Isometry3::from_parts(Translation3::from(ee.translation.vector + Vector3::new(0.8, 0.3, -0.2)), ee.rotation);
    (q, goal)
}

/// The controllers whose full control tick the benchmarks time, by name: the four presets as
/// configured, then ReM-QP with the analytic ICN gradient (same gain), with and without the
/// acceleration bounds.
pub fn tick_cases() -> Vec<(String, ControllerConfig)> {
    let mut cases: Vec<(String, ControllerConfig)> =
        Preset::PAPER.iter().map(|p| (p.name().to_owned(), ControllerConfig::preset(*p))).collect();
    let mut analytic = ControllerConfig::preset(Preset::RemQp);
    if let Some(icn) = analytic.icn.as_mut() {
        icn.gradient = IcnGradient::Analytic;
    }
    let mut unbounded = analytic.clone();
    unbounded.constraints.acceleration = None;
    cases.push(("rem-qp with the analytic ICN gradient".to_owned(), analytic));
    cases.push(("rem-qp with the analytic ICN gradient, no acceleration bounds".to_owned(), unbounded));
    cases
}

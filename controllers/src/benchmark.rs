//! The reference case of the controller benchmarks (criterion benches and `m4d bench`): a
//! slightly perturbed ready pose and a goal 0.9 m away, which activates base motion, the
//! manipulability and ICN preferences and several constraints.

use nalgebra::{Isometry3, Translation3, Vector3};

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

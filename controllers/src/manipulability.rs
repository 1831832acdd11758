//! Manipulability measures and their gradients: Yoshikawa's manipulability of the arm (the
//! holistic controller's preference) and the inverse condition number of the whole-body
//! Jacobian (ReM-QP's preference, eq. 13-14).

use nalgebra::{Matrix6, SMatrix, SVector};

use crate::kinematics::{ARM_START, DOF, Jacobian, JointVector, KinematicState, Kinematics};

/// The arm's 6 x 7 block of a whole-body Jacobian.
pub type ArmJacobian = SMatrix<f64, 6, 7>;

fn arm_block(j: &Jacobian) -> ArmJacobian {
    j.fixed_view::<6, 7>(0, ARM_START).into_owned()
}

/// Yoshikawa's manipulability `sqrt(det(J J^T))` of the arm.
pub fn yoshikawa(jacobian: &Jacobian) -> f64 {
    let j = arm_block(jacobian);
    (j * j.transpose()).determinant().max(0.0).sqrt()
}

/// Gradient of Yoshikawa's manipulability over the arm joints:
/// `dm/dq_i = m vec(J H_i^T)^T vec((J J^T)^-1)`; zero where the arm is singular.
pub fn yoshikawa_gradient(state: &KinematicState, hessian: &[Jacobian; DOF]) -> SVector<f64, 7> {
    let j = arm_block(&state.jacobian);
    let jjt = j * j.transpose();
    let m = jjt.determinant().max(0.0).sqrt();
    let Some(inverse) = jjt.try_inverse() else { return SVector::zeros() };
    SVector::from_fn(|i, _| {
        let h = arm_block(&hessian[ARM_START + i]);
        m * (j * h.transpose()).component_mul(&inverse).sum()
    })
}

/// Inverse condition number `sigma_min / sigma_max` of a whole-body Jacobian, in [0, 1].
pub fn icn(jacobian: &Jacobian) -> f64 {
    let jjt: Matrix6<f64> = jacobian * jacobian.transpose();
    let eigen = jjt.symmetric_eigenvalues();
    let (min, max) = eigen.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), &l| (lo.min(l), hi.max(l)));
    if max <= 0.0 { 0.0 } else { (min.max(0.0) / max).sqrt() }
}

/// The ICN gradient by centred finite differences (eq. 14).
///
/// Only the arm joints are differenced: the base pose enters the world-frame Jacobian through
/// rotations on both sides (`J' = R6 J M` with orthogonal `R6` and `M`), which leave the
/// singular values unchanged, so the base entries are exactly zero.
pub fn icn_gradient_fd(model: &impl Kinematics, q: &JointVector, delta: f64) -> JointVector {
    let mut gradient = JointVector::zeros();
    for i in ARM_START..DOF {
        let (mut plus, mut minus) = (*q, *q);
        plus[i] += delta;
        minus[i] -= delta;
        gradient[i] = (icn(&model.jacobian(&plus)) - icn(&model.jacobian(&minus))) / (2.0 * delta);
    }
    gradient
}

/// The ICN gradient from the kinematic Hessian: with `J = U S V^T`,
/// `d sigma_k / d q_i = u_k^T H_i v_k`.
pub fn icn_gradient_analytic(state: &KinematicState, hessian: &[Jacobian; DOF]) -> JointVector {
    let svd = state.jacobian.svd(true, true);
    let (u, v_t) = (svd.u.expect("U requested"), svd.v_t.expect("V^T requested"));
    let s = svd.singular_values;
    let (kmin, kmax) = (s.imin(), s.imax());
    let (smin, smax) = (s[kmin], s[kmax]);
    if smax <= 0.0 {
        return JointVector::zeros();
    }
    JointVector::from_fn(|i, _| {
        let dsigma = |k: usize| (u.column(k).transpose() * hessian[i] * v_t.row(k).transpose())[0];
        (dsigma(kmin) * smax - smin * dsigma(kmax)) / (smax * smax)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::DarkoKinematics;

    use crate::kinematics::ready_configuration as ready;

    #[test]
    fn the_analytic_icn_gradient_matches_finite_differences() {
        let model = DarkoKinematics::default();
        for k in 0..20 {
            let mut q = ready();
            for i in 0..7 {
                q[ARM_START + i] += 0.3 * ((k * 7 + i) as f64).sin();
            }
            let state = model.state(&q);
            let analytic = icn_gradient_analytic(&state, &state.hessian());
            let numeric = icn_gradient_fd(&model, &q, 1e-6);
            assert!((analytic - numeric).norm() < 1e-6, "config {k}: {analytic} vs {numeric}");
            assert!(analytic.fixed_rows::<3>(0).norm() < 1e-9, "ICN does not depend on the base pose");
            let mut moved = q;
            moved[0] += 1.3;
            moved[1] -= 0.7;
            moved[2] += 2.1;
            assert!((icn(&model.jacobian(&moved)) - icn(&state.jacobian)).abs() < 1e-12);
        }
    }

    #[test]
    fn the_finite_difference_gradient_predicts_the_icn_change() {
        let model = DarkoKinematics::default();
        let q = ready();
        let gradient = icn_gradient_fd(&model, &q, 1e-4);
        let step = gradient.normalize() * 1e-4;
        let predicted = gradient.dot(&step);
        let actual = icn(&model.jacobian(&(q + step))) - icn(&model.jacobian(&q));
        assert!((predicted - actual).abs() < 1e-2 * predicted.abs(), "{predicted} vs {actual}");
        assert!(actual > 0.0, "ascending the gradient raises the ICN");
    }

    #[test]
    fn the_manipulability_gradient_matches_finite_differences() {
        let model = DarkoKinematics::default();
        let q = ready();
        let state = model.state(&q);
        let analytic = yoshikawa_gradient(&state, &state.hessian());
        for i in 0..7 {
            let h = 1e-6;
            let (mut qp, mut qm) = (q, q);
            qp[ARM_START + i] += h;
            qm[ARM_START + i] -= h;
            let numeric = (yoshikawa(&model.jacobian(&qp)) - yoshikawa(&model.jacobian(&qm))) / (2.0 * h);
            assert!((numeric - analytic[i]).abs() < 1e-7, "joint {i}: {numeric} vs {}", analytic[i]);
        }
    }

    #[test]
    fn a_stretched_arm_is_ill_conditioned() {
        let model = DarkoKinematics::default();
        let mut stretched = JointVector::zeros();
        stretched[ARM_START + 3] = -0.0698; // elbow straight at its limit
        stretched[ARM_START + 5] = 0.0;
        assert!(icn(&model.jacobian(&stretched)) < icn(&model.jacobian(&ready())));
        assert!(yoshikawa(&model.jacobian(&stretched)) < yoshikawa(&model.jacobian(&ready())));
    }
}

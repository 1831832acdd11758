//! Whole-body kinematics of DARKO: forward kinematics, the 6 x 10 world-frame Jacobian and the
//! kinematic Hessian, analytic and in pure Rust.
//!
//! Generalised coordinates `q = [x, y, yaw, q1..q7]`: the base's world position and heading
//! (MuJoCo's `base_x`, `base_y`, `base_yaw` joints) followed by the Panda joints. Twists and
//! Jacobian rows are `[v; w]`: linear velocity of the tool centre point, then angular velocity,
//! both in the world frame.

use nalgebra::{Isometry3, Matrix3, SMatrix, SVector, Translation3, UnitQuaternion, Vector3};

use crate::{darko, panda};

/// Number of whole-body coordinates: three base coordinates and seven arm joints.
pub const DOF: usize = 10;
/// Index of the first arm joint in `q`.
pub const ARM_START: usize = 3;

/// Whole-body coordinates or velocities.
pub type JointVector = SVector<f64, DOF>;
/// A world-frame twist `[v; w]`.
pub type Twist = SVector<f64, 6>;
/// The whole-body Jacobian: world-frame twist of the TCP per unit of each coordinate's rate.
pub type Jacobian = SMatrix<f64, 6, DOF>;

/// Pose and Jacobian at one configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct KinematicState {
    /// TCP pose in the world.
    pub ee: Isometry3<f64>,
    /// Whole-body Jacobian at `q`.
    pub jacobian: Jacobian,
    /// World axis of each coordinate's motion (for the Hessian).
    axes: [Vector3<f64>; DOF],
}

/// A kinematic model of a mobile manipulator with `DOF` coordinates.
pub trait Kinematics {
    /// Pose of the TCP and the whole-body Jacobian at `q`.
    fn state(&self, q: &JointVector) -> KinematicState;

    /// Pose of the TCP at `q`.
    fn forward(&self, q: &JointVector) -> Isometry3<f64> {
        self.state(q).ee
    }

    /// The whole-body Jacobian at `q`.
    fn jacobian(&self, q: &JointVector) -> Jacobian {
        self.state(q).jacobian
    }
}

/// The base at the world origin facing +x and the arm in the Panda's ready pose.
pub fn ready_configuration() -> JointVector {
    let mut q = JointVector::zeros();
    q.fixed_rows_mut::<7>(ARM_START).copy_from_slice(&panda::READY);
    q
}

/// Analytic DARKO model: holonomic base, Panda on its mount, hand and TCP.
#[derive(Debug, Clone)]
pub struct DarkoKinematics {
    mount: Vector3<f64>,
    flange_to_tcp: Isometry3<f64>,
}

impl Default for DarkoKinematics {
    fn default() -> Self {
        let flange = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, panda::FLANGE_OFFSET),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), panda::HAND_YAW),
        );
        let tcp = Isometry3::translation(0.0, 0.0, panda::TCP_OFFSET);
        Self { mount: Vector3::from(darko::ARM_MOUNT), flange_to_tcp: flange * tcp }
    }
}

/// `RotX(alpha) * TransX(a) * RotZ(theta) * TransZ(d)`, the modified-DH link transform.
fn dh_transform(row: &panda::DhRow, theta: f64) -> Isometry3<f64> {
    let (sa, ca) = row.alpha.sin_cos();
    let (st, ct) = theta.sin_cos();
    let rotation = Matrix3::new(ct, -st, 0.0, st * ca, ct * ca, -sa, st * sa, ct * sa, ca);
    let translation = Vector3::new(row.a, -sa * row.d, ca * row.d);
    Isometry3::from_parts(
        Translation3::from(translation),
        UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(rotation)),
    )
}

impl Kinematics for DarkoKinematics {
    fn state(&self, q: &JointVector) -> KinematicState {
        let mut axes = [Vector3::zeros(); DOF];
        let mut origins = [Vector3::zeros(); DOF];
        // base: world slides along x and y, then yaw about the vertical through the base origin
        axes[0] = Vector3::x();
        axes[1] = Vector3::y();
        axes[2] = Vector3::z();
        origins[2] = Vector3::new(q[0], q[1], 0.0);
        let base = Isometry3::from_parts(
            Translation3::new(q[0], q[1], 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), q[2]),
        );
        let mut frame = base * Isometry3::translation(self.mount.x, self.mount.y, self.mount.z);
        for (i, row) in panda::DH.iter().enumerate() {
            frame *= dh_transform(row, q[ARM_START + i]);
            axes[ARM_START + i] = frame.rotation * Vector3::z();
            origins[ARM_START + i] = frame.translation.vector;
        }
        let ee = frame * self.flange_to_tcp;
        let p = ee.translation.vector;
        let mut jacobian = Jacobian::zeros();
        for k in 0..DOF {
            let (v, w) = if k < 2 { (axes[k], Vector3::zeros()) } else { (axes[k].cross(&(p - origins[k])), axes[k]) };
            jacobian.fixed_view_mut::<3, 1>(0, k).copy_from(&v);
            jacobian.fixed_view_mut::<3, 1>(3, k).copy_from(&w);
        }
        KinematicState { ee, jacobian, axes }
    }
}

impl KinematicState {
    /// The kinematic Hessian: `hessian[k] = dJ/dq_k`, from the Jacobian's own columns
    /// (revolute column i, coordinate k: `w_min x J_max` for the linear part and `w_k x w_i`
    /// for the angular part when k < i; prismatic base slides do not change the Jacobian).
    pub fn hessian(&self) -> [Jacobian; DOF] {
        let mut hessian = [Jacobian::zeros(); DOF];
        let revolute = |k: usize| k >= 2;
        let jv = |k: usize| -> Vector3<f64> { self.jacobian.fixed_view::<3, 1>(0, k).into_owned() };
        for (k, h) in hessian.iter_mut().enumerate() {
            if !revolute(k) {
                continue;
            }
            for i in 2..DOF {
                let (a, b) = if k <= i { (k, i) } else { (i, k) };
                let dv = self.axes[a].cross(&jv(b));
                let dw = if k < i { self.axes[k].cross(&self.axes[i]) } else { Vector3::zeros() };
                h.fixed_view_mut::<3, 1>(0, i).copy_from(&dv);
                h.fixed_view_mut::<3, 1>(3, i).copy_from(&dw);
            }
        }
        hessian
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_q(seed: u64) -> JointVector {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut q = JointVector::zeros();
        q[0] = rng.random_range(-3.0..3.0);
        q[1] = rng.random_range(-3.0..3.0);
        q[2] = rng.random_range(-3.0..3.0);
        for i in 0..7 {
            q[ARM_START + i] = rng.random_range(panda::Q_MIN[i]..panda::Q_MAX[i]);
        }
        q
    }

    fn twist_between(a: &Isometry3<f64>, b: &Isometry3<f64>, dt: f64) -> Twist {
        let v = (b.translation.vector - a.translation.vector) / dt;
        let w = (b.rotation * a.rotation.inverse()).scaled_axis() / dt;
        Twist::new(v.x, v.y, v.z, w.x, w.y, w.z)
    }

    #[test]
    fn the_jacobian_matches_finite_differences_of_the_pose() {
        let model = DarkoKinematics::default();
        for seed in 0..50 {
            let q = sample_q(seed);
            let state = model.state(&q);
            for k in 0..DOF {
                let h = 1e-6;
                let (mut qp, mut qm) = (q, q);
                qp[k] += h;
                qm[k] -= h;
                let numeric = twist_between(&model.forward(&qm), &model.forward(&qp), 2.0 * h);
                let column = state.jacobian.column(k);
                assert!((numeric - column).norm() < 1e-6, "seed {seed} column {k}: {numeric} vs {column}");
            }
        }
    }

    #[test]
    fn the_hessian_matches_finite_differences_of_the_jacobian() {
        let model = DarkoKinematics::default();
        for seed in 0..50 {
            let q = sample_q(seed);
            let hessian = model.state(&q).hessian();
            for k in 0..DOF {
                let h = 1e-6;
                let (mut qp, mut qm) = (q, q);
                qp[k] += h;
                qm[k] -= h;
                let numeric = (model.jacobian(&qp) - model.jacobian(&qm)) / (2.0 * h);
                assert!(
                    (numeric - hessian[k]).norm() < 1e-6,
                    "seed {seed} dJ/dq{k}: error {}",
                    (numeric - hessian[k]).norm()
                );
            }
        }
    }

    #[test]
    fn the_ready_pose_points_the_hand_down_in_front_of_the_base() {
        let model = DarkoKinematics::default();
        let ee = model.forward(&ready_configuration());
        let z = ee.rotation * Vector3::z();
        assert!(z.z < -0.99, "tool z axis {z}");
        assert!(ee.translation.x > 0.4 && ee.translation.z > 0.8, "{}", ee.translation.vector);
    }
}

//! Safety constraints `A qdot <= b` and bounds: joint velocity limits, base velocity limits in
//! the base frame, joint-limit velocity dampers and optional collision dampers. Acceleration
//! limits (bounds around the previous command) are configured here and applied by the
//! controller, which holds the previous command (see `acceleration`).

use nalgebra::{DMatrix, DVector, SMatrix, Vector3};

use crate::acceleration::AccelerationLimits;
use crate::error::ControllerError;
use crate::kinematics::{ARM_START, DOF, JointVector};
use crate::{darko, panda};

/// A velocity damper: active within `influence` of a limit, it lets the velocity towards the
/// limit fall linearly to zero at `stop`: `qdot_towards <= gain (d - stop) / (influence - stop)`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Damper {
    /// Distance at which the damper starts to act.
    pub influence: f64,
    /// Distance at which the velocity towards the limit reaches zero.
    pub stop: f64,
    /// Velocity allowed at the influence distance.
    pub gain: f64,
}

impl Damper {
    /// The largest velocity towards a limit at distance `d`, if the damper acts there.
    pub fn limit(&self, d: f64) -> Option<f64> {
        (d < self.influence).then(|| self.gain * (d - self.stop) / (self.influence - self.stop))
    }

    fn validate(&self, name: &str) -> Result<(), ControllerError> {
        if !(self.stop >= 0.0 && self.influence > self.stop && self.gain > 0.0) {
            let value = format!("stop {}, influence {}, gain {}", self.stop, self.influence, self.gain);
            return Err(ControllerError::config(name, value, "0 <= stop < influence and gain > 0"));
        }
        Ok(())
    }
}

/// Limits and dampers of the whole-body QP.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConstraintConfig {
    /// Fraction of the Panda's velocity limits the arm may use. Default 1.0.
    pub arm_velocity_scale: f64,
    /// Base velocity limits in the base frame: vx, vy (m/s), yaw rate (rad/s). Default 0.5, 0.5, 1.0.
    pub base_velocity: [f64; 3],
    /// Joint-limit dampers of the arm (rad). Default influence 0.9, stop 0.1, gain 1.0.
    pub joint_damper: Damper,
    /// Collision dampers against nearby obstacles (m), applied to the points the caller passes.
    /// Default influence 0.3, stop 0.05, gain 1.0.
    pub collision_damper: Damper,
    /// Acceleration limits around the previous command (None: unbounded). Default the Franka
    /// datasheet's joint limits and the base limits of [`AccelerationLimits`].
    pub acceleration: Option<AccelerationLimits>,
}

impl Default for ConstraintConfig {
    fn default() -> Self {
        Self {
            arm_velocity_scale: 1.0,
            base_velocity: darko::BASE_VEL_MAX,
            joint_damper: Damper { influence: 0.9, stop: 0.1, gain: 1.0 },
            collision_damper: Damper { influence: 0.3, stop: 0.05, gain: 1.0 },
            acceleration: Some(AccelerationLimits::default()),
        }
    }
}

impl ConstraintConfig {
    /// Checks every field; the message names the first invalid one.
    pub fn validate(&self) -> Result<(), ControllerError> {
        if !(self.arm_velocity_scale > 0.0 && self.arm_velocity_scale <= 1.0) {
            return Err(ControllerError::config("arm_velocity_scale", self.arm_velocity_scale, "(0, 1]"));
        }
        if let Some(v) = self.base_velocity.iter().find(|v| !(**v > 0.0 && v.is_finite())) {
            return Err(ControllerError::config("base_velocity", v, "positive limits"));
        }
        self.joint_damper.validate("joint_damper")?;
        self.collision_damper.validate("collision_damper")?;
        self.acceleration.as_ref().map_or(Ok(()), AccelerationLimits::validate)
    }
}

/// A robot point near an obstacle, for a collision damper.
#[derive(Debug, Clone, PartialEq)]
pub struct CollisionPoint {
    /// Unit vector from the obstacle's nearest point to the robot's.
    pub normal: Vector3<f64>,
    /// Distance between the two (m).
    pub distance: f64,
    /// World-frame linear Jacobian of the robot point, 3 x DOF.
    pub jacobian: SMatrix<f64, 3, DOF>,
}

/// Constraint rows and bounds over `qdot`.
#[derive(Debug, Clone, PartialEq)]
pub struct VelocityConstraints {
    /// Rows of `A qdot <= b`.
    pub matrix: DMatrix<f64>,
    /// Right-hand side.
    pub rhs: DVector<f64>,
    /// Lower bounds of `qdot`.
    pub lower: DVector<f64>,
    /// Upper bounds of `qdot`.
    pub upper: DVector<f64>,
}

impl VelocityConstraints {
    /// Whether `qdot` satisfies every row and bound within `tolerance`.
    pub fn satisfied_by(&self, qdot: &JointVector, tolerance: f64) -> bool {
        let x = DVector::from_column_slice(qdot.as_slice());
        let rows_ok = (&self.matrix * &x - &self.rhs).iter().all(|&v| v <= tolerance);
        rows_ok && (0..DOF).all(|i| x[i] >= self.lower[i] - tolerance && x[i] <= self.upper[i] + tolerance)
    }
}

/// The constraints at configuration `q`.
pub fn build(config: &ConstraintConfig, q: &JointVector, collisions: &[CollisionPoint]) -> VelocityConstraints {
    let mut rows: Vec<([f64; DOF], f64)> = Vec::with_capacity(4 + 2 * 7 + collisions.len());
    // base velocity limits in the base frame: |R(yaw)^T [xdot, ydot]| <= [vx, vy]
    let (s, c) = q[2].sin_cos();
    let [vx, vy, wz] = config.base_velocity;
    for (row, limit) in [([c, s], vx), ([-s, c], vy)] {
        for sign in [1.0, -1.0] {
            let mut a = [0.0; DOF];
            a[0] = sign * row[0];
            a[1] = sign * row[1];
            rows.push((a, limit));
        }
    }
    // joint-limit dampers
    for i in 0..7 {
        let qi = q[ARM_START + i];
        if let Some(limit) = config.joint_damper.limit(qi - panda::Q_MIN[i]) {
            let mut a = [0.0; DOF];
            a[ARM_START + i] = -1.0;
            rows.push((a, limit));
        }
        if let Some(limit) = config.joint_damper.limit(panda::Q_MAX[i] - qi) {
            let mut a = [0.0; DOF];
            a[ARM_START + i] = 1.0;
            rows.push((a, limit));
        }
    }
    // collision dampers: the approach speed -n^T J qdot is limited
    for point in collisions {
        if let Some(limit) = config.collision_damper.limit(point.distance) {
            let projected = -(point.normal.transpose() * point.jacobian);
            let mut a = [0.0; DOF];
            a.copy_from_slice(projected.as_slice());
            rows.push((a, limit));
        }
    }
    let matrix = DMatrix::from_fn(rows.len(), DOF, |r, k| rows[r].0[k]);
    let rhs = DVector::from_iterator(rows.len(), rows.iter().map(|r| r.1));
    let planar = vx.hypot(vy);
    let mut upper = DVector::zeros(DOF);
    upper[0] = planar;
    upper[1] = planar;
    upper[2] = wz;
    for i in 0..7 {
        upper[ARM_START + i] = panda::QD_MAX[i] * config.arm_velocity_scale;
    }
    VelocityConstraints { matrix, rhs, lower: -&upper, upper }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dampers_act_only_near_limits() {
        let damper = Damper { influence: 0.9, stop: 0.1, gain: 1.0 };
        assert_eq!(damper.limit(1.0), None);
        assert!((damper.limit(0.5).unwrap() - 0.5).abs() < 1e-12);
        assert!(damper.limit(0.1).unwrap().abs() < 1e-12);
        assert!(damper.limit(0.0).unwrap() < 0.0, "inside the stop distance the joint must back off");
    }

    #[test]
    fn base_limits_hold_in_the_base_frame() {
        let mut q = crate::kinematics::ready_configuration();
        q[2] = std::f64::consts::FRAC_PI_2;
        let constraints = build(&ConstraintConfig::default(), &q, &[]);
        // facing +y, a world velocity of 0.5 m/s along +y is forward at the limit; 0.6 is not
        let mut qdot = JointVector::zeros();
        qdot[1] = 0.5;
        assert!(constraints.satisfied_by(&qdot, 1e-12));
        qdot[1] = 0.6;
        assert!(!constraints.satisfied_by(&qdot, 1e-12));
    }
}

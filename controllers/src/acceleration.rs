//! Acceleration limits: each commanded velocity may move from the previous command by at most
//! `a_max * period` per control tick, so the QP's answer to a jumping goal or twist is a ramp,
//! not a step.
//!
//! The limits enter the QP as bounds on `qdot` intersected with the velocity bounds. Near a
//! joint limit or an obstacle the dampers can demand a velocity the bounds cannot reach in one
//! tick; the bounded QP is then infeasible and is relaxed in a fixed order (see
//! [`Relaxation`]), counted in the controller's statistics.

use nalgebra::DVector;

use crate::error::ControllerError;
use crate::kinematics::{ARM_START, DOF, JointVector};

/// Acceleration limits of the base and the arm.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AccelerationLimits {
    /// Arm joint accelerations (rad/s^2). Default the Franka datasheet's 15, 7.5, 10, 12.5,
    /// 15, 20, 20.
    pub arm: [f64; 7],
    /// Base accelerations: x and y in the world frame (m/s^2) and yaw (rad/s^2). Default 1.0,
    /// 1.0, 2.0: the RB-Kairos's published figures give none, so these are chosen to reach the
    /// base's speed limits (0.5 m/s, 1 rad/s) in half a second, as a 100 kg mecanum base can.
    pub base: [f64; 3],
    /// When the bounded QP is infeasible, the bounds are first widened by this factor
    /// (default 4), and only then dropped for the tick.
    pub relax_factor: f64,
}

/// The Franka Panda's joint acceleration limits (rad/s^2), from its datasheet.
pub const PANDA_ACCELERATION: [f64; 7] = [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0];

impl Default for AccelerationLimits {
    fn default() -> Self {
        Self { arm: PANDA_ACCELERATION, base: [1.0, 1.0, 2.0], relax_factor: 4.0 }
    }
}

/// How a tick's acceleration bounds were applied.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Relaxation {
    /// The bounds held as configured (or there are none).
    #[default]
    None,
    /// The bounded QP was infeasible; it was solved with the bounds widened by `relax_factor`.
    Widened,
    /// Still infeasible; it was solved without acceleration bounds.
    Dropped,
    /// No QP solved at all: the command brakes from the previous one at the configured
    /// limits (the safe command).
    Braking,
}

impl AccelerationLimits {
    /// Checks every field; the message names the first invalid one.
    pub fn validate(&self) -> Result<(), ControllerError> {
        for (name, values) in [("acceleration.arm", &self.arm[..]), ("acceleration.base", &self.base[..])] {
            if let Some(v) = values.iter().find(|v| !(**v > 0.0 && v.is_finite())) {
                return Err(ControllerError::config(name, v, "positive, finite limits"));
            }
        }
        if !(self.relax_factor > 1.0 && self.relax_factor.is_finite()) {
            return Err(ControllerError::config("acceleration.relax_factor", self.relax_factor, "a finite factor > 1"));
        }
        Ok(())
    }

    /// The largest change of each velocity in one tick of `period` seconds, scaled by `scale`.
    pub fn step(&self, period: f64, scale: f64) -> JointVector {
        let mut step = JointVector::zeros();
        for k in 0..3 {
            step[k] = self.base[k] * period * scale;
        }
        for i in 0..7 {
            step[ARM_START + i] = self.arm[i] * period * scale;
        }
        step
    }

    /// Intersects the bounds `lower..upper` of the first `DOF` variables with the box of
    /// half-width `step` around `previous`. Where the two do not meet (a previous command
    /// outside the velocity bounds), the velocity bound nearest to the box wins.
    pub fn bound(previous: &JointVector, step: &JointVector, lower: &mut DVector<f64>, upper: &mut DVector<f64>) {
        for k in 0..DOF {
            let (lo, hi) = (previous[k] - step[k], previous[k] + step[k]);
            let (vlo, vhi) = (lower[k], upper[k]);
            lower[k] = lo.max(vlo).min(vhi);
            upper[k] = hi.min(vhi).max(vlo);
        }
    }

    /// The safe command when no QP could be solved: `previous` moved towards zero by at most
    /// `step` (a braking ramp at the acceleration limits rather than a jump to rest).
    pub fn brake(previous: &JointVector, step: &JointVector) -> JointVector {
        JointVector::from_fn(|k, _| {
            let v = previous[k];
            v.signum() * (v.abs() - step[k]).max(0.0)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_are_a_box_around_the_previous_command_within_the_velocity_limits() {
        let limits = AccelerationLimits::default();
        let step = limits.step(0.01, 1.0);
        assert!((step[ARM_START + 1] - 0.075).abs() < 1e-12 && (step[0] - 0.01).abs() < 1e-12);
        let mut previous = JointVector::zeros();
        previous[ARM_START] = 2.17;
        let mut lower = DVector::from_element(DOF, -2.175);
        let mut upper = DVector::from_element(DOF, 2.175);
        AccelerationLimits::bound(&previous, &step, &mut lower, &mut upper);
        assert!((lower[ARM_START] - (2.17 - 0.15)).abs() < 1e-12);
        assert!((upper[ARM_START] - 2.175).abs() < 1e-12, "capped by the velocity limit");
        assert!((lower[1] + 0.01).abs() < 1e-12 && (upper[1] - 0.01).abs() < 1e-12);
        // a previous command beyond the velocity limit: the nearest velocity bound
        previous[ARM_START] = 3.0;
        let mut lower = DVector::from_element(DOF, -2.175);
        let mut upper = DVector::from_element(DOF, 2.175);
        AccelerationLimits::bound(&previous, &step, &mut lower, &mut upper);
        assert_eq!((lower[ARM_START], upper[ARM_START]), (2.175, 2.175));
    }

    #[test]
    fn braking_ramps_towards_rest_without_overshooting_it() {
        let step = AccelerationLimits::default().step(0.01, 1.0);
        let mut previous = JointVector::zeros();
        previous[ARM_START] = 1.0;
        previous[ARM_START + 1] = -0.05;
        let next = AccelerationLimits::brake(&previous, &step);
        assert!((next[ARM_START] - 0.85).abs() < 1e-12);
        assert_eq!(next[ARM_START + 1], 0.0);
    }

    #[test]
    fn invalid_limits_are_named() {
        let limits = AccelerationLimits { arm: [15.0, 0.0, 10.0, 12.5, 15.0, 20.0, 20.0], ..Default::default() };
        assert!(limits.validate().unwrap_err().to_string().contains("acceleration.arm"));
        let limits = AccelerationLimits { relax_factor: 1.0, ..Default::default() };
        assert!(limits.validate().unwrap_err().to_string().contains("relax_factor"));
    }
}

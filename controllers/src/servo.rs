//! Position-based servoing: the desired TCP twist that drives the current pose to a goal pose
//! (the paper's f_servo, eq. 9).
//!
//! The error is taken in the world frame: the translation `p* - p` and the rotation vector
//! (angle-axis) of `R* R^T`. The twist is `K e`, each part saturated at its speed limit
//! (keeping its direction), so that distant goals are approached at a bounded speed.

use nalgebra::Isometry3;

use crate::kinematics::Twist;

/// Gains, speed limits and arrival thresholds of the servo.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ServoConfig {
    /// Gain on the translation error (1/s). Default 1.5.
    pub gain_linear: f64,
    /// Gain on the rotation error (1/s). Default 1.95 (1.3 times the linear gain, as in the
    /// published holistic controller).
    pub gain_angular: f64,
    /// Saturation of the linear part of the twist (m/s). Default 0.5.
    pub max_linear: f64,
    /// Saturation of the angular part of the twist (rad/s). Default 1.0.
    pub max_angular: f64,
    /// Arrival when the translation error is below this (m). Default 0.01.
    pub arrival_position: f64,
    /// ... and the rotation error below this (rad). Default 0.05.
    pub arrival_angle: f64,
}

impl Default for ServoConfig {
    fn default() -> Self {
        Self {
            gain_linear: 1.5,
            gain_angular: 1.95,
            max_linear: 0.5,
            max_angular: 1.0,
            arrival_position: 0.01,
            arrival_angle: 0.05,
        }
    }
}

/// The servo's output for one pose pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoOutput {
    /// Desired world-frame TCP twist `[v; w]`.
    pub twist: Twist,
    /// Distance to the goal position (m).
    pub position_error: f64,
    /// Angle to the goal orientation (rad).
    pub angle_error: f64,
    /// Haviland's spatial error: the sum of absolute translation errors (m).
    pub spatial_error: f64,
    /// Whether both errors are below the arrival thresholds.
    pub arrived: bool,
}

fn saturate(v: nalgebra::Vector3<f64>, limit: f64) -> nalgebra::Vector3<f64> {
    let norm = v.norm();
    if norm > limit { v * (limit / norm) } else { v }
}

impl ServoConfig {
    /// The twist from `current` towards `goal`.
    pub fn servo(&self, current: &Isometry3<f64>, goal: &Isometry3<f64>) -> ServoOutput {
        let dp = goal.translation.vector - current.translation.vector;
        let dr = (goal.rotation * current.rotation.inverse()).scaled_axis();
        let v = saturate(dp * self.gain_linear, self.max_linear);
        let w = saturate(dr * self.gain_angular, self.max_angular);
        let (position_error, angle_error) = (dp.norm(), dr.norm());
        ServoOutput {
            twist: Twist::new(v.x, v.y, v.z, w.x, w.y, w.z),
            position_error,
            angle_error,
            spatial_error: dp.abs().sum(),
            arrived: position_error < self.arrival_position && angle_error < self.arrival_angle,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{UnitQuaternion, Vector3};

    #[test]
    fn the_twist_points_at_the_goal_and_saturates() {
        let servo = ServoConfig::default();
        let current = Isometry3::identity();
        let goal =
            Isometry3::from_parts(Vector3::new(0.1, 0.0, 0.0).into(), UnitQuaternion::from_euler_angles(0.0, 0.0, 0.2));
        let out = servo.servo(&current, &goal);
        assert!((out.twist[0] - 0.15).abs() < 1e-12 && out.twist[1].abs() < 1e-12);
        assert!((out.twist[5] - 0.39).abs() < 1e-12);
        assert!(!out.arrived);
        let far = Isometry3::translation(3.0, 4.0, 0.0);
        let out = servo.servo(&current, &far);
        assert!((out.twist.fixed_rows::<3>(0).norm() - 0.5).abs() < 1e-12);
        assert!((out.twist[0] / out.twist[1] - 0.75).abs() < 1e-12, "direction kept");
        assert_eq!(out.spatial_error, 7.0);
        assert!(servo.servo(&far, &Isometry3::translation(3.005, 4.0, 0.0)).arrived);
    }
}

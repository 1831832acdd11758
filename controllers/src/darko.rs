//! DARKO platform parameters: the RB-Kairos base and where the Panda sits on it.

/// Position of the Panda's base (link 0) in the mobile base frame (m).
pub const ARM_MOUNT: [f64; 3] = [0.20, 0.0, 0.48];
/// Base velocity limits in the base frame: vx (m/s), vy (m/s), yaw rate (rad/s).
pub const BASE_VEL_MAX: [f64; 3] = [0.5, 0.5, 1.0];
/// Range of the rear camera pan joint phi_cam (rad).
pub const CAM_PAN_RANGE: [f64; 2] = [-2.0, 2.0];
/// Velocity limit of the rear camera pan joint (rad/s).
pub const CAM_PAN_VEL_MAX: f64 = 1.0;

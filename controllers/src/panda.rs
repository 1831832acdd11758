//! Franka Emika Panda parameters: modified DH table (Craig), joint and velocity limits, link
//! masses, and the hand geometry, as published by the manufacturer.

/// One row of the modified DH table: the transform from link i-1 to link i is
/// `RotX(alpha) * TransX(a) * RotZ(q_i) * TransZ(d)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DhRow {
    /// Link length a_{i-1} (m).
    pub a: f64,
    /// Link offset d_i (m).
    pub d: f64,
    /// Link twist alpha_{i-1} (rad).
    pub alpha: f64,
}

const FRAC_PI_2: f64 = std::f64::consts::FRAC_PI_2;

/// The seven joint rows of the Panda's modified DH table.
pub const DH: [DhRow; 7] = [
    DhRow { a: 0.0, d: 0.333, alpha: 0.0 },
    DhRow { a: 0.0, d: 0.0, alpha: -FRAC_PI_2 },
    DhRow { a: 0.0, d: 0.316, alpha: FRAC_PI_2 },
    DhRow { a: 0.0825, d: 0.0, alpha: FRAC_PI_2 },
    DhRow { a: -0.0825, d: 0.384, alpha: -FRAC_PI_2 },
    DhRow { a: 0.0, d: 0.0, alpha: FRAC_PI_2 },
    DhRow { a: 0.088, d: 0.0, alpha: FRAC_PI_2 },
];

/// Distance from joint 7's frame to the flange along its z axis (m).
pub const FLANGE_OFFSET: f64 = 0.107;
/// Distance from the flange to the tool centre point between the fingertips (m).
pub const TCP_OFFSET: f64 = 0.1034;
/// Rotation of the hand about the flange z axis (rad).
pub const HAND_YAW: f64 = -std::f64::consts::FRAC_PI_4;
/// Travel of each finger (m); the gripper opens to twice this.
pub const FINGER_TRAVEL: f64 = 0.04;

/// Lower joint limits (rad).
pub const Q_MIN: [f64; 7] = [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973];
/// Upper joint limits (rad).
pub const Q_MAX: [f64; 7] = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973];
/// Joint velocity limits (rad/s).
pub const QD_MAX: [f64; 7] = [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61];
/// Identified link masses of links 1 to 7 (kg).
pub const LINK_MASSES: [f64; 7] = [4.971, 0.647, 3.229, 3.588, 1.226, 1.667, 0.736];
/// Mass of the hand (kg).
pub const HAND_MASS: f64 = 0.73;
/// The "ready" configuration: elbow up, hand pointing down (rad).
pub const READY: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

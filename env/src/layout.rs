//! Where things stand in each shipped scene: the robot's nominal start and the surface the
//! object starts on. The numbers mirror the MJCF files in `mjcf/scenes/`.

use crate::assets::SceneId;

/// Nominal placements of a scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneLayout {
    /// Robot base start pose (x, y, yaw).
    pub robot_start: [f64; 3],
    /// Object start position on its support (x, y) and the support's surface height.
    pub object_start: [f64; 3],
    /// Nominal object yaw (rad).
    pub object_yaw: f64,
}

impl SceneLayout {
    /// The layout of a shipped scene.
    pub fn of(scene: SceneId) -> Self {
        match scene {
            // Robot at the origin facing Table A (x = 3 m); object near Table A's robot-side edge.
            SceneId::TwoTable => SceneLayout {
                robot_start: [0.0, 0.0, 0.0],
                object_start: [2.78, 0.0, 0.75],
                object_yaw: std::f64::consts::FRAC_PI_2,
            },
            // Robot in the middle of the room facing the counter; object on the dining table.
            SceneId::Kitchen => SceneLayout {
                robot_start: [1.5, 0.9, std::f64::consts::FRAC_PI_2],
                object_start: [2.72, 0.2, 0.75],
                object_yaw: std::f64::consts::FRAC_PI_2,
            },
        }
    }
}

//! The graspable objects: banana (training), croissant and eggplant (unseen), all in every
//! scene; the one in use is placed per episode and the others wait off stage.

use crate::error::{Result, parse_named};

/// A graspable object of the scenes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObjectKind {
    /// The training object: a curved banana, 0.19 m, 0.12 kg.
    #[default]
    Banana,
    /// Unseen object: a croissant, 0.12 m, 0.06 kg.
    Croissant,
    /// Unseen object: an eggplant, 0.20 m, 0.25 kg.
    Eggplant,
}

impl ObjectKind {
    /// Every object.
    pub const ALL: [ObjectKind; 3] = [ObjectKind::Banana, ObjectKind::Croissant, ObjectKind::Eggplant];

    /// The object's name: also its body and free joint name in the MJCF.
    pub fn name(self) -> &'static str {
        match self {
            ObjectKind::Banana => "banana",
            ObjectKind::Croissant => "croissant",
            ObjectKind::Eggplant => "eggplant",
        }
    }

    /// Height of the body frame above a support it rests on (m): its lowest point's depth.
    pub fn rest_height(self) -> f64 {
        match self {
            ObjectKind::Banana => 0.018,
            ObjectKind::Croissant => 0.028,
            ObjectKind::Eggplant => 0.032,
        }
    }

    /// Where to grasp the object, in its body frame: on the axis of its thickest part (m).
    pub fn grasp_point(self) -> [f64; 3] {
        match self {
            ObjectKind::Banana => [0.0, -0.0145, 0.0],
            ObjectKind::Croissant => [0.0, -0.029, 0.0],
            ObjectKind::Eggplant => [-0.01, 0.0, 0.0],
        }
    }

    /// Width across the grasp (m), at most the gripper's 0.08 m opening.
    pub fn grasp_width(self) -> f64 {
        match self {
            ObjectKind::Banana => 0.036,
            ObjectKind::Croissant => 0.056,
            ObjectKind::Eggplant => 0.064,
        }
    }

    /// Where the object waits while another one is in use: on the floor far from everything.
    pub fn parking_spot(self) -> [f64; 3] {
        let index = Self::ALL.iter().position(|k| *k == self).unwrap_or(0) as f64;
        [index * 0.5, -40.0, self.rest_height()]
    }

    /// Parses an object name, listing the valid ones on error.
    pub fn parse(name: &str) -> Result<Self> {
        parse_named("object", name, &Self::ALL, Self::name)
    }
}

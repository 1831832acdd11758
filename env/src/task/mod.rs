//! The paper's tasks (Sec. IV-B and IV-D): each names its scene, its seeded reset distribution
//! (robot start, object, obstacles, container or target), its time limit, its phases and its
//! success predicate.

mod predicates;
mod reset;

pub use predicates::{door_angle, object_held, object_in_region, object_released, object_speed};
pub use reset::reset;

use crate::assets::SceneId;
use crate::error::{Result, parse_named};
use crate::objects::ObjectKind;
use crate::physics::Physics;

/// Angle past which the microwave door counts as open (rad; 60 degrees).
pub const DOOR_OPEN_ANGLE: f64 = 1.05;
/// Largest object speed that counts as at rest (m/s).
const REST_SPEED: f64 = 0.05;
/// Centre of Table A in the two-table scene (m).
const TABLE_A: [f64; 3] = [3.0, 0.0, 0.75];

/// A task of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TaskId {
    /// The four-phase controller benchmark: carry the object from Table A into the container
    /// on Table B.
    WbcTwoTable,
    /// Start holding the object, navigate around obstacles, place it into the container on
    /// Table B.
    ReachEasy,
    /// Start holding the object, navigate around obstacles, place it into the pot on the stove.
    ReachKitchen,
    /// Navigate around obstacles, grasp the object from Table A, place it into the container on
    /// the same table.
    PickPlaceEasy,
    /// Navigate around obstacles, grasp the object from the dining table, deliver it to the
    /// marked place on the counter.
    PickPlaceKitchen,
    /// Navigate to the microwave and open its door past 60 degrees.
    OpenDoorKitchen,
}

/// Where the goal (container, pot or mark) stands: as in training, or shifted (Sec. IV-G).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Placement {
    /// The training placement.
    #[default]
    Nominal,
    /// Moved along its support by 0.2 to 0.3 m.
    Shifted,
}

impl Placement {
    /// Both placements.
    pub const ALL: [Placement; 2] = [Placement::Nominal, Placement::Shifted];

    /// The placement's name.
    pub fn name(self) -> &'static str {
        match self {
            Placement::Nominal => "nominal",
            Placement::Shifted => "shifted",
        }
    }

    /// Parses a placement name, listing the valid ones on error.
    pub fn parse(name: &str) -> Result<Self> {
        parse_named("placement", name, &Self::ALL, Self::name)
    }
}

/// How a task stands at one moment.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TaskStatus {
    /// The success predicate holds.
    pub success: bool,
    /// The current phase.
    pub phase: &'static str,
}

impl TaskId {
    /// Every task.
    pub const ALL: [TaskId; 6] = [
        TaskId::WbcTwoTable,
        TaskId::ReachEasy,
        TaskId::ReachKitchen,
        TaskId::PickPlaceEasy,
        TaskId::PickPlaceKitchen,
        TaskId::OpenDoorKitchen,
    ];

    /// The task's name as configs and the command line spell it.
    pub fn name(self) -> &'static str {
        match self {
            TaskId::WbcTwoTable => "wbc-two-table",
            TaskId::ReachEasy => "reach-easy",
            TaskId::ReachKitchen => "reach-kitchen",
            TaskId::PickPlaceEasy => "pick-place-easy",
            TaskId::PickPlaceKitchen => "pick-place-kitchen",
            TaskId::OpenDoorKitchen => "open-door-kitchen",
        }
    }

    /// The five tasks of the paper's Table III, in its row order.
    pub const TABLE_III: [TaskId; 5] = [
        TaskId::ReachEasy,
        TaskId::ReachKitchen,
        TaskId::PickPlaceEasy,
        TaskId::PickPlaceKitchen,
        TaskId::OpenDoorKitchen,
    ];

    /// The task's row label in Table III.
    pub fn label(self) -> &'static str {
        match self {
            TaskId::WbcTwoTable => "WBC benchmark (two tables)",
            TaskId::ReachEasy => "Reaching (easy)",
            TaskId::ReachKitchen => "Reaching (kitchen)",
            TaskId::PickPlaceEasy => "Pick-and-Place (easy)",
            TaskId::PickPlaceKitchen => "Pick-and-Place (kitchen)",
            TaskId::OpenDoorKitchen => "Open Door (kitchen)",
        }
    }

    /// Parses a task name, listing the valid ones on error.
    pub fn parse(name: &str) -> Result<Self> {
        parse_named("task", name, &Self::ALL, Self::name)
    }

    /// The scene the task is set in.
    pub fn scene(self) -> SceneId {
        match self {
            TaskId::WbcTwoTable | TaskId::ReachEasy | TaskId::PickPlaceEasy => SceneId::TwoTable,
            TaskId::ReachKitchen | TaskId::PickPlaceKitchen | TaskId::OpenDoorKitchen => SceneId::Kitchen,
        }
    }

    /// Time limit in seconds of simulated time.
    pub fn time_limit(self) -> f64 {
        match self {
            TaskId::WbcTwoTable => 180.0,
            TaskId::ReachEasy | TaskId::ReachKitchen | TaskId::OpenDoorKitchen => 60.0,
            TaskId::PickPlaceEasy | TaskId::PickPlaceKitchen => 90.0,
        }
    }

    /// Whether the robot starts with the object in its hand.
    pub fn starts_holding(self) -> bool {
        matches!(self, TaskId::ReachEasy | TaskId::ReachKitchen)
    }

    /// The site the object must end in, for the object tasks.
    pub fn goal_site(self) -> Option<&'static str> {
        match self {
            TaskId::WbcTwoTable | TaskId::ReachEasy | TaskId::PickPlaceEasy => Some("container_inside"),
            TaskId::ReachKitchen => Some("pot_inside"),
            TaskId::PickPlaceKitchen => Some("target_zone"),
            TaskId::OpenDoorKitchen => None,
        }
    }

    /// Robot geoms that may touch scene geoms beyond the object: the handle for the door task.
    pub fn allowed_targets(self, object: ObjectKind) -> Vec<String> {
        let mut targets = vec![object.name().to_owned()];
        if self == TaskId::OpenDoorKitchen {
            targets.extend(["handle".to_owned(), "door_panel".to_owned()]);
        }
        targets
    }

    /// Success and phase in the current state.
    pub fn status(self, physics: &Physics, object: ObjectKind) -> Result<TaskStatus> {
        let tcp = physics.ee_pose().pos;
        if self == TaskId::OpenDoorKitchen {
            let angle = door_angle(physics)?;
            let handle = physics.data().site_xpos()
                [physics.id_of("site", mujoco_rs::prelude::MjtObjBase::mjOBJ_SITE, "handle_grasp")?];
            let near = distance(tcp, handle) < 0.25;
            let phase = if angle >= 0.17 {
                "open"
            } else if near {
                "grasp"
            } else {
                "navigate"
            };
            return Ok(TaskStatus { success: angle >= DOOR_OPEN_ANGLE, phase });
        }
        let site = self.goal_site().expect("object tasks have a goal site");
        let inside = object_in_region(physics, object, site)?;
        let held = object_held(physics, object)?;
        let released = object_released(physics, object)?;
        let at_rest = object_speed(physics, object)? < REST_SPEED;
        let goal =
            physics.data().site_xpos()[physics.id_of("site", mujoco_rs::prelude::MjtObjBase::mjOBJ_SITE, site)?];
        let object_pos = physics
            .free_body_pose(physics.id_of("free joint", mujoco_rs::prelude::MjtObjBase::mjOBJ_JOINT, object.name())?)
            .pos;
        let near_goal = horizontal_distance(object_pos, goal) < 0.35;
        let near_object = distance(tcp, object_pos) < 0.3;
        let phase = match (self, held, near_goal) {
            (TaskId::WbcTwoTable, _, true) => "desk_b",
            (TaskId::WbcTwoTable, true, false) if horizontal_distance(object_pos, TABLE_A) < 0.7 => "desk_a",
            (TaskId::WbcTwoTable, true, false) => "nav_b",
            (TaskId::WbcTwoTable, false, false) if near_object => "desk_a",
            (TaskId::WbcTwoTable, false, false) => "nav_a",
            (_, _, true) => "place",
            (_, true, false) if self.starts_holding() => "navigate",
            (_, true, false) => "carry",
            (_, false, false) if near_object => "grasp",
            (_, false, false) => "navigate",
        };
        Ok(TaskStatus { success: inside && released && at_rest, phase })
    }
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn horizontal_distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

//! The paper's tasks (Sec. IV-B and IV-D), one file each behind the [`Task`] trait: its scene,
//! its seeded reset distribution (robot start, object, obstacles, goal placement), its time
//! limit, its phases, its success predicate and its collision rules. Adding a task is its file
//! and one line in [`TaskId::rules`].

mod object_task;
mod open_door_kitchen;
mod phase;
mod pick_place_easy;
mod pick_place_kitchen;
mod predicates;
mod reach_easy;
mod reach_kitchen;
mod reset;
mod wbc_two_table;

pub use phase::Phase;
pub use predicates::{door_angle, object_held, object_in_region, object_position, object_released, object_speed};
use reset::on;
pub use reset::{OnSupport, ResetLayout, reset};

use crate::assets::SceneId;
use crate::error::{Result, parse_named};
use crate::objects::ObjectKind;
use crate::physics::Physics;

/// Angle past which the microwave door counts as open (rad; 60 degrees).
pub const DOOR_OPEN_ANGLE: f64 = 1.05;

/// The rules of one task.
pub trait Task: Sync {
    /// The scene the task is set in.
    fn scene(&self) -> SceneId;
    /// Time limit in seconds of simulated time.
    fn time_limit(&self) -> f64;
    /// The nominal placements its reset distribution jitters.
    fn layout(&self) -> ResetLayout;
    /// Whether the robot starts with the object in its hand.
    fn starts_holding(&self) -> bool {
        false
    }
    /// The site the object must end in, for the object tasks.
    fn goal_site(&self) -> Option<&'static str>;
    /// Scene geoms (name prefixes) beyond the object that the fingers may touch.
    fn touchable(&self) -> &'static [&'static str] {
        &[]
    }
    /// Success and phase in the current state.
    fn status(&self, physics: &Physics, object: ObjectKind) -> Result<TaskStatus>;
}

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
    pub phase: Phase,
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

    /// The task's rules: the one place a task is registered.
    pub fn rules(self) -> &'static dyn Task {
        match self {
            TaskId::WbcTwoTable => &wbc_two_table::WbcTwoTable,
            TaskId::ReachEasy => &reach_easy::ReachEasy,
            TaskId::ReachKitchen => &reach_kitchen::ReachKitchen,
            TaskId::PickPlaceEasy => &pick_place_easy::PickPlaceEasy,
            TaskId::PickPlaceKitchen => &pick_place_kitchen::PickPlaceKitchen,
            TaskId::OpenDoorKitchen => &open_door_kitchen::OpenDoorKitchen,
        }
    }

    /// The scene the task is set in.
    pub fn scene(self) -> SceneId {
        self.rules().scene()
    }

    /// Time limit in seconds of simulated time.
    pub fn time_limit(self) -> f64 {
        self.rules().time_limit()
    }

    /// Whether the robot starts with the object in its hand.
    pub fn starts_holding(self) -> bool {
        self.rules().starts_holding()
    }

    /// The site the object must end in, for the object tasks.
    pub fn goal_site(self) -> Option<&'static str> {
        self.rules().goal_site()
    }

    /// Scene geoms (name prefixes) the fingers may touch without a collision: the object in
    /// use, and the task's own (the handle and the door for the door task).
    pub fn allowed_targets(self, object: ObjectKind) -> Vec<String> {
        std::iter::once(object.name()).chain(self.rules().touchable().iter().copied()).map(str::to_owned).collect()
    }

    /// Success and phase in the current state.
    pub fn status(self, physics: &Physics, object: ObjectKind) -> Result<TaskStatus> {
        self.rules().status(physics, object)
    }
}

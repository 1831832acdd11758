//! The paper's tasks (Sec. IV-B and IV-D), one file each behind the [`Task`] trait: its name,
//! its scene, its seeded reset distribution (robot start, object, obstacles, goal placement),
//! its time limit, its [`Mission`] (what the expert and the planner read), its phases, its
//! success predicate and its collision rules. The object tasks are one type with data
//! (`delivery.rs`). Adding a task is its file and one line in the `register_tasks!` list at
//! the end of this file (`docs/adding-a-task.md`).

mod delivery;
mod mission;
mod object_task;
mod phase;
mod predicates;
mod reset;

pub use crate::placing::OnSupport;
pub use mission::{Approach, Delivery, DeliveryGoal, DoorOpening, GoalShape, Mission, PLUS_X, PLUS_Y, Pickup};
pub use phase::Phase;
pub use predicates::{door_angle, object_held, object_in_region, object_position, object_released, object_speed};
use reset::on;
pub use reset::{TaskStart, reset};

use crate::assets::SceneId;
use crate::error::{Result, parse_named};
use crate::objects::ObjectKind;
use crate::physics::Physics;

/// Angle past which the microwave door counts as open (rad; 60 degrees).
pub const DOOR_OPEN_ANGLE: f64 = 1.05;

/// The rules of one task.
pub trait Task: Sync {
    /// The task's name as configs and the command line spell it (kebab-case, unique).
    fn name(&self) -> &'static str;
    /// The task's row label in Table III.
    fn label(&self) -> &'static str;
    /// Whether the task is a row of the paper's Table III.
    fn in_table_iii(&self) -> bool {
        false
    }
    /// What the robot has to do, as the expert and the planner read it.
    fn mission(&self) -> Mission<'_>;
    /// The scene the task is set in.
    fn scene(&self) -> SceneId;
    /// Time limit in seconds of simulated time.
    fn time_limit(&self) -> f64;
    /// The nominal placements its reset distribution jitters.
    fn start(&self) -> TaskStart;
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
    /// The task's name as configs and the command line spell it.
    pub fn name(self) -> &'static str {
        self.rules().name()
    }

    /// The tasks of the paper's Table III, in its row order (the order of registration).
    pub fn table_iii() -> impl Iterator<Item = TaskId> {
        Self::ALL.iter().copied().filter(|task| task.rules().in_table_iii())
    }

    /// The task's row label in Table III.
    pub fn label(self) -> &'static str {
        self.rules().label()
    }

    /// What the robot has to do, as the expert and the planner read it.
    pub fn mission(self) -> Mission<'static> {
        self.rules().mission()
    }

    /// Parses a task name, listing the valid ones on error.
    pub fn parse(name: &str) -> Result<Self> {
        parse_named("task", name, Self::ALL, Self::name)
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

/// The task's name, as the command line spells it.
impl std::fmt::Display for TaskId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl serde::Serialize for TaskId {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

impl<'de> serde::Deserialize<'de> for TaskId {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        let name = String::deserialize(deserializer)?;
        TaskId::parse(&name).map_err(serde::de::Error::custom)
    }
}

/// Declares the tasks, one line each: `Id => module::RULES`, where `module` is the task's file
/// and `RULES` the value implementing [`Task`] in it; the line's doc comment documents the id.
/// It makes the modules, the [`TaskId`] enum, [`TaskId::ALL`] in this order, and
/// [`TaskId::rules`].
macro_rules! register_tasks {
    ($($(#[$doc:meta])* $id:ident => $module:ident::$rules:ident,)+) => {
        $(mod $module;)+

        /// A task: one of those registered at the end of `env/src/task/mod.rs`.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum TaskId {
            $($(#[$doc])* $id,)+
        }

        impl TaskId {
            /// Every task, in the order of registration.
            pub const ALL: &'static [TaskId] = &[$(TaskId::$id,)+];

            /// The task's rules.
            pub fn rules(self) -> &'static dyn Task {
                match self {
                    $(TaskId::$id => &$module::$rules,)+
                }
            }
        }
    };
}

register_tasks! {
    /// The four-phase controller benchmark: carry the object from Table A into the container
    /// on Table B.
    WbcTwoTable => wbc_two_table::WBC_TWO_TABLE,
    /// Start holding the object, navigate around obstacles, place it into the container on
    /// Table B.
    ReachEasy => reach_easy::REACH_EASY,
    /// Start holding the object, navigate around obstacles, place it into the pot on the stove.
    ReachKitchen => reach_kitchen::REACH_KITCHEN,
    /// Navigate around obstacles, grasp the object from Table A, place it into the container on
    /// the same table.
    PickPlaceEasy => pick_place_easy::PICK_PLACE_EASY,
    /// Navigate around obstacles, grasp the object from the dining table, deliver it to the
    /// marked place on the counter.
    PickPlaceKitchen => pick_place_kitchen::PICK_PLACE_KITCHEN,
    /// Navigate to the microwave and open its door past 60 degrees.
    OpenDoorKitchen => open_door_kitchen::OpenDoorKitchen,
}

//! What a task asks of the robot, as data that the expert and the planner read: where the
//! object is picked up, where it goes and how the base gets there, or which door to open.
//! A task states its mission once, and no agent matches on the task's id.

use crate::placing::OnSupport;

/// What the robot has to do in a task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mission<'a> {
    /// Bring the object to a goal: pick it up first, or carry it from the start.
    Deliver(&'a Delivery),
    /// Open the door of an appliance.
    OpenDoor(DoorOpening),
}

impl Mission<'_> {
    /// The delivery, for the object tasks.
    pub fn delivery(&self) -> Option<&Delivery> {
        match self {
            Mission::Deliver(delivery) => Some(delivery),
            Mission::OpenDoor(_) => None,
        }
    }

    /// The door, for the door tasks.
    pub fn door(&self) -> Option<&DoorOpening> {
        match self {
            Mission::OpenDoor(door) => Some(door),
            Mission::Deliver(_) => None,
        }
    }
}

/// An object brought to a goal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Delivery {
    /// Where the object is picked up; None when the robot starts holding it.
    pub pickup: Option<Pickup>,
    /// Where the object goes.
    pub goal: DeliveryGoal,
    /// How the base gets to the goal; None when the goal is within reach of where the object
    /// was picked up.
    pub approach: Option<Approach>,
}

/// Where the object waits to be picked up, and where the base stands for it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pickup {
    /// The object's nominal placement, which the reset jitters.
    pub object: OnSupport,
    /// The body (a table) the base drives up to.
    pub table: &'static str,
    /// The direction (x, y) the base faces at the table.
    pub facing: [f64; 2],
    /// How far the table's edge lies in front of its centre along `facing` (m).
    pub depth: f64,
}

/// The goal the object ends in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeliveryGoal {
    /// The goal's mocap body (container, pot or mark).
    pub body: &'static str,
    /// Where the goal stands in the training placement.
    pub stand: OnSupport,
    /// How far the shifted placement (Sec. IV-G) moves it along its support (x, y in m).
    pub shift: [f64; 2],
    /// The site the object must end in.
    pub site: &'static str,
    /// A vessel with walls and a floor, or a mark on a surface.
    pub shape: GoalShape,
    /// The surface site the goal is surveyed from (the one under it, or the counter under its
    /// stove).
    pub survey: &'static str,
}

/// The shape of a goal, which decides where the object is released and where the goal's
/// marker sits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GoalShape {
    /// A container or a pot: the object goes onto its floor, its marker sits on its wall.
    Vessel,
    /// A mark flat on a surface.
    Mark,
}

/// How the base drives to a goal that is not within reach of where the object was picked up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Approach {
    /// The body (a table, a stove, a counter) the base drives up to.
    pub landmark: &'static str,
    /// The direction (x, y) the base faces there.
    pub facing: [f64; 2],
    /// How far the landmark's edge lies in front of its centre along `facing` (m).
    pub depth: f64,
    /// Whether the base aims at the goal itself once its marker has been seen, rather than at
    /// the landmark (for a goal placed anywhere along a long landmark).
    pub aim_at_goal: bool,
}

/// A door to pull open.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DoorOpening {
    /// The appliance whose door it is.
    pub appliance: &'static str,
}

/// The direction +x.
pub const PLUS_X: [f64; 2] = [1.0, 0.0];
/// The direction +y.
pub const PLUS_Y: [f64; 2] = [0.0, 1.0];

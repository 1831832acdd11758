//! The phases a task moves through, as `Info::phase` names them.

/// A phase of a task.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Phase {
    /// Driving towards the object, the goal or the door.
    Navigate,
    /// Near the object or the handle, before holding it.
    Grasp,
    /// Holding the object on the way to the goal.
    Carry,
    /// The object near the goal.
    Place,
    /// The door opening.
    Open,
    /// The benchmark's navigation to Table A.
    NavA,
    /// The benchmark's grasp and lift at Table A.
    DeskA,
    /// The benchmark's navigation to Table B.
    NavB,
    /// The benchmark's placing at Table B.
    DeskB,
}

impl Phase {
    /// The phase's name, as episodes and datasets record it.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Navigate => "navigate",
            Phase::Grasp => "grasp",
            Phase::Carry => "carry",
            Phase::Place => "place",
            Phase::Open => "open",
            Phase::NavA => "nav_a",
            Phase::DeskA => "desk_a",
            Phase::NavB => "nav_b",
            Phase::DeskB => "desk_b",
        }
    }
}

//! Why the decoupled planner gives up on an episode (the failure modes of the paper's Fig. 5).

/// A goal the planner could not start, or a target it could not find.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanFailure {
    /// No collision-free path for the base's footprint to its stand-off point (x, y in m).
    #[error("no base path to {0:.2?}")]
    NoBasePath([f64; 2]),
    /// A pose was asked relative to a target that has not been localised yet.
    #[error("a target was not localised")]
    NotLocalised,
    /// Inverse kinematics found no arm configuration for the TCP position (m, world frame).
    #[error("the TCP pose {0:.2?} is out of the arm's reach")]
    OutOfReach([f64; 3]),
    /// The handle of the door task was not localised.
    #[error("the handle was not localised")]
    HandleNotLocalised,
    /// The door's opening arc leaves the arm's reach at this door angle (rad).
    #[error("the door arc leaves the arm's reach at {0:.2} rad")]
    DoorArcOutOfReach(f64),
    /// The arm's sampling planner found no collision-free path.
    #[error("no collision-free arm path to the goal")]
    NoArmPath,
    /// A target's marker stayed out of the cameras' view through the whole scan.
    #[error("the {0} marker was not seen by the wrist or front camera")]
    MarkerNotSeen(String),
}

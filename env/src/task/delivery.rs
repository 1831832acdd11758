//! The object tasks as one type with data: a task that brings the object to a goal is its
//! name, scene, time limit, start, obstacles and [`Delivery`], and the rule that names its
//! phases.

use crate::assets::SceneId;
use crate::error::Result;
use crate::objects::ObjectKind;
use crate::physics::Physics;

use super::mission::{Approach, Delivery, DeliveryGoal, GoalShape, Mission, PLUS_Y};
use super::object_task::ObjectState;
use super::{Phase, Task, TaskStart, TaskStatus, on};

/// The container on Table B of the two-table scene, the goal of `reach-easy` and of the
/// controller benchmark.
pub(super) const TABLE_B_CONTAINER: DeliveryGoal = DeliveryGoal {
    body: "container",
    stand: on("table_b_surface", [0.5, 2.85]),
    shift: [0.3, 0.0],
    site: "container_inside",
    shape: GoalShape::Vessel,
    survey: "table_b_surface",
};

/// How the base drives up to Table B: facing +y, the table 0.4 m deep in front of its centre.
pub(super) const TABLE_B_APPROACH: Approach =
    Approach { landmark: "table_b", facing: PLUS_Y, depth: 0.4, aim_at_goal: false };

/// How an object task names its phase from the object's state.
pub(super) type PhaseRule = fn(&ObjectState, &Physics, &Delivery) -> Result<Phase>;

/// A task that brings the object to a goal.
pub(super) struct DeliveryTask {
    /// The name configs and the command line spell.
    pub name: &'static str,
    /// The row label in Table III.
    pub label: &'static str,
    /// Whether the task is a row of the paper's Table III.
    pub in_table_iii: bool,
    /// The scene it is set in.
    pub scene: SceneId,
    /// Time limit in seconds of simulated time.
    pub time_limit: f64,
    /// Robot start (x, y, yaw), which the reset jitters.
    pub robot: [f64; 3],
    /// Centres of the obstacle slots (x, y).
    pub obstacles: &'static [[f64; 2]],
    /// The jitter of each obstacle's position (m).
    pub obstacle_jitter: f64,
    /// Where the object comes from and goes.
    pub delivery: Delivery,
    /// How the phase is named.
    pub phases: PhaseRule,
}

/// The phases of a delivery: placing near the goal, carrying the object once held
/// (navigating, for a task that starts holding it), grasping near it, navigating otherwise.
pub(super) fn delivery_phases(state: &ObjectState, _physics: &Physics, delivery: &Delivery) -> Result<Phase> {
    Ok(match (state.held, state.near_goal) {
        (_, true) => Phase::Place,
        (true, false) if delivery.pickup.is_none() => Phase::Navigate,
        (true, false) => Phase::Carry,
        (false, false) if state.near_object => Phase::Grasp,
        (false, false) => Phase::Navigate,
    })
}

impl Task for DeliveryTask {
    fn name(&self) -> &'static str {
        self.name
    }

    fn label(&self) -> &'static str {
        self.label
    }

    fn in_table_iii(&self) -> bool {
        self.in_table_iii
    }

    fn scene(&self) -> SceneId {
        self.scene
    }

    fn time_limit(&self) -> f64 {
        self.time_limit
    }

    fn start(&self) -> TaskStart {
        let goal = &self.delivery.goal;
        TaskStart {
            robot: self.robot,
            object: self.delivery.pickup.map(|pickup| pickup.object),
            goal: Some((goal.body, goal.stand, goal.shift)),
            obstacles: self.obstacles,
            obstacle_jitter: self.obstacle_jitter,
        }
    }

    fn mission(&self) -> Mission<'_> {
        Mission::Deliver(&self.delivery)
    }

    fn starts_holding(&self) -> bool {
        self.delivery.pickup.is_none()
    }

    fn goal_site(&self) -> Option<&'static str> {
        Some(self.delivery.goal.site)
    }

    fn status(&self, physics: &Physics, object: ObjectKind) -> Result<TaskStatus> {
        let state = ObjectState::measure(physics, object, self.delivery.goal.site)?;
        Ok(TaskStatus { success: state.success, phase: (self.phases)(&state, physics, &self.delivery)? })
    }
}

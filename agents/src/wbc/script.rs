//! The scripted TCP goal sequence of the benchmark, from privileged state: pre-grasp above the
//! object, descend, close, lift, carry above the container, lower, open, retreat.

use nalgebra::{Isometry3, Translation3, Vector3};

use crate::error::Result;
use crate::manip::{APPROACH_HEIGHT, CARRY_HEIGHT, GOAL_FLOOR, RELEASE_CLEARANCE, top_down_across};
use m4d_env::action::EeGoalAction;
use m4d_env::objects::ObjectKind;
use m4d_env::physics::{Physics, Pose};

use super::Phase;

/// Clearance of the fingertips above the table when grasping (m): lower than the expert's
/// [`crate::manip::FINGERTIP_CLEARANCE`], so that the object's axis sits well up the finger
/// pads. The benchmark's slower controllers need that grip: at 0.01 m the baseline moved the
/// banana into the container in 9 and Baseline+ICN in 7 of 10 episodes (10 of 10 at 0.005 m).
const BENCHMARK_FINGERTIP_CLEARANCE: f64 = 0.005;
/// Seconds to hold still while the gripper closes or opens.
const GRIPPER_WAIT: [f64; 2] = [1.0, 0.8];

/// The steps of the script.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// Above the object (Nav A).
    PreGrasp,
    /// Down to the grasp pose (Desk A).
    Descend,
    /// Close the gripper (Desk A).
    Close,
    /// Lift the object (Desk A).
    Lift,
    /// Above the container at carry height (Nav B).
    PrePlace,
    /// Down into the container (Desk B).
    Lower,
    /// Open the gripper (Desk B).
    Open,
    /// Lift the empty hand (Desk B).
    Retreat,
    /// The sequence is complete.
    Done,
}

impl Stage {
    /// The benchmark phase this stage belongs to.
    pub fn phase(self) -> Phase {
        match self {
            Stage::PreGrasp => Phase::NavA,
            Stage::Descend | Stage::Close | Stage::Lift => Phase::DeskA,
            Stage::PrePlace => Phase::NavB,
            Stage::Lower | Stage::Open | Stage::Retreat | Stage::Done => Phase::DeskB,
        }
    }

    fn next(self) -> Stage {
        match self {
            Stage::PreGrasp => Stage::Descend,
            Stage::Descend => Stage::Close,
            Stage::Close => Stage::Lift,
            Stage::Lift => Stage::PrePlace,
            Stage::PrePlace => Stage::Lower,
            Stage::Lower => Stage::Open,
            Stage::Open => Stage::Retreat,
            Stage::Retreat | Stage::Done => Stage::Done,
        }
    }
}

/// The goal sequence of one episode.
#[derive(Debug, Clone)]
pub struct WbcScript {
    stage: Stage,
    stage_started: f64,
    grasp: Isometry3<f64>,
    place: Isometry3<f64>,
    /// Heights to carry at over Table A and over Table B (m).
    carry_over_a: f64,
    carry_over_b: f64,
    arrival_position: f64,
    arrival_angle: f64,
}

impl WbcScript {
    /// Plans the episode from the state after reset: the object's grasp point and the
    /// container's centre. `arrival` is the position and angle tolerance of each goal.
    pub fn new(physics: &Physics, object: ObjectKind, arrival: (f64, f64)) -> Result<Self> {
        let object_pose = physics.free_body_pose(physics.scene().object(object).joint).to_isometry();
        let grasp_point = object_pose * nalgebra::Point3::from(Vector3::from(object.grasp_point()));
        let orientation =
            top_down_across(object_pose.rotation * Vector3::x(), &physics.ee_pose().to_isometry().rotation);
        let grasp_height = grasp_point.z - object.rest_height() + BENCHMARK_FINGERTIP_CLEARANCE;
        let grasp = Isometry3::from_parts(Translation3::new(grasp_point.x, grasp_point.y, grasp_height), orientation);
        let container = physics.scene().body("container")?;
        let centre = physics.data().xpos()[container];
        // release just above the floor, with the hand clear of the walls
        let place_height = centre[2] + GOAL_FLOOR + object.rest_height() + RELEASE_CLEARANCE;
        let place = Isometry3::from_parts(Translation3::new(centre[0], centre[1], place_height), orientation);
        Ok(Self {
            stage: Stage::PreGrasp,
            stage_started: 0.0,
            grasp,
            place,
            carry_over_a: physics.scene().surface("table_a_surface")?.height + CARRY_HEIGHT,
            carry_over_b: physics.scene().surface("table_b_surface")?.height + CARRY_HEIGHT,
            arrival_position: arrival.0,
            arrival_angle: arrival.1,
        })
    }

    /// The current stage.
    pub fn stage(&self) -> Stage {
        self.stage
    }

    /// Seconds since the current stage began.
    pub fn stage_elapsed(&self, time: f64) -> f64 {
        time - self.stage_started
    }

    fn goal(&self) -> (Isometry3<f64>, f64) {
        let above = |pose: &Isometry3<f64>, z: f64| {
            Isometry3::from_parts(Translation3::new(pose.translation.x, pose.translation.y, z), pose.rotation)
        };
        match self.stage {
            Stage::PreGrasp => (above(&self.grasp, self.grasp.translation.z + APPROACH_HEIGHT), 1.0),
            Stage::Descend => (self.grasp, 1.0),
            Stage::Close => (self.grasp, 0.0),
            Stage::Lift => (above(&self.grasp, self.carry_over_a), 0.0),
            Stage::PrePlace => (above(&self.place, self.carry_over_b), 0.0),
            Stage::Lower => (self.place, 0.0),
            Stage::Open => (self.place, 1.0),
            Stage::Retreat | Stage::Done => (above(&self.place, self.carry_over_b), 1.0),
        }
    }

    /// Advances the stage if its goal is reached (or its wait is over) and returns the goal.
    pub fn act(&mut self, physics: &Physics) -> EeGoalAction {
        let time = physics.time();
        let (goal, _) = self.goal();
        let ee = physics.ee_pose().to_isometry();
        let reached = (goal.translation.vector - ee.translation.vector).norm() < self.arrival_position
            && goal.rotation.angle_to(&ee.rotation) < self.arrival_angle;
        let done = match self.stage {
            Stage::Close => self.stage_elapsed(time) >= GRIPPER_WAIT[0],
            Stage::Open => self.stage_elapsed(time) >= GRIPPER_WAIT[1],
            Stage::Done => false,
            _ => reached,
        };
        if done {
            self.stage = self.stage.next();
            self.stage_started = time;
        }
        let (goal, gripper) = self.goal();
        EeGoalAction { pose: Pose::from_isometry(&goal), gripper, cam_pan: 0.0 }
    }
}

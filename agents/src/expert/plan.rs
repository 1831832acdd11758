//! The expert's plan of one episode, from privileged state after reset: base paths on the
//! known map and the TCP goals of grasping, carrying, placing and door opening.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::error::Result;
use m4d_env::objects::ObjectKind;
use m4d_env::physics::Physics;
use m4d_env::task::{Delivery, GoalShape, Mission, Phase, TaskId};

use crate::manip::{
    APPROACH_HEIGHT, CARRY_HEIGHT, DOOR_TARGET, FINGERTIP_CLEARANCE, GOAL_FLOOR, HANDLE_DEPTH, RELEASE_CLEARANCE,
    handle_grasp_rotation, top_down_across,
};

use super::map::ClearanceMap;
use super::navigation::{BaseFootprint, plan_path};

/// Speed of the goal on the way down to a grasp or release pose and onto the handle (m/s):
/// slow enough that the arm does not overshoot into the support.
const CLOSING_SPEED: f64 = 0.12;
/// Horizontal distance from the base's stand point to the manipulation target (m).
const STAND_OFF: f64 = 0.8;
/// Distance from the target at which the base path turns onto the straight final approach
/// (m): the base then arrives square to the target, not across a corner.
const FINAL_LEG: f64 = 1.2;
/// How far in front of the handle the hand lines up before closing in on it (m).
const HANDLE_APPROACH: f64 = 0.12;

/// What one step of the plan does.
#[derive(Debug, Clone)]
pub enum StepKind {
    /// Drive the base along `path` with the TCP ahead of it at `height`; done when the base
    /// is near the path's end. The tool turns with the base: `orientation` is its orientation
    /// on arrival, when the base faces `facing_yaw`, and on the way it is that turned about the
    /// vertical by the base's remaining turn, so the arm does not wind itself up holding a
    /// world-fixed orientation while the base turns under it.
    Navigate {
        /// The base's path (x, y in m).
        path: Vec<[f64; 2]>,
        /// The TCP's height on the way (m).
        height: f64,
        /// The tool's orientation on arrival.
        orientation: UnitQuaternion<f64>,
        /// The base's heading on arrival (rad).
        facing_yaw: f64,
        /// The gripper command (0 closed, 1 open).
        gripper: f64,
    },
    /// Move the TCP to `goal`; done when within `tolerance` (m, rad). With a `speed`, the
    /// goal slides there from the pose the step started at, at that speed (m/s).
    Reach {
        /// The TCP goal.
        goal: Isometry3<f64>,
        /// The gripper command (0 closed, 1 open).
        gripper: f64,
        /// Position (m) and orientation (rad) tolerance.
        tolerance: (f64, f64),
        /// The goal's speed from the step's start pose (m/s), if it slides.
        speed: Option<f64>,
    },
    /// Hold the TCP at `goal` for `seconds` (while the gripper moves).
    Hold {
        /// The TCP goal.
        goal: Isometry3<f64>,
        /// The gripper command (0 closed, 1 open).
        gripper: f64,
        /// How long (s).
        seconds: f64,
    },
    /// Pull the grasped handle along the door's arc: `door` is the door frame at angle 0,
    /// `grasp` the TCP pose in that frame.
    PullDoor {
        /// The door frame at angle 0.
        door: Isometry3<f64>,
        /// The TCP pose in the door frame.
        grasp: Isometry3<f64>,
    },
}

/// One step of the plan, with the phase it belongs to.
#[derive(Debug, Clone)]
pub struct PlanStep {
    /// What the step does.
    pub kind: StepKind,
    /// The step's name (recorded as the expert's stage).
    pub name: &'static str,
    /// The task phase the step works in (as the task's rules name the state it leads through).
    pub phase: Phase,
    /// The most simulated time the step may take before the plan moves on (s).
    pub timeout: f64,
}

/// Where the base works on a target: the target and the direction the base faces it from.
#[derive(Debug, Clone, Copy)]
struct Approach {
    target: [f64; 2],
    facing: [f64; 2],
}

impl Approach {
    /// `distance` back from the target along the facing direction.
    fn behind(&self, distance: f64) -> [f64; 2] {
        [self.target[0] - distance * self.facing[0], self.target[1] - distance * self.facing[1]]
    }
}

fn at(x: f64, y: f64, z: f64, rotation: UnitQuaternion<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(x, y, z), rotation)
}

/// Builds plans on one map.
struct PlanBuilder<'a> {
    physics: &'a Physics,
    map: ClearanceMap,
    footprint: BaseFootprint,
    /// Where the base will be when the next navigation starts.
    base: [f64; 2],
    /// The base's heading then (rad).
    heading: f64,
    steps: Vec<PlanStep>,
    /// The phase of the steps pushed next.
    phase: Phase,
    /// Why the plan cannot be carried out, if it cannot.
    failure: Option<NoBasePath>,
}

impl<'a> PlanBuilder<'a> {
    fn new(physics: &'a Physics) -> Self {
        let [x, y, yaw] = physics.base_pose();
        Self {
            physics,
            map: ClearanceMap::new(physics, &[[x, y]]),
            footprint: BaseFootprint::default(),
            base: [x, y],
            heading: yaw,
            steps: Vec::new(),
            phase: Phase::Navigate,
            failure: None,
        }
    }

    fn push(&mut self, name: &'static str, timeout: f64, kind: StepKind) {
        self.steps.push(PlanStep { kind, name, timeout, phase: self.phase });
    }

    /// `orientation`, held relative to the base, once the base has turned from its heading at
    /// the next navigation's start to `facing`.
    fn turned(&self, orientation: UnitQuaternion<f64>, facing: [f64; 2]) -> UnitQuaternion<f64> {
        let turn = wrap_angle(facing[1].atan2(facing[0]) - self.heading);
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), turn) * orientation
    }

    /// A base path to the stand point of `approach`, then on to the target, arriving with the
    /// tool at `orientation` (see [`StepKind::Navigate`]).
    fn navigate(
        &mut self,
        approach: Approach,
        height: f64,
        orientation: UnitQuaternion<f64>,
        gripper: f64,
    ) -> Result<()> {
        let turn = approach.behind(FINAL_LEG);
        let Some(mut path) = plan_path(&self.map, self.base, turn, &self.footprint) else {
            self.failure.get_or_insert(NoBasePath { from: self.base, to: turn });
            return Ok(());
        };
        let stand = approach.behind(STAND_OFF);
        path.extend([stand, approach.target]);
        let length = super::navigation::path_length(&path);
        let facing_yaw = approach.facing[1].atan2(approach.facing[0]);
        self.push(
            "navigate",
            20.0 + 4.0 * length,
            StepKind::Navigate { path, height, orientation, facing_yaw, gripper },
        );
        self.base = stand;
        self.heading = facing_yaw;
        Ok(())
    }

    /// A fast move to `goal`, done within 3 cm and 0.1 rad.
    fn reach(&mut self, name: &'static str, goal: Isometry3<f64>, gripper: f64) {
        self.push(name, 20.0, StepKind::Reach { goal, gripper, tolerance: (0.03, 0.1), speed: None });
    }

    /// A slow straight move to `goal`, done within 1 cm and 0.05 rad.
    fn close_in(&mut self, name: &'static str, goal: Isometry3<f64>, gripper: f64) {
        let speed = Some(CLOSING_SPEED);
        self.push(name, 20.0, StepKind::Reach { goal, gripper, tolerance: (0.01, 0.05), speed });
    }

    fn hold(&mut self, name: &'static str, goal: Isometry3<f64>, gripper: f64, seconds: f64) {
        self.push(name, seconds + 1.0, StepKind::Hold { goal, gripper, seconds });
    }

    fn surface_height(&self, name: &str) -> Result<f64> {
        Ok(self.physics.scene().surface(name)?.height)
    }

    fn body(&self, name: &str) -> Result<[f64; 3]> {
        Ok(self.physics.data().xpos()[self.physics.scene().body(name)?])
    }

    /// Grasp the object from its support: navigate, pre-grasp, descend, close, lift.
    /// Returns the grasp orientation.
    fn pick(&mut self, object: ObjectKind, facing: [f64; 2], carry_height: f64) -> Result<UnitQuaternion<f64>> {
        let pose = self.physics.free_body_pose(self.physics.scene().object(object).joint).to_isometry();
        let point = pose * Point3::from(Vector3::from(object.grasp_point()));
        let orientation = top_down_across(pose.rotation * Vector3::x(), &self.physics.ee_pose().to_isometry().rotation);
        let grasp_z = point.z - object.rest_height() + FINGERTIP_CLEARANCE;
        self.phase = Phase::Navigate;
        self.navigate(Approach { target: [point.x, point.y], facing }, carry_height, orientation, 1.0)?;
        self.phase = Phase::Grasp;
        self.reach("pre_grasp", at(point.x, point.y, grasp_z + APPROACH_HEIGHT, orientation), 1.0);
        let grasp = at(point.x, point.y, grasp_z, orientation);
        self.close_in("descend", grasp, 1.0);
        self.hold("close", grasp, 0.0, 1.0);
        self.phase = Phase::Carry;
        self.reach("lift", at(point.x, point.y, carry_height, orientation), 0.0);
        Ok(orientation)
    }

    /// Put the held object down at `spot` (its support's surface height in z): pre-place,
    /// lower, open.
    fn place(&mut self, object: ObjectKind, spot: [f64; 3], carry_height: f64, orientation: UnitQuaternion<f64>) {
        // the TCP sits at the grasp height above the object's lowest point, released just above
        // the support
        let release = spot[2] + object.rest_height() + RELEASE_CLEARANCE;
        self.phase = Phase::Place;
        self.reach("pre_place", at(spot[0], spot[1], carry_height, orientation), 0.0);
        let goal = at(spot[0], spot[1], release, orientation);
        self.close_in("lower", goal, 0.0);
        self.hold("open", goal, 1.0, 0.8);
        self.reach("retreat", at(spot[0], spot[1], carry_height, orientation), 1.0);
    }

    /// Bring the object to the goal of `delivery`: pick it up (unless it is in the hand),
    /// drive to the goal when it is not within reach, and put it down there.
    fn deliver(&mut self, delivery: &Delivery, object: ObjectKind) -> Result<()> {
        let current = self.physics.ee_pose().to_isometry().rotation;
        let goal = self.body(delivery.goal.body)?;
        // carried clear of the goal and of the surface the object was picked from
        let mut floor = goal[2];
        if let Some(pickup) = &delivery.pickup {
            floor = floor.max(self.surface_height(pickup.object.support)?);
        }
        let carry = floor + CARRY_HEIGHT;
        let mut orientation = match &delivery.pickup {
            Some(pickup) => self.pick(object, pickup.facing, carry)?,
            None => top_down_across(current * Vector3::x(), &current),
        };
        if let Some(approach) = &delivery.approach {
            orientation = self.turned(orientation, approach.facing);
            let target = Approach { target: [goal[0], goal[1]], facing: approach.facing };
            // held from the start, the object is on its way in the task's navigation phase
            self.phase = if delivery.pickup.is_some() { Phase::Carry } else { Phase::Navigate };
            self.navigate(target, carry, orientation, 0.0)?;
        }
        let spot = match delivery.goal.shape {
            GoalShape::Vessel => [goal[0], goal[1], goal[2] + GOAL_FLOOR],
            GoalShape::Mark => goal,
        };
        self.place(object, spot, carry, orientation);
        Ok(())
    }

    /// Open the door: drive to the handle, grasp it, pull the door open about its hinge.
    fn open_door(&mut self) -> Result<()> {
        let current = self.physics.ee_pose().to_isometry().rotation;
        let door_ids = self.physics.scene().door()?;
        let door_body = door_ids.body;
        let [w, i, j, k] = self.physics.data().xquat()[door_body];
        let door = Isometry3::from_parts(
            Translation3::from(Vector3::from(self.physics.data().xpos()[door_body])),
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, i, j, k)),
        );
        let handle_site = door_ids.handle_site;
        let handle_local = door.inverse() * Point3::from(Vector3::from(self.physics.data().site_xpos()[handle_site]));
        let rotation = handle_grasp_rotation(&door.rotation, &current);
        let grasp =
            Isometry3::from_parts(Translation3::from(handle_local.coords + Vector3::y() * HANDLE_DEPTH), rotation);
        let world_grasp = door * grasp;
        let approach_dir = world_grasp.rotation * Vector3::z();
        let facing = [approach_dir.x, approach_dir.y];
        let norm = facing[0].hypot(facing[1]);
        let facing = [facing[0] / norm, facing[1] / norm];
        let target = world_grasp.translation.vector;
        let height = target.z;
        self.phase = Phase::Navigate;
        self.navigate(Approach { target: [target.x, target.y], facing }, height, world_grasp.rotation, 1.0)?;
        self.phase = Phase::Grasp;
        let pre =
            Isometry3::from_parts(Translation3::from(target - approach_dir * HANDLE_APPROACH), world_grasp.rotation);
        self.reach("pre_handle", pre, 1.0);
        self.close_in("grasp_handle", world_grasp, 1.0);
        self.hold("close", world_grasp, 0.0, 1.0);
        self.phase = Phase::Open;
        self.push("pull_door", 30.0, StepKind::PullDoor { door, grasp });
        Ok(())
    }
}

/// Why the expert has no plan: no path for the base's footprint around the obstacles.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("the expert found no base path from {from:.2?} to {to:.2?} around the obstacles")]
pub struct NoBasePath {
    /// Where the base stands (x, y in m).
    pub from: [f64; 2],
    /// The turning point before the goal it could not reach (x, y in m).
    pub to: [f64; 2],
}

/// The plan of `task` from the current (just reset) state, or why there is none (no base path
/// around the obstacles).
pub fn plan(
    task: TaskId,
    physics: &Physics,
    object: ObjectKind,
) -> Result<std::result::Result<Vec<PlanStep>, NoBasePath>> {
    let mut builder = PlanBuilder::new(physics);
    match task.mission() {
        Mission::Deliver(delivery) => builder.deliver(delivery, object)?,
        Mission::OpenDoor(_) => builder.open_door()?,
    }
    Ok(match builder.failure {
        Some(reason) => Err(reason),
        None => Ok(builder.steps),
    })
}

/// `angle` wrapped to (-pi, pi].
pub fn wrap_angle(angle: f64) -> f64 {
    let wrapped = angle.rem_euclid(std::f64::consts::TAU);
    if wrapped > std::f64::consts::PI { wrapped - std::f64::consts::TAU } else { wrapped }
}

/// The TCP goal that pulls the door towards `angle` (rad, opening positive).
pub fn door_goal(door: &Isometry3<f64>, grasp: &Isometry3<f64>, angle: f64) -> Isometry3<f64> {
    // the door opens by turning negatively about its hinge's z axis
    let turn = Isometry3::rotation(Vector3::z() * -angle);
    door * turn * grasp
}

/// Door angle the expert pulls to.
pub fn door_target() -> f64 {
    DOOR_TARGET
}

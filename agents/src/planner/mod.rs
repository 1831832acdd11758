//! The decoupled planner baseline (the paper's OMPL baseline): the base drives to a stand
//! point on the known map with the arm tucked, targets are localised from fiducial markers
//! seen by the wrist or front camera (with noise), and the arm then moves with the base still,
//! along RRT-Connect paths in joint space to inverse-kinematics goals. It acts in
//! `joint_velocity` mode. When a marker is not in view, an IK goal is out of reach or no path
//! is found, it stops and reports why (the failure modes of the paper's Fig. 5).

mod arm;
mod failure;
mod markers;

pub use arm::{ArmQ, CollisionChecker, inverse_kinematics, plan_arm_path};
pub use failure::PlanFailure;
pub use markers::{Estimate, Marker, observe};

use std::collections::VecDeque;

use m4d_controllers::panda;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::agent::Agent;
use crate::error::Result;
use crate::expert::map::ClearanceMap;
use crate::expert::navigation::{BaseFootprint, plan_path, point_at, progress_of};
use crate::manip::{
    DOOR_TARGET, FINGERTIP_CLEARANCE, GOAL_FLOOR, HANDLE_DEPTH, RELEASE_CLEARANCE, handle_grasp_rotation,
    top_down_across,
};
use m4d_env::action::{Action, ActionMode, JointVelocityAction};
use m4d_env::objects::ObjectKind;
use m4d_env::observation::Observation;
use m4d_env::physics::Physics;
use m4d_env::task::{Delivery, GoalShape, Mission, PLUS_Y, TaskId};

/// Height of the pre-grasp pose above the grasp point, and of the carry above the object and
/// the goal (m). Lower than the expert's ([`crate::manip::APPROACH_HEIGHT`],
/// [`crate::manip::CARRY_HEIGHT`]): the planner moves the arm to IK solutions of these poses,
/// and at the expert's heights the kitchen's are out of reach under the wall cabinets
/// (reach-kitchen 4 % instead of 100 % over 50 seeds).
const PLANNER_APPROACH_HEIGHT: f64 = 0.1;
const PLANNER_CARRY_HEIGHT: f64 = 0.2;

/// The arm pose while the base drives: the TCP 0.26 m ahead of the base centre (behind the
/// chassis front) and 1.15 m high, above every counter and container rim, tool down.
const TRANSPORT: ArmQ = [0.0, -1.1, 0.0, -1.9, 0.0, 0.8, 0.785];
/// How long the planner looks from one survey pose (s).
const LOOK_DWELL: f64 = 0.6;
/// How far ahead of the base the TCP surveys from (m).
const SURVEY_FORWARD: f64 = 0.5;
/// The survey headings tried after the first, relative to the base (rad, left positive).
const SCAN_YAWS: [f64; 4] = [0.45, -0.45, 0.9, -0.9];
/// Detections averaged before a target counts as localised.
const DETECTIONS: usize = 5;
/// Base speed and gains of the path follower.
const BASE_SPEED: f64 = 0.4;
const BASE_LOOKAHEAD: f64 = 0.3;
/// Arm joint speed limit while following a path (rad/s) and the waypoint tolerance (rad).
const ARM_SPEED: f64 = 0.8;
const WAYPOINT_TOLERANCE: f64 = 0.06;
const FINAL_TOLERANCE: f64 = 0.01;
/// The room the planner keeps around the base centre: the 0.53 m circle that the chassis
/// corners and lidars sweep when it turns in place, and more where there is space.
const PLANNER_FOOTPRINT: BaseFootprint = BaseFootprint { hard: 0.55, preferred: 0.75 };
/// Random restarts of inverse kinematics after the current and the ready configuration.
const IK_RESTARTS: usize = 8;
/// Joint-space step of the door arc (rad of door angle).
const DOOR_STEP: f64 = 0.1;

/// What the planner is localising.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Target {
    Object,
    Goal,
    Handle,
}

/// One step of the planner's sequence.
#[derive(Debug, Clone)]
enum Goal {
    /// Arm to the transport pose.
    Tuck,
    /// Base to the stand point in front of `prior` (known furniture), facing `facing`; in
    /// front of `target` instead when its marker has been read already.
    Drive { prior: [f64; 2], facing: [f64; 2], stand_off: f64, target: Option<Target> },
    /// Point the wrist camera ahead of the base (`yaw` radians to the left), from `height`.
    Survey { height: f64, pitch: f64, yaw: f64 },
    /// Read `target`'s marker until localised; `attempt` counts the survey poses tried.
    Look { target: Target, attempt: usize },
    /// Arm to a TCP pose (by a joint-space path) with the gripper at `gripper`.
    Reach { pose: PoseSpec, gripper: f64 },
    /// Gripper to `gripper`, waiting `seconds`.
    Grip { gripper: f64, seconds: f64 },
    /// Pull the door along its arc (IK waypoints).
    PullDoor,
}

/// TCP poses from the target estimates.
#[derive(Debug, Clone, Copy)]
enum PoseSpec {
    AboveObject(f64),
    Grasp,
    AboveGoal(f64),
    Release,
    InFrontOfHandle(f64),
    /// A pose that points the wrist camera at the workspace ahead of the base: the TCP
    /// `forward` metres ahead of the base at height `height`, the tool `pitch` radians below
    /// the horizontal.
    Survey {
        forward: f64,
        height: f64,
        pitch: f64,
        yaw: f64,
    },
}

/// What the planner is doing now.
#[derive(Debug, Clone)]
enum Motion {
    Idle,
    Driving { path: Vec<[f64; 2]>, facing: [f64; 2] },
    Looking { since: f64 },
    Following { waypoints: Vec<ArmQ>, next: usize, gripper: f64 },
    Gripping { gripper: f64, until: f64 },
}

/// The decoupled planner baseline.
#[derive(Debug, Clone)]
pub struct DecoupledPlanner {
    task: TaskId,
    object: ObjectKind,
    goals: VecDeque<Goal>,
    motion: Motion,
    gripper: f64,
    estimates: [Estimate; 3],
    rng: ChaCha8Rng,
    failure: Option<PlanFailure>,
    started: bool,
}

impl DecoupledPlanner {
    /// The planner for `task` moving `object`.
    pub fn new(task: TaskId, object: ObjectKind) -> Self {
        Self {
            task,
            object,
            goals: VecDeque::new(),
            motion: Motion::Idle,
            gripper: if task.starts_holding() { 0.0 } else { 1.0 },
            estimates: Default::default(),
            rng: ChaCha8Rng::seed_from_u64(0),
            failure: None,
            started: false,
        }
    }

    /// The step in progress, for logs ("done" after the last).
    pub fn stage(&self) -> String {
        self.goals.front().map_or_else(|| "done".to_owned(), |g| format!("{g:?}"))
    }

    /// Why the planner gave up, if it did.
    pub fn failure(&self) -> Option<&PlanFailure> {
        self.failure.as_ref()
    }

    fn estimate(&self, target: Target) -> &Estimate {
        &self.estimates[target as usize]
    }

    /// The marker of `target`, or None when the task has no such target (no object to pick
    /// up, no goal, no handle).
    fn marker(&self, physics: &Physics, target: Target) -> Result<Option<Marker>> {
        let mission = self.task.mission();
        Ok(match target {
            Target::Object => match mission.delivery() {
                Some(Delivery { pickup: Some(_), .. }) => Some(markers::body_marker(physics, self.object.name(), 0.0)?),
                _ => None,
            },
            Target::Goal => match mission.delivery() {
                Some(Delivery { goal, .. }) => {
                    // container and pot markers sit on their walls
                    let lift = match goal.shape {
                        GoalShape::Vessel => 0.05,
                        GoalShape::Mark => 0.0,
                    };
                    Some(markers::body_marker(physics, goal.body, lift)?)
                }
                None => None,
            },
            Target::Handle => match mission.door() {
                Some(_) => Some(markers::site_marker(physics, "handle_grasp")?),
                None => None,
            },
        })
    }

    /// The sequence of the task, from the known map.
    fn sequence(&self, physics: &Physics) -> Result<VecDeque<Goal>> {
        let body = |name: &str| -> Result<[f64; 2]> {
            let p = physics.data().xpos()[physics.scene().body(name)?];
            Ok([p[0], p[1]])
        };
        let top = |support: &str| -> Result<f64> { Ok(physics.scene().surface(support)?.height) };
        let survey = |surface: f64| Goal::Survey { height: (surface + 0.45).min(1.3), pitch: 1.3, yaw: 0.0 };
        let look = |target| Goal::Look { target, attempt: 0 };
        let grasp = [
            look(Target::Object),
            Goal::Reach { pose: PoseSpec::AboveObject(PLANNER_APPROACH_HEIGHT), gripper: 1.0 },
            Goal::Reach { pose: PoseSpec::Grasp, gripper: 1.0 },
            Goal::Grip { gripper: 0.0, seconds: 1.0 },
            Goal::Reach { pose: PoseSpec::AboveObject(PLANNER_CARRY_HEIGHT), gripper: 0.0 },
        ];
        let place = |surface: f64| {
            [
                survey(surface),
                look(Target::Goal),
                Goal::Reach { pose: PoseSpec::AboveGoal(PLANNER_CARRY_HEIGHT), gripper: 0.0 },
                Goal::Reach { pose: PoseSpec::Release, gripper: 0.0 },
                Goal::Grip { gripper: 1.0, seconds: 0.8 },
                Goal::Reach { pose: PoseSpec::AboveGoal(PLANNER_CARRY_HEIGHT), gripper: 1.0 },
            ]
        };
        let drive = |prior: [f64; 2], facing: [f64; 2], depth: f64, target| Goal::Drive {
            prior,
            facing,
            stand_off: depth + 0.45,
            target,
        };
        let mut goals = VecDeque::from([Goal::Tuck]);
        match self.task.mission() {
            Mission::Deliver(delivery) => {
                if let Some(pickup) = delivery.pickup {
                    goals.extend([
                        drive(body(pickup.table)?, pickup.facing, pickup.depth, None),
                        survey(top(pickup.object.support)?),
                    ]);
                    goals.extend(grasp);
                }
                if let Some(approach) = delivery.approach {
                    if delivery.pickup.is_some() {
                        goals.push_back(Goal::Tuck);
                    }
                    let target = approach.aim_at_goal.then_some(Target::Goal);
                    goals.push_back(drive(body(approach.landmark)?, approach.facing, approach.depth, target));
                }
                goals.extend(place(top(delivery.goal.survey)?));
            }
            Mission::OpenDoor(door) => {
                // the handle of the known microwave model, at the door's closed pose
                let [mx, my] = body(door.appliance)?;
                goals.push_back(Goal::Drive {
                    prior: [mx + 0.05, my - 0.25],
                    facing: PLUS_Y,
                    stand_off: 0.8,
                    target: None,
                });
                goals.extend([
                    Goal::Survey { height: 1.1, pitch: 0.3, yaw: 0.0 },
                    look(Target::Handle),
                    Goal::Reach { pose: PoseSpec::InFrontOfHandle(0.12), gripper: 1.0 },
                    Goal::Reach { pose: PoseSpec::InFrontOfHandle(-HANDLE_DEPTH), gripper: 1.0 },
                    Goal::Grip { gripper: 0.0, seconds: 1.0 },
                    Goal::PullDoor,
                ]);
            }
        }
        Ok(goals)
    }

    /// Height and pitch of the survey pose that the current arm pose is closest to: the scan
    /// keeps the first survey's height.
    fn survey_height_pitch(&self, physics: &Physics) -> (f64, f64) {
        let ee = physics.ee_pose().to_isometry();
        let z = ee.rotation * Vector3::z();
        (ee.translation.z, (-z.z).clamp(-1.0, 1.0).asin())
    }

    /// The TCP pose of `spec` from the estimates.
    fn pose(&self, spec: PoseSpec, physics: &Physics) -> Option<Isometry3<f64>> {
        let current = physics.ee_pose().to_isometry().rotation;
        match spec {
            PoseSpec::AboveObject(_) | PoseSpec::Grasp => {
                let marker = self.estimate(Target::Object).pose()?;
                let point = marker * Point3::from(Vector3::from(self.object.grasp_point()));
                let orientation = top_down_across(marker.rotation * Vector3::x(), &current);
                let grasp_z = point.z - self.object.rest_height() + FINGERTIP_CLEARANCE;
                let z = match spec {
                    PoseSpec::AboveObject(h) => grasp_z + h,
                    _ => grasp_z,
                };
                Some(Isometry3::from_parts(Translation3::new(point.x, point.y, z), orientation))
            }
            PoseSpec::AboveGoal(h) => {
                let goal = self.estimate(Target::Goal).pose()?;
                let orientation = top_down_across(current * Vector3::x(), &current);
                let t = goal.translation.vector;
                Some(Isometry3::from_parts(Translation3::new(t.x, t.y, t.z + GOAL_FLOOR + h), orientation))
            }
            PoseSpec::Release => {
                let goal = self.estimate(Target::Goal).pose()?;
                let orientation = top_down_across(current * Vector3::x(), &current);
                let t = goal.translation.vector;
                Some(Isometry3::from_parts(
                    Translation3::new(t.x, t.y, t.z + GOAL_FLOOR + self.object.rest_height() + RELEASE_CLEARANCE),
                    orientation,
                ))
            }
            PoseSpec::InFrontOfHandle(back) => {
                Some(handle_grasp(&self.estimate(Target::Handle).pose()?, 0.0, back, &current))
            }
            PoseSpec::Survey { forward, height, pitch, yaw: offset } => {
                let [x, y, yaw] = physics.base_pose();
                let yaw = yaw + offset;
                let ahead = Vector3::new(yaw.cos(), yaw.sin(), 0.0);
                let z = (ahead * pitch.cos() - Vector3::z() * pitch.sin()).normalize();
                let side = Vector3::z().cross(&z).normalize();
                let frame = nalgebra::Matrix3::from_columns(&[side.cross(&z), side, z]);
                let rotation = UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(frame));
                Some(Isometry3::from_parts(
                    Translation3::new(x + forward * ahead.x, y + forward * ahead.y, height),
                    rotation,
                ))
            }
        }
    }

    /// Starts goal `goal`; Err(why) when it cannot be done.
    fn start(&mut self, goal: &Goal, physics: &Physics) -> std::result::Result<Motion, PlanFailure> {
        let base = physics.base_pose();
        let q = physics.arm_qpos();
        match goal {
            Goal::Tuck => self.arm_path(physics, &TRANSPORT, self.gripper),
            Goal::Drive { prior, facing, stand_off, target } => {
                let known = target.and_then(|t| self.estimate(t).pose()).map(|p| [p.translation.x, p.translation.y]);
                let centre = known.unwrap_or(*prior);
                // in front of the support's centre line, at the target's position along it
                let along = [-facing[1], facing[0]];
                let offset = (centre[0] - prior[0]) * along[0] + (centre[1] - prior[1]) * along[1];
                let front = [prior[0] + offset * along[0], prior[1] + offset * along[1]];
                let stand = [front[0] - stand_off * facing[0], front[1] - stand_off * facing[1]];
                let map = ClearanceMap::new(physics, &[[base[0], base[1]]]);
                let path = plan_path(&map, [base[0], base[1]], stand, &PLANNER_FOOTPRINT)
                    .ok_or(PlanFailure::NoBasePath(stand))?;
                Ok(Motion::Driving { path, facing: *facing })
            }
            Goal::Survey { height, pitch, yaw } => {
                let spec = PoseSpec::Survey { forward: SURVEY_FORWARD, height: *height, pitch: *pitch, yaw: *yaw };
                self.start(&Goal::Reach { pose: spec, gripper: self.gripper }, physics)
            }
            Goal::Look { .. } => Ok(Motion::Looking { since: physics.time() }),
            Goal::Reach { pose, gripper } => {
                let pose = self.pose(*pose, physics).ok_or(PlanFailure::NotLocalised)?;
                let mut starts = vec![q, panda::READY];
                starts.extend((0..IK_RESTARTS).map(|_| random_configuration(&mut self.rng)));
                let solution = starts
                    .iter()
                    .find_map(|start| inverse_kinematics(base, start, &pose))
                    .ok_or_else(|| PlanFailure::OutOfReach(pose.translation.vector.into()))?;
                self.arm_path(physics, &solution, *gripper)
            }
            Goal::Grip { gripper, seconds } => {
                self.gripper = *gripper;
                Ok(Motion::Gripping { gripper: *gripper, until: physics.time() + seconds })
            }
            Goal::PullDoor => {
                let handle = self.estimate(Target::Handle).pose().ok_or(PlanFailure::HandleNotLocalised)?;
                let current = physics.ee_pose().to_isometry().rotation;
                let mut waypoints = vec![q];
                let mut angle = DOOR_STEP;
                while angle <= DOOR_TARGET {
                    let pose = handle_grasp(&handle, angle, -HANDLE_DEPTH, &current);
                    let last = *waypoints.last().expect("starts with q");
                    let next = inverse_kinematics(base, &last, &pose).ok_or(PlanFailure::DoorArcOutOfReach(angle))?;
                    waypoints.push(next);
                    angle += DOOR_STEP;
                }
                Ok(Motion::Following { waypoints: arm::densify(&waypoints), next: 1, gripper: 0.0 })
            }
        }
    }

    fn arm_path(&mut self, physics: &Physics, goal: &ArmQ, gripper: f64) -> std::result::Result<Motion, PlanFailure> {
        let allowed = [self.object.name(), "microwave_door"];
        let checker = CollisionChecker::new(physics, &allowed);
        let waypoints =
            plan_arm_path(&checker, &physics.arm_qpos(), goal, &mut self.rng).ok_or(PlanFailure::NoArmPath)?;
        Ok(Motion::Following { waypoints, next: 1, gripper })
    }

    /// The command of the current motion; true when it is finished.
    fn command(&mut self, physics: &Physics) -> Result<(JointVelocityAction, bool)> {
        let mut command = JointVelocityAction { gripper: self.gripper, ..Default::default() };
        let base = physics.base_pose();
        let q = physics.arm_qpos();
        let done = match &mut self.motion {
            Motion::Idle => true,
            Motion::Driving { path, facing } => {
                let end = *path.last().expect("paths have an end");
                let remaining = (end[0] - base[0]).hypot(end[1] - base[1]);
                let carrot = point_at(path, progress_of(path, [base[0], base[1]]) + BASE_LOOKAHEAD);
                let (dx, dy) = (carrot[0] - base[0], carrot[1] - base[1]);
                let distance = dx.hypot(dy).max(1e-9);
                let speed = (1.5 * remaining).min(BASE_SPEED);
                let heading = if remaining < 0.6 { facing[1].atan2(facing[0]) } else { dy.atan2(dx) };
                let yaw_error =
                    (heading - base[2] + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
                let (s, c) = base[2].sin_cos();
                let (vx, vy) = (speed * dx / distance, speed * dy / distance);
                command.base = [c * vx + s * vy, -s * vx + c * vy, (2.0 * yaw_error).clamp(-0.8, 0.8)];
                remaining < 0.05 && yaw_error.abs() < 0.05
            }
            Motion::Looking { .. } => true,
            Motion::Following { waypoints, next, gripper } => {
                command.gripper = *gripper;
                self.gripper = *gripper;
                let target = waypoints[*next];
                let error: [f64; 7] = std::array::from_fn(|i| target[i] - q[i]);
                let largest = error.iter().fold(0.0f64, |m, e| m.max(e.abs()));
                let last = *next + 1 == waypoints.len();
                if last && largest < FINAL_TOLERANCE {
                    true
                } else {
                    if !last && largest < WAYPOINT_TOLERANCE {
                        *next += 1;
                    }
                    // full speed through the intermediate waypoints, slowing down into the last
                    let target = waypoints[*next];
                    let error: [f64; 7] = std::array::from_fn(|i| target[i] - q[i]);
                    let largest = error.iter().fold(1e-9f64, |m, e| m.max(e.abs()));
                    let speed = if *next + 1 == waypoints.len() { (3.0 * largest).min(ARM_SPEED) } else { ARM_SPEED };
                    command.arm = error.map(|e| e / largest * speed);
                    false
                }
            }
            Motion::Gripping { gripper, until } => {
                command.gripper = *gripper;
                physics.time() >= *until
            }
        };
        Ok((command, done))
    }
}

/// A configuration drawn uniformly within the joint limits.
fn random_configuration(rng: &mut ChaCha8Rng) -> ArmQ {
    use rand::Rng;
    std::array::from_fn(|i| rng.random_range(panda::Q_MIN[i] + 0.1..panda::Q_MAX[i] - 0.1))
}

/// The TCP pose on the handle (marker pose at the closed door) with the door open by `angle`,
/// `back` metres in front of the handle (negative: past its axis), in the known geometry of
/// the microwave door: hinge 0.45 m to the left of the handle and 0.05 m behind it.
fn handle_grasp(handle: &Isometry3<f64>, angle: f64, back: f64, current: &UnitQuaternion<f64>) -> Isometry3<f64> {
    let hinge = handle * Isometry3::translation(-0.45, 0.05, 0.0);
    let handle_in_hinge = Isometry3::translation(0.45, -0.05 - back, 0.0);
    let rotation = handle_grasp_rotation(&hinge.rotation, current);
    let turn = Isometry3::rotation(Vector3::z() * -angle);
    hinge * turn * Isometry3::from_parts(handle_in_hinge.translation, rotation)
}

impl Agent for DecoupledPlanner {
    fn name(&self) -> &str {
        "planner"
    }

    fn action_mode(&self) -> ActionMode {
        ActionMode::JointVelocity
    }

    fn reset(&mut self, seed: u64) {
        *self = Self::new(self.task, self.object);
        self.rng = ChaCha8Rng::seed_from_u64(seed ^ 0x0a11_ce5e);
    }

    fn act(&mut self, _obs: &Observation, physics: &Physics) -> Result<Action> {
        if !self.started {
            self.goals = self.sequence(physics)?;
            self.started = true;
        }
        // keep reading markers whenever they are in view
        for target in [Target::Object, Target::Goal, Target::Handle] {
            // the object is read before it is grasped; goals whenever they come into view
            let before_grasp = target != Target::Object || self.gripper > 0.5;
            if before_grasp
                && self.estimate(target).count() < DETECTIONS
                && let Some(marker) = self.marker(physics, target)?
            {
                observe(physics, marker, &mut self.estimates[target as usize], &mut self.rng);
            }
        }
        loop {
            if self.failure.is_some() {
                let hold = JointVelocityAction { gripper: self.gripper, ..Default::default() };
                return Ok(Action::JointVelocity(hold));
            }
            if let (Motion::Looking { since }, Some(Goal::Look { target, attempt })) =
                (&self.motion, self.goals.front())
            {
                let (target, attempt) = (*target, *attempt);
                if self.estimate(target).count() >= DETECTIONS {
                    self.goals.pop_front();
                    self.motion = Motion::Idle;
                } else if physics.time() - since > LOOK_DWELL {
                    // look elsewhere: the next reachable survey pose of the scan, then give up
                    self.goals.pop_front();
                    self.motion = Motion::Idle;
                    let (height, pitch) = self.survey_height_pitch(physics);
                    let next = (attempt..SCAN_YAWS.len()).find(|&k| {
                        let spec = PoseSpec::Survey { forward: SURVEY_FORWARD, height, pitch, yaw: SCAN_YAWS[k] };
                        self.pose(spec, physics).is_some_and(|pose| {
                            inverse_kinematics(physics.base_pose(), &physics.arm_qpos(), &pose).is_some()
                        })
                    });
                    match next {
                        Some(k) => {
                            self.goals.push_front(Goal::Look { target, attempt: k + 1 });
                            self.goals.push_front(Goal::Survey { height, pitch, yaw: SCAN_YAWS[k] });
                        }
                        None => {
                            self.failure = Some(PlanFailure::MarkerNotSeen(format!("{target:?}")));
                            continue;
                        }
                    }
                } else {
                    return Ok(Action::JointVelocity(JointVelocityAction {
                        gripper: self.gripper,
                        ..Default::default()
                    }));
                }
            }
            let (command, done) = self.command(physics)?;
            if !done {
                return Ok(Action::JointVelocity(command));
            }
            if !matches!(self.motion, Motion::Idle) {
                // the current goal is finished
                self.goals.pop_front();
            }
            let Some(goal) = self.goals.front().cloned() else {
                self.motion = Motion::Idle;
                return Ok(Action::JointVelocity(JointVelocityAction { gripper: self.gripper, ..Default::default() }));
            };
            match self.start(&goal, physics) {
                Ok(motion) => self.motion = motion,
                Err(reason) => self.failure = Some(reason),
            }
            if matches!(self.motion, Motion::Looking { .. }) {
                return Ok(Action::JointVelocity(JointVelocityAction { gripper: self.gripper, ..Default::default() }));
            }
        }
    }
}

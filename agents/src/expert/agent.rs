//! The scripted expert: follows the plan of [`super::plan`] step by step with `ee_goal`
//! actions, reading privileged state, so any controller preset executes it.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::agent::Agent;
use crate::error::Result;
use m4d_env::action::{Action, ActionMode, EeGoalAction};
use m4d_env::objects::ObjectKind;
use m4d_env::observation::Observation;
use m4d_env::physics::{Physics, Pose};
use m4d_env::task::{Phase, TaskId, door_angle};

use super::map::ClearanceMap;
use super::navigation::{BaseFootprint, plan_path, point_at, progress_of};
use super::plan::{NoBasePath, PlanStep, StepKind, door_goal, door_target, plan};

/// How far ahead of the TCP, along the base's path, its goal is put (m): far enough that the
/// servo runs near full speed and the controller drives the base, near enough that the arm
/// does not stretch out and dip towards the furniture.
/// 0.6 m: with the arm reaching its velocity limits, 0.4 m let it fold back over the base when
/// the path starts by backing away from a counter (4 % collisions in `pick-place-kitchen`);
/// 0.6 and 0.7 m gave none in 250 episodes, 0.5 m two.
const LOOKAHEAD: f64 = 0.6;
/// The base counts as at the end of its path within this distance (m).
const ARRIVAL: f64 = 0.25;
/// How far ahead of the current door angle the TCP pulls (rad).
const DOOR_LEAD: f64 = 0.25;
/// How far the base may stray from its path before the labeller plans a new one (m).
const REPLAN_DISTANCE: f64 = 0.3;
/// The farthest a labeller's goal is put from the TCP (m): a little beyond the farthest the
/// expert's own goals lead its TCP (0.79 m, its navigation carrot at the start), so a driver far
/// from where the plan wants it is labelled with the way there, at the pace of the
/// demonstrations, rather than with a distant goal.
const LABEL_REACH: f64 = 0.85;
/// The rotation within which a labeller counts a reach as done (rad): a driver holds the object
/// at its own wrist angle, often 0.2 to 0.3 rad from the plan's, and the labels must not stay on
/// a step for want of a turn the driver never makes (its position tolerance stays the plan's).
const LABEL_ROTATION_TOLERANCE: f64 = 0.35;

/// The privileged scripted expert of a task.
#[derive(Debug, Clone)]
pub struct ScriptedExpert {
    task: TaskId,
    object: ObjectKind,
    steps: Option<Vec<PlanStep>>,
    current: usize,
    step_started: f64,
    /// The TCP pose when the current step started.
    step_start_pose: Isometry3<f64>,
    /// Why the expert could not plan the episode, if it could not.
    failure: Option<NoBasePath>,
    /// Whether it labels states another agent drives to (see [`ScriptedExpert::labeller`]).
    labelling: bool,
}

impl ScriptedExpert {
    /// The expert of `task` moving `object`.
    pub fn new(task: TaskId, object: ObjectKind) -> Self {
        Self {
            task,
            object,
            steps: None,
            current: 0,
            step_started: 0.0,
            step_start_pose: Isometry3::identity(),
            failure: None,
            labelling: false,
        }
    }

    /// The expert as the labeller of states another agent drives to (DAgger). A step ends only
    /// once it is done, however long the driver takes, so the labels keep pointing where the
    /// step is going rather than on to a later step's goal from wherever the driver is stuck;
    /// and a base that strays from its path gets a path from where it is (the driver may have
    /// taken another way around the obstacles), so the labels never point across one. When the
    /// driver brings the task into a later phase by another way (it grasps without passing the
    /// pre-grasp pose), the plan moves on to that phase's first step. A goal farther from the
    /// TCP than `LABEL_REACH` is brought within it, on the way to the goal.
    pub fn labeller(task: TaskId, object: ObjectKind) -> Self {
        Self { labelling: true, ..Self::new(task, object) }
    }

    /// The name of the step in progress ("done" after the last, "plan" before the first act).
    pub fn stage(&self) -> &'static str {
        match &self.steps {
            None => "plan",
            Some(steps) => steps.get(self.current).map_or("done", |s| s.name),
        }
    }

    /// Why the expert could not plan the episode (no base path around the obstacles), if so:
    /// it then holds still and the episode runs into its time limit.
    pub fn failure(&self) -> Option<&NoBasePath> {
        self.failure.as_ref()
    }

    /// Moves the plan on to the first step of the task's phase `observed` when that phase comes
    /// later in the plan than the current step's: a labeller follows the driver into a phase it
    /// reached by another way (grasping without passing the pre-grasp pose, say), so that its
    /// labels stop pointing back at the step the driver skipped. Phases the plan does not name,
    /// and a phase that went back, leave the plan where it is.
    fn catch_up(&mut self, steps: &[PlanStep], observed: Phase, physics: &Physics) {
        let first_of = |phase: Phase| steps.iter().position(|s| s.phase == phase);
        let Some(step) = steps.get(self.current) else { return };
        if let (Some(target), Some(current)) = (first_of(observed), first_of(step.phase))
            && target > current
        {
            self.current = target;
            self.step_started = physics.time();
            self.step_start_pose = physics.ee_pose().to_isometry();
        }
    }

    /// Whether the current step is finished in this state.
    fn finished(&self, step: &PlanStep, physics: &Physics, elapsed: f64) -> Result<bool> {
        let ee = physics.ee_pose().to_isometry();
        Ok(match &step.kind {
            StepKind::Navigate { path, .. } => {
                let [x, y, _] = physics.base_pose();
                let stand = path[path.len() - 2];
                let target = path[path.len() - 1];
                (x - stand[0]).hypot(y - stand[1]) < ARRIVAL
                    || (ee.translation.x - target[0]).hypot(ee.translation.y - target[1]) < ARRIVAL
            }
            StepKind::Reach { goal, tolerance, .. } => {
                let rotation_tolerance =
                    if self.labelling { tolerance.1.max(LABEL_ROTATION_TOLERANCE) } else { tolerance.1 };
                (goal.translation.vector - ee.translation.vector).norm() < tolerance.0
                    && goal.rotation.angle_to(&ee.rotation) < rotation_tolerance
            }
            StepKind::Hold { seconds, .. } => elapsed >= *seconds,
            StepKind::PullDoor { .. } => door_angle(physics)? >= door_target(),
        })
    }

    /// The goal of the current step in this state.
    fn goal(&self, step: &PlanStep, physics: &Physics) -> Result<(Isometry3<f64>, f64)> {
        Ok(match &step.kind {
            StepKind::Reach { goal, gripper, speed: Some(speed), .. } => {
                let start = &self.step_start_pose;
                let distance = (goal.translation.vector - start.translation.vector).norm();
                let elapsed = physics.time() - self.step_started;
                let t = if distance > 0.0 { (speed * elapsed / distance).min(1.0) } else { 1.0 };
                let position = start.translation.vector.lerp(&goal.translation.vector, t);
                let rotation = start.rotation.slerp(&goal.rotation, t);
                (Isometry3::from_parts(position.into(), rotation), *gripper)
            }
            StepKind::Navigate { path, height, orientation, facing_yaw, gripper } => {
                let ee = physics.ee_pose().pos;
                let carrot = point_at(path, progress_of(path, [ee[0], ee[1]]) + LOOKAHEAD);
                let remaining_turn = super::plan::wrap_angle(physics.base_pose()[2] - facing_yaw);
                let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), remaining_turn) * orientation;
                (Isometry3::from_parts(Translation3::new(carrot[0], carrot[1], *height), rotation), *gripper)
            }
            StepKind::Reach { goal, gripper, .. } | StepKind::Hold { goal, gripper, .. } => (*goal, *gripper),
            StepKind::PullDoor { door, grasp } => {
                let angle = (door_angle(physics)? + DOOR_LEAD).min(door_target() + 0.05);
                (door_goal(door, grasp, angle), 0.0)
            }
        })
    }
}

/// Plans a navigation step's path anew from the base's position when the base is farther than
/// [`REPLAN_DISTANCE`] from it, keeping the path's last two legs (to the stand point and the
/// target); the path stays as it was if no way from there is found.
fn replan_if_strayed(step: &mut PlanStep, physics: &Physics) {
    let StepKind::Navigate { path, .. } = &mut step.kind else {
        return;
    };
    let [x, y, _] = physics.base_pose();
    let nearest = point_at(path, progress_of(path, [x, y]));
    if path.len() < 3 || (nearest[0] - x).hypot(nearest[1] - y) <= REPLAN_DISTANCE {
        return;
    }
    let (turn, last_legs) = (path[path.len() - 3], path[path.len() - 2..].to_vec());
    let map = ClearanceMap::new(physics, &[[x, y]]);
    if let Some(mut fresh) = plan_path(&map, [x, y], turn, &BaseFootprint::default()) {
        fresh.extend(last_legs);
        *path = fresh;
    }
}

/// `goal` with its position moved towards `tcp`'s, along the straight line, until it is within
/// [`LABEL_REACH`] of it.
fn within_label_reach(goal: &Isometry3<f64>, tcp: &Isometry3<f64>) -> Isometry3<f64> {
    let offset = goal.translation.vector - tcp.translation.vector;
    let distance = offset.norm();
    if distance <= LABEL_REACH {
        return *goal;
    }
    let position = tcp.translation.vector + offset * (LABEL_REACH / distance);
    Isometry3::from_parts(position.into(), goal.rotation)
}

impl Agent for ScriptedExpert {
    fn name(&self) -> &str {
        "expert"
    }

    fn action_mode(&self) -> ActionMode {
        ActionMode::EeGoal
    }

    fn reset(&mut self, _seed: u64) {
        self.steps = None;
        self.current = 0;
        self.failure = None;
    }

    fn act(&mut self, _obs: &Observation, physics: &Physics) -> Result<Action> {
        let time = physics.time();
        if self.steps.is_none() {
            self.steps = Some(match plan(self.task, physics, self.object)? {
                Ok(steps) => steps,
                Err(reason) => {
                    self.failure = Some(reason);
                    Vec::new()
                }
            });
            self.step_started = time;
            self.step_start_pose = physics.ee_pose().to_isometry();
        }
        let mut steps = self.steps.take().expect("planned above");
        // advance past every finished (or timed out) step
        while let Some(step) = steps.get(self.current) {
            let elapsed = time - self.step_started;
            if self.finished(step, physics, elapsed)? || (!self.labelling && elapsed > step.timeout) {
                self.current += 1;
                self.step_started = time;
                self.step_start_pose = physics.ee_pose().to_isometry();
            } else {
                break;
            }
        }
        if self.labelling {
            let observed = self.task.status(physics, self.object)?.phase;
            self.catch_up(&steps, observed, physics);
        }
        if let Some(step) = steps.get_mut(self.current).filter(|_| self.labelling) {
            replan_if_strayed(step, physics);
        }
        let goal = match steps.get(self.current).or(steps.last()) {
            Some(step) => self.goal(step, physics),
            None => Ok((physics.ee_pose().to_isometry(), 1.0)),
        };
        self.steps = Some(steps);
        let (mut goal, gripper) = goal?;
        if self.labelling {
            goal = within_label_reach(&goal, &physics.ee_pose().to_isometry());
        }
        Ok(Action::EeGoal(EeGoalAction { pose: Pose::from_isometry(&goal), gripper, cam_pan: 0.0 }))
    }
}

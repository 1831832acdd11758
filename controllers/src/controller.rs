//! The whole-body controller: servo the TCP towards a goal pose (or follow a twist), build the
//! QP of the chosen formulation with its preferences and constraints, solve it, and return
//! base and joint velocities. Named presets give the paper's four variants.

use std::time::Instant;

use nalgebra::{Isometry3, Vector3};

use crate::acceleration::{AccelerationLimits, Relaxation};
use crate::constraints::{self, CollisionPoint, ConstraintConfig};
use crate::error::ControllerError;
use crate::formulation::{CostTerms, Formulation};
use crate::kinematics::{ARM_START, DOF, DarkoKinematics, JointVector, KinematicState, Kinematics, Twist};
use crate::manipulability::{icn, icn_gradient_analytic, icn_gradient_fd, yoshikawa_gradient};
use crate::qp::{QpSolver, SolveStatus};
use crate::servo::{ServoConfig, ServoOutput};
use crate::solvers::SolverKind;

/// A weight that is constant or, as in Haviland's holistic controller, inversely proportional
/// to the spatial error (cheap while far from the goal, stiff close to it).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum WeightSchedule {
    /// The same weight everywhere.
    Constant {
        /// The weight.
        value: f64,
    },
    /// `scale / clamp(e, min_error, max_error)`, `e` the spatial error (m).
    InverseError {
        /// Numerator.
        scale: f64,
        /// Floor on the error, which caps the weight.
        min_error: f64,
        /// Ceiling on the error, which keeps the weight from vanishing far from the goal (where
        /// the preferences would otherwise outweigh the task).
        max_error: f64,
    },
}

impl WeightSchedule {
    /// The weight at spatial error `e`.
    pub fn at(&self, e: f64) -> f64 {
        match *self {
            WeightSchedule::Constant { value } => value,
            WeightSchedule::InverseError { scale, min_error, max_error } => scale / e.clamp(min_error, max_error),
        }
    }

    fn validate(&self, name: &str) -> Result<(), ControllerError> {
        let ok = match *self {
            WeightSchedule::Constant { value } => value > 0.0 && value.is_finite(),
            WeightSchedule::InverseError { scale, min_error, max_error } => {
                scale > 0.0 && scale.is_finite() && min_error > 0.0 && max_error >= min_error
            }
        };
        if ok { Ok(()) } else { Err(ControllerError::config(name, format!("{self:?}"), "positive, finite weights")) }
    }
}

/// How the ICN gradient is computed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum IcnGradient {
    /// Centred finite differences with step `delta` (rad), as in eq. (14).
    FiniteDifference {
        /// Step of the differences.
        delta: f64,
    },
    /// From the kinematic Hessian and the Jacobian's singular vectors.
    Analytic,
}

/// The ICN preference: `-gain * grad ICN(q)` added to the linear term.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IcnPreference {
    /// Gain on the gradient.
    pub gain: f64,
    /// Gradient method.
    pub gradient: IcnGradient,
}

/// A posture task: `cost * |qdot_arm - gain * (reference - q_arm)|^2` added to the cost, which
/// pulls the arm towards `reference` where the TCP task leaves it free (mink's PostureTask).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PostureTask {
    /// Weight against the TCP task (HoMeR: 1e-3).
    pub cost: f64,
    /// Rate (1/s) at which the joint error is closed.
    pub gain: f64,
    /// Rest configuration of the arm (rad).
    pub reference: [f64; 7],
}

/// HoMeR's posture cost and base damping.
const DIFF_IK_POSTURE_COST: f64 = 1e-3;
const DIFF_IK_BASE_DAMPING: f64 = 1.5;
/// The arm's own velocity weight under differential IK: only a Levenberg-Marquardt damping that
/// keeps the problem well posed; the posture task weighs the arm.
const DIFF_IK_LM_DAMPING: f64 = 1e-6;

/// The named controller variants: the paper's four and HoMeR's differential IK.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// Holistic QP with slack and Haviland's error-dependent weights.
    Baseline,
    /// The reduced QP (slack eliminated) with a constant task weight.
    ElimSlacks,
    /// The baseline with the ICN preference.
    BaselineIcn,
    /// Reduced QP with the ICN preference: ReM-QP.
    RemQp,
    /// Differential inverse kinematics as HoMeR's whole-body controller runs it (mink): the TCP
    /// task at cost 1, an arm posture task at 1e-3, base damping 1.5, velocity and
    /// configuration limits; no manipulability, heading or ICN preference.
    DiffIk,
}

impl Preset {
    /// The paper's four presets, in its order (Tables I and II).
    pub const PAPER: [Preset; 4] = [Preset::Baseline, Preset::ElimSlacks, Preset::BaselineIcn, Preset::RemQp];
    /// Every preset: the paper's four and HoMeR's differential IK.
    pub const ALL: [Preset; 5] =
        [Preset::Baseline, Preset::ElimSlacks, Preset::BaselineIcn, Preset::RemQp, Preset::DiffIk];

    /// The preset's name as `--controllers` spells it.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Baseline => "baseline",
            Preset::ElimSlacks => "elim-slacks",
            Preset::BaselineIcn => "baseline-icn",
            Preset::RemQp => "rem-qp",
            Preset::DiffIk => "diff-ik",
        }
    }

    /// The paper's label of the variant.
    pub fn label(self) -> &'static str {
        match self {
            Preset::Baseline => "Baseline",
            Preset::ElimSlacks => "Elim. Slacks",
            Preset::BaselineIcn => "Baseline+ICN",
            Preset::RemQp => "Ours (ReM-QP)",
            Preset::DiffIk => "Diff. IK (HoMeR)",
        }
    }

    /// Whether the preset eliminates the slack (the reduced QP).
    pub fn is_reduced(self) -> bool {
        matches!(self, Preset::ElimSlacks | Preset::RemQp | Preset::DiffIk)
    }

    /// Whether the preset adds the ICN preference.
    pub fn has_icn(self) -> bool {
        matches!(self, Preset::BaselineIcn | Preset::RemQp)
    }

    /// The task-weight stiffness the preset uses by default (see [`ControllerConfig::preset`]).
    pub fn default_stiffness(self) -> f64 {
        match self {
            Preset::ElimSlacks | Preset::RemQp => REDUCED_STIFFNESS,
            Preset::Baseline | Preset::BaselineIcn | Preset::DiffIk => 1.0,
        }
    }

    /// Parses a preset name; the error lists the valid ones.
    pub fn parse(name: &str) -> Result<Self, ControllerError> {
        Self::ALL.into_iter().find(|p| p.name() == name).ok_or_else(|| ControllerError::UnknownPreset {
            name: name.to_owned(),
            valid: Self::ALL.map(|p| p.name()).to_vec(),
        })
    }
}

/// Every weight and gain of the controller, with documented defaults (the `rem-qp` preset).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// Holistic (with slack) or reduced.
    pub formulation: Formulation,
    /// The servoing law.
    pub servo: ServoConfig,
    /// Regularisation weight of each arm joint velocity (Haviland: 0.01).
    pub arm_weight: f64,
    /// Regularisation weight of the base velocities.
    pub base_weight: WeightSchedule,
    /// Weight of the task error (the slack weight of the holistic form).
    pub task_weight: WeightSchedule,
    /// Gain of the Yoshikawa manipulability preference of the arm (Haviland: 1).
    pub manipulability_gain: f64,
    /// Gain of the base heading preference towards the TCP (Haviland: 0.5).
    pub heading_gain: f64,
    /// The ICN preference, if any.
    pub icn: Option<IcnPreference>,
    /// The arm posture task, if any (differential IK's pull towards a rest configuration).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub posture: Option<PostureTask>,
    /// Limits and dampers.
    pub constraints: ConstraintConfig,
    /// QP solver.
    pub solver: SolverKind,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self::preset(Preset::RemQp)
    }
}

/// Haviland's `1/e` weight, with the error clamped to [0.01, 1] m.
const HAVILAND_INVERSE_ERROR: WeightSchedule =
    WeightSchedule::InverseError { scale: 1.0, min_error: 0.01, max_error: 1.0 };
/// How much stiffer than the baseline the reduced presets weigh the task and the preferences
/// against the velocity regularisation: with equal weights the reduced form would only be a
/// faster way to solve the same problem (see `formulation`).
const REDUCED_STIFFNESS: f64 = 10.0;
/// Gains of the preferences at the holistic stiffness. Haviland's published gains (1 and 0.5)
/// let the preferences outweigh the task far from the goal in this simulation, and the TCP
/// sags by decimetres while carrying; a tenth of the manipulability gain and 0.3 of the heading
/// gain keep the carry level. The ICN gain is 0.5.
const MANIPULABILITY_GAIN: f64 = 0.1;
const HEADING_GAIN: f64 = 0.15;
const ICN_GAIN: f64 = 0.5;

impl ControllerConfig {
    /// The configuration of a named variant.
    ///
    /// The holistic presets use Haviland's weights: arm 0.01, base and slack `1/e` (the spatial
    /// error `e` clamped to [0.01, 1] m), slack bounded by 10, with manipulability gain 0.1 and
    /// heading gain 0.15. The reduced presets eliminate the slack and weigh the task and every
    /// preference `REDUCED_STIFFNESS` times more against the same velocity regularisation. The
    /// ICN presets add `-k grad ICN` with `k` = 0.5 (holistic) or 5 (reduced), the gradient by
    /// centred differences with a 1e-4 rad step.
    pub fn preset(preset: Preset) -> Self {
        Self::preset_with_stiffness(preset, preset.default_stiffness())
    }

    /// A variant's configuration with the task weight and the preferences scaled by
    /// `stiffness` against the velocity regularisation (1 for the holistic presets and
    /// `REDUCED_STIFFNESS` for the reduced ones by default): the knob that trades task time for
    /// smoothness, which `m4d wbc-bench --stiffness` sweeps.
    pub fn preset_with_stiffness(preset: Preset, stiffness: f64) -> Self {
        if preset == Preset::DiffIk {
            return Self::diff_ik(stiffness);
        }
        let (reduced, with_icn) = (preset.is_reduced(), preset.has_icn());
        Self {
            formulation: if reduced { Formulation::Reduced } else { Formulation::Holistic { slack_bound: Some(10.0) } },
            servo: ServoConfig::default(),
            arm_weight: 0.01,
            base_weight: HAVILAND_INVERSE_ERROR,
            task_weight: WeightSchedule::InverseError { scale: stiffness, min_error: 0.01, max_error: 1.0 },
            manipulability_gain: MANIPULABILITY_GAIN * stiffness,
            heading_gain: HEADING_GAIN * stiffness,
            icn: with_icn.then_some(IcnPreference {
                gain: ICN_GAIN * stiffness,
                gradient: IcnGradient::FiniteDifference { delta: 1e-4 },
            }),
            posture: None,
            constraints: ConstraintConfig::default(),
            solver: SolverKind::ActiveSet,
        }
    }

    /// HoMeR's whole-body controller (mink's differential IK) in this QP: the reduced form
    /// with the TCP task at weight `stiffness` (1: mink's frame cost), the arm at the posture
    /// cost 1e-3 pulling towards the Panda's ready pose at the servo's rate, the base
    /// velocities damped at 1.5, no preference; the same servo, velocity limits and joint-limit
    /// dampers (mink's configuration limit) as the other presets. mink solves for a position step `dq` with
    /// `J dq = e`; the costs are the same in velocity form (every term divided by dt^2), and
    /// the task is the servo's twist so that goals far away are approached at bounded speed.
    fn diff_ik(stiffness: f64) -> Self {
        Self {
            formulation: Formulation::Reduced,
            servo: ServoConfig::default(),
            arm_weight: DIFF_IK_LM_DAMPING,
            base_weight: WeightSchedule::Constant { value: DIFF_IK_BASE_DAMPING },
            task_weight: WeightSchedule::Constant { value: stiffness },
            manipulability_gain: 0.0,
            heading_gain: 0.0,
            icn: None,
            posture: Some(PostureTask {
                cost: DIFF_IK_POSTURE_COST,
                gain: ServoConfig::default().gain_linear,
                reference: crate::panda::READY,
            }),
            constraints: ConstraintConfig::default(),
            solver: SolverKind::ActiveSet,
        }
    }

    /// Checks every field; the message names the first invalid one.
    pub fn validate(&self) -> Result<(), ControllerError> {
        if !(self.arm_weight > 0.0 && self.arm_weight.is_finite()) {
            return Err(ControllerError::config("arm_weight", self.arm_weight, "a positive weight"));
        }
        self.base_weight.validate("base_weight")?;
        self.task_weight.validate("task_weight")?;
        for (name, gain) in [("manipulability_gain", self.manipulability_gain), ("heading_gain", self.heading_gain)] {
            if !(gain >= 0.0 && gain.is_finite()) {
                return Err(ControllerError::config(name, gain, "a gain >= 0"));
            }
        }
        if let Some(icn) = &self.icn {
            if !(icn.gain >= 0.0 && icn.gain.is_finite()) {
                return Err(ControllerError::config("icn.gain", icn.gain, "a gain >= 0"));
            }
            if let IcnGradient::FiniteDifference { delta } = icn.gradient
                && !(delta > 0.0 && delta < 0.1)
            {
                return Err(ControllerError::config("icn.gradient.delta", delta, "(0, 0.1) rad"));
            }
        }
        if let Some(posture) = &self.posture {
            let ok = |v: f64| v >= 0.0 && v.is_finite();
            if !ok(posture.cost) || !ok(posture.gain) || !posture.reference.iter().all(|v| v.is_finite()) {
                return Err(ControllerError::config(
                    "posture",
                    format!("{posture:?}"),
                    "cost and gain >= 0, a finite reference",
                ));
            }
        }
        if let Formulation::Holistic { slack_bound: Some(b) } = self.formulation
            && (b.is_nan() || b <= 0.0)
        {
            return Err(ControllerError::config("formulation.slack_bound", b, "a positive bound"));
        }
        let servo = &self.servo;
        for (name, v) in [
            ("servo.gain_linear", servo.gain_linear),
            ("servo.gain_angular", servo.gain_angular),
            ("servo.max_linear", servo.max_linear),
            ("servo.max_angular", servo.max_angular),
            ("servo.arrival_position", servo.arrival_position),
            ("servo.arrival_angle", servo.arrival_angle),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(ControllerError::config(name, v, "a positive value"));
            }
        }
        self.constraints.validate()
    }
}

/// The result of one control tick.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlOutput {
    /// Commanded velocities `[xdot, ydot, yawdot (world), q1dot..q7dot]`. When no QP could be
    /// solved this is the safe command: the previous command braked at the acceleration limits
    /// (zero without acceleration limits).
    pub qdot: JointVector,
    /// How the QP solve ended (the last attempt's status).
    pub status: SolveStatus,
    /// Whether the acceleration bounds had to be relaxed this tick.
    pub relaxation: Relaxation,
    /// The servo's error and twist (for twist ticks: the twist, zero errors).
    pub servo: ServoOutput,
    /// The ICN of the whole-body Jacobian at this configuration.
    pub icn: f64,
    /// Time to build the problem (kinematics, preferences, constraints), seconds.
    pub build_seconds: f64,
    /// Time to solve it, seconds.
    pub solve_seconds: f64,
}

/// Running counts of a controller's solves.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct ControllerStats {
    /// Ticks run.
    pub ticks: usize,
    /// Ticks whose solve failed (safe command sent).
    pub failures: usize,
    /// Ticks solved only with the acceleration bounds widened.
    pub acceleration_widened: usize,
    /// Ticks solved only without acceleration bounds.
    pub acceleration_dropped: usize,
    /// Sum of solve times, seconds.
    pub solve_seconds: f64,
    /// Longest solve, seconds.
    pub max_solve_seconds: f64,
}

impl ControllerStats {
    /// Counts one tick: the one place solves are counted (the controller keeps a running
    /// account; the env one per step; the benchmark merges those of an episode).
    pub fn record(&mut self, out: &ControlOutput) {
        self.ticks += 1;
        self.failures += usize::from(!out.status.is_solved());
        self.acceleration_widened += usize::from(out.relaxation == Relaxation::Widened);
        self.acceleration_dropped += usize::from(out.relaxation == Relaxation::Dropped);
        self.solve_seconds += out.solve_seconds;
        self.max_solve_seconds = self.max_solve_seconds.max(out.solve_seconds);
    }

    /// Adds the counts of `other`.
    pub fn merge(&mut self, other: &ControllerStats) {
        self.ticks += other.ticks;
        self.failures += other.failures;
        self.acceleration_widened += other.acceleration_widened;
        self.acceleration_dropped += other.acceleration_dropped;
        self.solve_seconds += other.solve_seconds;
        self.max_solve_seconds = self.max_solve_seconds.max(other.max_solve_seconds);
    }

    /// Ticks whose QP was solved only with the acceleration bounds widened or dropped.
    pub fn acceleration_relaxed(&self) -> usize {
        self.acceleration_widened + self.acceleration_dropped
    }

    /// Mean solve time (microseconds; 0 without ticks).
    pub fn solve_us_mean(&self) -> f64 {
        1e6 * self.solve_seconds / self.ticks.max(1) as f64
    }

    /// Longest solve time (microseconds).
    pub fn solve_us_max(&self) -> f64 {
        1e6 * self.max_solve_seconds
    }
}

/// What a controller carries from one tick to the next (the last command, the solve counts):
/// taken before a look-ahead and put back after it.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerMemory {
    previous: JointVector,
    stats: ControllerStats,
}

/// The whole-body controller of DARKO.
pub struct WholeBodyController {
    config: ControllerConfig,
    kinematics: DarkoKinematics,
    solver: Box<dyn QpSolver + Send>,
    stats: ControllerStats,
    /// The last command, around which the acceleration limits bound the next one.
    previous: JointVector,
    /// Seconds between ticks.
    period: f64,
}

/// The control period a new controller assumes (s): 100 Hz, the env's default.
pub const DEFAULT_PERIOD: f64 = 0.01;

impl std::fmt::Debug for WholeBodyController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WholeBodyController")
            .field("config", &self.config)
            .field("solver", &self.solver.name())
            .finish()
    }
}

impl WholeBodyController {
    /// A controller with a validated configuration.
    pub fn new(config: ControllerConfig) -> Result<Self, ControllerError> {
        config.validate()?;
        let solver = config.solver.build();
        Ok(Self {
            config,
            kinematics: DarkoKinematics::default(),
            solver,
            stats: ControllerStats::default(),
            previous: JointVector::zeros(),
            period: DEFAULT_PERIOD,
        })
    }

    /// Sets the seconds between ticks, over which the acceleration limits allow a change.
    pub fn set_period(&mut self, period: f64) -> Result<(), ControllerError> {
        if !(period > 0.0 && period.is_finite()) {
            return Err(ControllerError::config("control period", period, "a positive number of seconds"));
        }
        self.period = period;
        Ok(())
    }

    /// Starts a new motion from `qdot` (at rest: zeros): the next command is bounded around it.
    pub fn reset_motion(&mut self, qdot: JointVector) {
        self.previous = qdot;
    }

    /// The last command sent.
    pub fn previous_command(&self) -> &JointVector {
        &self.previous
    }

    /// A controller of a named variant.
    pub fn from_preset(preset: Preset) -> Self {
        Self::new(ControllerConfig::preset(preset)).expect("presets are valid")
    }

    /// The configuration.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// The kinematic model.
    pub fn kinematics(&self) -> &DarkoKinematics {
        &self.kinematics
    }

    /// Solve counts so far.
    pub fn stats(&self) -> &ControllerStats {
        &self.stats
    }

    /// Clears the solve counts.
    pub fn reset_stats(&mut self) {
        self.stats = ControllerStats::default();
    }

    /// Everything the next ticks depend on besides their inputs.
    pub fn memory(&self) -> ControllerMemory {
        ControllerMemory { previous: self.previous, stats: self.stats.clone() }
    }

    /// Puts back a [`WholeBodyController::memory`]: the ticks since it was taken are undone.
    pub fn restore_memory(&mut self, memory: ControllerMemory) {
        (self.previous, self.stats) = (memory.previous, memory.stats);
    }

    /// Velocities that drive the TCP towards `goal` from configuration `q`.
    pub fn tick_to_goal(
        &mut self,
        q: &JointVector,
        goal: &Isometry3<f64>,
        collisions: &[CollisionPoint],
    ) -> ControlOutput {
        let start = Instant::now();
        let state = self.kinematics.state(q);
        let servo = self.config.servo.servo(&state.ee, goal);
        self.solve(q, &state, servo, collisions, start)
    }

    /// Velocities that make the TCP follow the world-frame `twist` from configuration `q`.
    pub fn tick_twist(&mut self, q: &JointVector, twist: &Twist, collisions: &[CollisionPoint]) -> ControlOutput {
        let start = Instant::now();
        let state = self.kinematics.state(q);
        let servo = ServoOutput {
            twist: *twist,
            position_error: 0.0,
            angle_error: 0.0,
            spatial_error: twist.fixed_rows::<3>(0).abs().sum(),
            arrived: false,
        };
        self.solve(q, &state, servo, collisions, start)
    }

    /// The cost terms at `q` for spatial error `e`.
    pub fn cost_terms(&self, q: &JointVector, state: &KinematicState, spatial_error: f64) -> CostTerms {
        let config = &self.config;
        let mut velocity_weights = JointVector::from_element(config.arm_weight);
        let base = config.base_weight.at(spatial_error);
        velocity_weights.fixed_rows_mut::<3>(0).fill(base);
        let mut linear = JointVector::zeros();
        let needs_hessian = config.manipulability_gain > 0.0
            || matches!(config.icn, Some(IcnPreference { gradient: IcnGradient::Analytic, .. }));
        let hessian = needs_hessian.then(|| state.hessian());
        if let Some(h) = &hessian
            && config.manipulability_gain > 0.0
        {
            let gradient = yoshikawa_gradient(state, h);
            for i in 0..7 {
                linear[ARM_START + i] -= config.manipulability_gain * gradient[i];
            }
        }
        if config.heading_gain > 0.0 {
            // turn the base towards the TCP: -k atan2(y, x) of the TCP in the base frame
            let offset = state.ee.translation.vector - Vector3::new(q[0], q[1], 0.0);
            let (s, c) = q[2].sin_cos();
            let (x, y) = (c * offset.x + s * offset.y, -s * offset.x + c * offset.y);
            linear[2] -= config.heading_gain * y.atan2(x);
        }
        if let Some(preference) = &config.icn {
            let gradient = match (preference.gradient, &hessian) {
                (IcnGradient::Analytic, Some(h)) => icn_gradient_analytic(state, h),
                (IcnGradient::Analytic, None) => icn_gradient_analytic(state, &state.hessian()),
                (IcnGradient::FiniteDifference { delta }, _) => icn_gradient_fd(&self.kinematics, q, delta),
            };
            linear -= gradient * preference.gain;
        }
        if let Some(posture) = &config.posture {
            // half of cost |v - g (r - q)|^2 (as the task term is half of w |J v - nu|^2):
            // cost to the arm's velocity weights, -cost g (r - q) to the linear term
            for i in 0..7 {
                velocity_weights[ARM_START + i] += posture.cost;
                linear[ARM_START + i] -= posture.cost * posture.gain * (posture.reference[i] - q[ARM_START + i]);
            }
        }
        CostTerms { velocity_weights, task_weight: config.task_weight.at(spatial_error), linear }
    }

    fn solve(
        &mut self,
        q: &JointVector,
        state: &KinematicState,
        servo: ServoOutput,
        collisions: &[CollisionPoint],
        start: Instant,
    ) -> ControlOutput {
        let cost = self.cost_terms(q, state, servo.spatial_error);
        let limits = constraints::build(&self.config.constraints, q, collisions);
        let acceleration = self.config.constraints.acceleration.clone();
        // the bounded QP, then (if infeasible) the documented relaxations in order
        let attempts: &[(Option<f64>, Relaxation)] = match &acceleration {
            Some(a) => &[
                (Some(1.0), Relaxation::None),
                (Some(a.relax_factor), Relaxation::Widened),
                (None, Relaxation::Dropped),
            ],
            None => &[(None, Relaxation::None)],
        };
        let mut build_seconds = None;
        let mut solve_seconds = 0.0;
        let mut outcome = None;
        let mut status = SolveStatus::Infeasible;
        for &(scale, relaxation) in attempts {
            let mut bounded = limits.clone();
            if let (Some(scale), Some(a)) = (scale, &acceleration) {
                AccelerationLimits::bound(
                    &self.previous,
                    &a.step(self.period, scale),
                    &mut bounded.lower,
                    &mut bounded.upper,
                );
            }
            let problem = self.config.formulation.build(&state.jacobian, &servo.twist, &cost, &bounded);
            let built = Instant::now();
            build_seconds.get_or_insert((built - start).as_secs_f64());
            let solution = self.solver.solve(&problem);
            solve_seconds += built.elapsed().as_secs_f64();
            status = solution.status;
            if status.is_solved() {
                let qdot = JointVector::from_column_slice(&solution.x.as_slice()[..DOF]);
                if qdot.iter().all(|v| v.is_finite()) {
                    outcome = Some((qdot, relaxation));
                    break;
                }
                status = SolveStatus::NumericalError("solver returned a non-finite velocity".into());
            }
        }
        let (qdot, relaxation) = outcome.unwrap_or_else(|| match &acceleration {
            Some(a) => (AccelerationLimits::brake(&self.previous, &a.step(self.period, 1.0)), Relaxation::Braking),
            None => (JointVector::zeros(), Relaxation::None),
        });
        self.previous = qdot;
        let output = ControlOutput {
            qdot,
            status,
            relaxation,
            servo,
            icn: icn(&state.jacobian),
            build_seconds: build_seconds.unwrap_or(0.0),
            solve_seconds,
        };
        self.stats.record(&output);
        output
    }
}

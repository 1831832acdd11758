//! `Physics`: the compiled model and its state, with named accessors for the robot, the
//! objects and the scene.

use mujoco_rs::prelude::*;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion};

use crate::error::{EnvError, Result};
use crate::robot::RobotIndex;
use crate::scene_index::SceneIndex;
use m4d_controllers::panda::FINGER_TRAVEL;

/// The MuJoCo state type used throughout: the data owns its model.
pub type SimData = MjData<Box<MjModel>>;

/// A pose in the world frame: position and unit quaternion (w, x, y, z).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Pose {
    /// Position (m).
    pub pos: [f64; 3],
    /// Orientation as a unit quaternion (w, x, y, z).
    pub quat: [f64; 4],
}

impl Pose {
    /// Position followed by quaternion, the layout of the `ee_pose` observation.
    pub fn to_array(&self) -> [f64; 7] {
        let [x, y, z] = self.pos;
        let [w, qx, qy, qz] = self.quat;
        [x, y, z, w, qx, qy, qz]
    }
}

/// A contact between two geoms, by name.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ContactPair {
    /// First geom.
    pub geom1: String,
    /// Second geom.
    pub geom2: String,
}

/// How far past its range an arm joint may be before the state counts as diverged (rad): joint
/// limits are soft constraints, penetrated by hundredths of a radian in normal use.
const ABSURD_JOINT_EXCESS: f64 = 0.5;
/// The fastest an arm joint may turn before the state counts as diverged (rad/s): ten times
/// the Panda's fastest joint.
const ABSURD_JOINT_SPEED: f64 = 26.1;
/// How far from the origin the base may be (m): the floor plane is 30 m either way.
const ABSURD_BASE_DISTANCE: f64 = 30.0;

/// A copy of the full simulation state, for snapshots and exact restores.
#[derive(Debug, Clone, PartialEq)]
pub struct PhysicsState {
    values: Box<[f64]>,
    /// MuJoCo's warning counts (`lastinfo`, `number` per warning type), which
    /// [`Physics::divergence`] reads: a restore takes them back too.
    warnings: Box<[(i32, i32)]>,
}

impl PhysicsState {
    /// The values in MuJoCo's order for `mjSTATE_INTEGRATION` (`mj_getState`), which
    /// `mj_setState` with the same flag restores.
    pub fn values(&self) -> &[f64] {
        &self.values
    }
}

/// MuJoCo warnings that mean the simulation has diverged.
const DIVERGENCE_WARNINGS: [(MjtWarning, &str); 3] = [
    (MjtWarning::mjWARN_BADQACC, "bad acceleration (qacc not finite or too large)"),
    (MjtWarning::mjWARN_BADQVEL, "bad velocity (qvel not finite or too large)"),
    (MjtWarning::mjWARN_BADQPOS, "bad position (qpos not finite or too large)"),
];

/// Geom group that renderers hide (MuJoCo's default visual options show groups 0 to 2).
pub const HIDDEN_GEOM_GROUP: i32 = 5;

/// The simulation of one scene.
pub struct Physics {
    data: SimData,
    robot: RobotIndex,
    scene: SceneIndex,
    source_name: String,
    /// The geom groups as authored, restored when a hidden body is shown again.
    authored_geom_groups: Vec<i32>,
    /// The MuJoCo fatal error of the last step or forward pass, until the next reset.
    fatal: Option<String>,
}

impl std::fmt::Debug for Physics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Physics").field("source", &self.source_name).field("time", &self.data.time()).finish()
    }
}

impl Physics {
    /// Wraps a compiled model; fails if the model lacks a robot element.
    pub fn new(model: MjModel, source_name: &str) -> Result<Self> {
        let robot = RobotIndex::new(&model, source_name)?;
        let authored_geom_groups = model.geom_group().to_vec();
        let mut physics = Self {
            data: MjData::new(Box::new(model)),
            robot,
            // resolved below, after the forward pass that places the static table tops
            scene: SceneIndex::default(),
            source_name: source_name.to_owned(),
            authored_geom_groups,
            fatal: None,
        };
        physics.forward();
        if let Some(message) = physics.fatal.take() {
            return Err(EnvError::MjcfInvalid { source_name: source_name.to_owned(), message });
        }
        physics.scene = SceneIndex::new(&physics.data, source_name)?;
        Ok(physics)
    }

    /// The model.
    pub fn model(&self) -> &MjModel {
        self.data.model()
    }

    /// The MuJoCo state.
    pub fn data(&self) -> &SimData {
        &self.data
    }

    /// The MuJoCo state, mutable (for tasks, tests and renderers).
    pub fn data_mut(&mut self) -> &mut SimData {
        &mut self.data
    }

    /// Ids of the scene's elements that tasks and agents read.
    pub fn scene(&self) -> &SceneIndex {
        &self.scene
    }

    /// Indices of the robot's elements.
    pub fn robot(&self) -> &RobotIndex {
        &self.robot
    }

    /// Name of the model source, for messages.
    pub fn source_name(&self) -> &str {
        &self.source_name
    }

    /// Simulation time (s).
    pub fn time(&self) -> f64 {
        self.data.time()
    }

    /// Physics time step (s).
    pub fn timestep(&self) -> f64 {
        self.model().opt().timestep
    }

    /// Sets the physics time step (s).
    pub fn set_timestep(&mut self, dt: f64) {
        self.data.model_opt_mut().timestep = dt;
    }

    /// Resets to the model's default state (zero time, zero controls, warnings and errors
    /// cleared).
    pub fn reset(&mut self) {
        self.data.reset();
        self.fatal = None;
    }

    /// Records a MuJoCo fatal error of a call that was cut short; [`Physics::divergence`]
    /// reports it and further steps do nothing until [`Physics::reset`].
    fn record_fatal(&mut self, error: EnvError) {
        // SAFETY: the unwound call left MuJoCo's stack pointers where it was cut off;
        // `mj_resetData` clears them to these values, and nothing on the stack is in use
        // between calls.
        unsafe {
            let data = self.data.ffi_mut();
            data.pstack = 0;
            data.pbase = 0;
        }
        self.fatal.get_or_insert_with(|| error.to_string());
    }

    /// Runs a guarded MuJoCo call on the model and data, recording its error; nothing runs
    /// after an error until the next reset.
    fn run_guarded(
        &mut self,
        call: impl FnOnce(&mujoco_rs::mujoco_c::mjModel, &mut mujoco_rs::mujoco_c::mjData) -> Result<()>,
    ) {
        if self.fatal.is_some() {
            return;
        }
        let model: *const mujoco_rs::mujoco_c::mjModel = self.data.model().ffi();
        // SAFETY: the model lives in its own allocation, apart from the data, for as long as
        // the data; neither is otherwise borrowed during the call.
        let outcome = unsafe { call(&*model, self.data.ffi_mut()) };
        if let Err(error) = outcome {
            self.record_fatal(error);
        }
    }

    /// Advances `n` physics steps (none after a MuJoCo error, until the next reset).
    pub fn step(&mut self, n: usize) {
        self.run_guarded(|model, data| crate::mujoco_errors::step(model, data, n));
    }

    /// Recomputes every derived quantity (poses, contacts) for the current state.
    pub fn forward(&mut self) {
        self.run_guarded(crate::mujoco_errors::forward);
    }

    /// Base pose in the world: x, y (m) and yaw (rad).
    pub fn base_pose(&self) -> [f64; 3] {
        let q = self.data.qpos();
        self.robot.base.map(|j| q[j.qpos])
    }

    /// Places the base at x, y, yaw and zeroes its velocity.
    pub fn set_base_pose(&mut self, pose: [f64; 3]) {
        let base = self.robot.base;
        for (joint, value) in base.iter().zip(pose) {
            self.data.qpos_mut()[joint.qpos] = value;
            self.data.qvel_mut()[joint.dof] = 0.0;
        }
    }

    /// Whole-body coordinates `[x, y, yaw, q1..q7]` as the controllers see them.
    pub fn whole_body_q(&self) -> m4d_controllers::JointVector {
        let (base, arm) = (self.base_pose(), self.arm_qpos());
        m4d_controllers::JointVector::from_iterator(base.into_iter().chain(arm))
    }

    /// Arm joint positions (rad).
    pub fn arm_qpos(&self) -> [f64; 7] {
        let q = self.data.qpos();
        self.robot.arm.map(|j| q[j.qpos])
    }

    /// Sets the arm joints and the servos' position targets to `q`, at rest.
    pub fn set_arm_qpos(&mut self, q: [f64; 7]) {
        let (arm, arm_act) = (self.robot.arm, self.robot.arm_act);
        for i in 0..7 {
            self.data.qpos_mut()[arm[i].qpos] = q[i];
            self.data.qvel_mut()[arm[i].dof] = 0.0;
            if let Some(act) = arm_act[i].act {
                self.data.act_mut()[act] = q[i];
            }
        }
    }

    /// Gripper opening as a fraction: 0 closed, 1 fully open (0.08 m between the fingers).
    pub fn gripper_opening(&self) -> f64 {
        let q = self.data.qpos();
        let [left, right] = self.robot.fingers;
        (q[left.qpos] + q[right.qpos]) / (2.0 * FINGER_TRAVEL)
    }

    /// Sets both fingers and the gripper servo target to `opening` (fraction, 0 to 1).
    pub fn set_gripper_opening(&mut self, opening: f64) {
        let travel = opening.clamp(0.0, 1.0) * FINGER_TRAVEL;
        for finger in self.robot.fingers {
            self.data.qpos_mut()[finger.qpos] = travel;
            self.data.qvel_mut()[finger.dof] = 0.0;
        }
        let id = self.robot.gripper_act.id;
        self.data.ctrl_mut()[id] = travel;
    }

    /// Rear camera pan angle phi_cam (rad).
    pub fn cam_angle(&self) -> f64 {
        self.data.qpos()[self.robot.cam_pan.qpos]
    }

    /// Sets the rear camera pan angle and its servo target.
    pub fn set_cam_angle(&mut self, angle: f64) {
        let (joint, act) = (self.robot.cam_pan, self.robot.cam_pan_act);
        self.data.qpos_mut()[joint.qpos] = angle;
        self.data.qvel_mut()[joint.dof] = 0.0;
        if let Some(a) = act.act {
            self.data.act_mut()[a] = angle;
        }
    }

    /// Pose of a site in the world (valid after `forward` or a step).
    pub fn site_pose(&self, site: usize) -> Pose {
        let pos = self.data.site_xpos()[site];
        Pose { pos, quat: mat_to_quat(&self.data.site_xmat()[site]) }
    }

    /// The footprints of `body`'s geoms in the plane, (x0, y0, x1, y1) each (valid after
    /// `forward` or a step): half sizes for boxes, the radius both ways for round geoms,
    /// unrotated (for plots).
    pub fn body_footprints(&self, body: usize) -> Vec<[f64; 4]> {
        let model = self.model();
        (0..model.ffi().ngeom as usize)
            .filter(|&geom| model.geom_bodyid()[geom] as usize == body)
            .map(|geom| {
                let ([x, y, _], [sx, sy, _]) = (self.data.geom_xpos()[geom], model.geom_size()[geom]);
                let (hx, hy) = if model.geom_type()[geom] == MjtGeomBase::mjGEOM_BOX { (sx, sy) } else { (sx, sx) };
                [x - hx, y - hy, x + hx, y + hy]
            })
            .collect()
    }

    /// Position of a body's frame in the world (valid after `forward` or a step).
    pub fn body_position(&self, body: usize) -> [f64; 3] {
        self.data.xpos()[body]
    }

    /// Tool centre point pose in the world.
    pub fn ee_pose(&self) -> Pose {
        self.site_pose(self.robot.ee_site)
    }

    /// Id of a named element, or an error naming it.
    pub fn id_of(&self, kind: &'static str, obj: MjtObjBase, name: &str) -> Result<usize> {
        self.model().name_to_id(obj, name).ok_or_else(|| EnvError::MissingElement {
            source_name: self.source_name.clone(),
            kind,
            name: name.to_owned(),
        })
    }

    /// Pose of a body with a free joint named `joint`.
    pub fn free_body_pose(&self, joint: usize) -> Pose {
        let adr = self.model().jnt_qposadr()[joint] as usize;
        let q = &self.data.qpos()[adr..adr + 7];
        Pose { pos: [q[0], q[1], q[2]], quat: [q[3], q[4], q[5], q[6]] }
    }

    /// Places a body with a free joint at `pose`, at rest.
    pub fn set_free_body_pose(&mut self, joint: usize, pose: Pose) {
        let qadr = self.model().jnt_qposadr()[joint] as usize;
        let vadr = self.model().jnt_dofadr()[joint] as usize;
        self.data.qpos_mut()[qadr..qadr + 3].copy_from_slice(&pose.pos);
        self.data.qpos_mut()[qadr + 3..qadr + 7].copy_from_slice(&pose.quat);
        self.data.qvel_mut()[vadr..vadr + 6].fill(0.0);
    }

    /// Moves a mocap body.
    pub fn set_mocap_pose(&mut self, body: usize, pose: Pose) {
        let mocap = self.model().body_mocapid()[body];
        if mocap >= 0 {
            self.data.mocap_pos_mut()[mocap as usize] = pose.pos;
            self.data.mocap_quat_mut()[mocap as usize] = pose.quat;
        }
    }

    /// Shows or hides a body's geoms in renderings (collisions are unaffected). Bodies waiting
    /// off stage are hidden, which saves the rasteriser their triangles.
    pub fn set_body_visible(&mut self, body: usize, visible: bool) {
        let adr = self.model().body_geomadr()[body];
        let num = self.model().body_geomnum()[body].max(0) as usize;
        if adr < 0 {
            return;
        }
        let geoms = adr as usize..adr as usize + num;
        let groups: Vec<i32> =
            geoms.clone().map(|g| if visible { self.authored_geom_groups[g] } else { HIDDEN_GEOM_GROUP }).collect();
        // SAFETY: only the visibility group of existing geoms changes; no size, index or address
        // table of the model is touched, so the data stays consistent with it.
        let model = unsafe { self.data.model_mut() };
        model.geom_group_mut()[geoms].copy_from_slice(&groups);
    }

    /// Whether geom `geom` belongs to the robot.
    pub fn is_robot_geom(&self, geom: usize) -> bool {
        let body = self.model().geom_bodyid()[geom] as usize;
        self.model().body_rootid()[body] as usize == self.robot.base_body
    }

    /// Name of a geom, or `geom<id>` when it has none.
    pub fn geom_name(&self, geom: usize) -> String {
        self.model()
            .id_to_name(MjtObjBase::mjOBJ_GEOM, geom)
            .map(str::to_owned)
            .unwrap_or_else(|| format!("geom{geom}"))
    }

    /// Geom id pairs of the active contacts.
    pub fn contact_geoms(&self) -> Vec<(usize, usize)> {
        self.data.contact().iter().filter(|c| c.exclude == 0).map(|c| (c.geom1 as usize, c.geom2 as usize)).collect()
    }

    /// A description of the divergence, if the state is no longer usable: a NaN or infinite
    /// value, or a MuJoCo warning that it reset an unstable state.
    pub fn divergence(&self) -> Option<String> {
        if let Some(fatal) = &self.fatal {
            return Some(format!("physics failed: {fatal}"));
        }
        let warnings = self.data.warning();
        for (warning, what) in DIVERGENCE_WARNINGS {
            let stat = &warnings[warning as usize];
            if stat.number > 0 {
                return Some(format!(
                    "physics diverged: MuJoCo warning {what} (dof {}) at t = {:.3} s",
                    stat.lastinfo,
                    self.time()
                ));
            }
        }
        let bad = |values: &[f64]| values.iter().position(|v| !v.is_finite());
        if let Some(i) = bad(self.data.qpos()) {
            return Some(format!("physics diverged: qpos[{i}] is not finite at t = {:.3} s", self.time()));
        }
        if let Some(i) = bad(self.data.qvel()) {
            return Some(format!("physics diverged: qvel[{i}] is not finite at t = {:.3} s", self.time()));
        }
        // finite but absurd: an arm joint far outside its range or spinning faster than any
        // servo drives it, or the base flung off the floor plane
        let (qpos, qvel) = (self.data.qpos(), self.data.qvel());
        for (k, joint) in self.robot.arm.iter().enumerate() {
            let [lo, hi] = self.model().jnt_range()[joint.id];
            let (q, v) = (qpos[joint.qpos], qvel[joint.dof]);
            if q < lo - ABSURD_JOINT_EXCESS || q > hi + ABSURD_JOINT_EXCESS || v.abs() > ABSURD_JOINT_SPEED {
                return Some(format!(
                    "physics diverged: joint{} at {q:.3} rad, {v:.2} rad/s (range [{lo}, {hi}]) at t = {:.3} s",
                    k + 1,
                    self.time()
                ));
            }
        }
        let [x, y, _] = self.base_pose();
        if x.abs() > ABSURD_BASE_DISTANCE || y.abs() > ABSURD_BASE_DISTANCE {
            return Some(format!("physics diverged: the base is at ({x:.1}, {y:.1}) m at t = {:.3} s", self.time()));
        }
        None
    }

    /// The model in MuJoCo's binary format (MJB, `mj_saveModel`), with the visual profile and
    /// the geom visibility the env has applied: the scene as the env draws it, for MuJoCo's
    /// own tools.
    pub fn model_mjb(&self) -> Result<Vec<u8>> {
        let model = self.model();
        let mut bytes = vec![0; model.size()];
        model
            .save_to_buffer(&mut bytes)
            .map_err(|e| EnvError::Mujoco { what: "saving the model", message: e.to_string() })?;
        Ok(bytes)
    }

    /// Copies the full state (time, positions, velocities, activations, controls, mocap,
    /// solver warm start) and MuJoCo's warning counts.
    pub fn snapshot(&self) -> PhysicsState {
        PhysicsState {
            values: self.data.state(MjtState::mjSTATE_INTEGRATION as u32),
            warnings: self.data.warning().iter().map(|w| (w.lastinfo, w.number)).collect(),
        }
    }

    /// Restores a state taken with [`Physics::snapshot`] and recomputes derived quantities.
    pub fn restore(&mut self, state: &PhysicsState) -> Result<()> {
        self.data
            .set_state(&state.values, MjtState::mjSTATE_INTEGRATION as u32)
            .map_err(|e| EnvError::Restore { reason: e.to_string() })?;
        // SAFETY: plain integer fields of mjData's fixed-size warning array, written between
        // MuJoCo calls; the snapshot holds one entry per warning type (mjNWARNING).
        let warnings = unsafe { &mut self.data.ffi_mut().warning };
        for (stat, &(lastinfo, number)) in warnings.iter_mut().zip(state.warnings.iter()) {
            (stat.lastinfo, stat.number) = (lastinfo, number);
        }
        // a restored state replaces whatever a MuJoCo error left behind
        self.fatal = None;
        self.forward();
        match &self.fatal {
            Some(fatal) => Err(EnvError::Restore { reason: fatal.clone() }),
            None => Ok(()),
        }
    }
}

impl Pose {
    /// The pose as an isometry.
    pub fn to_isometry(&self) -> nalgebra::Isometry3<f64> {
        let [w, x, y, z] = self.quat;
        nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::new(self.pos[0], self.pos[1], self.pos[2]),
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z)),
        )
    }

    /// The pose of an isometry (quaternion with w >= 0).
    pub fn from_isometry(iso: &nalgebra::Isometry3<f64>) -> Self {
        let q = iso.rotation;
        let sign = if q.w < 0.0 { -1.0 } else { 1.0 };
        let t = iso.translation.vector;
        Pose { pos: [t.x, t.y, t.z], quat: [sign * q.w, sign * q.i, sign * q.j, sign * q.k] }
    }
}

/// Row-major 3x3 rotation matrix to unit quaternion (w, x, y, z) with w >= 0.
pub fn mat_to_quat(m: &[f64; 9]) -> [f64; 4] {
    let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_row_slice(m));
    let q = UnitQuaternion::from_rotation_matrix(&rotation);
    let sign = if q.w < 0.0 { -1.0 } else { 1.0 };
    [sign * q.w, sign * q.i, sign * q.j, sign * q.k]
}

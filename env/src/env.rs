//! `Env`: reset and step a scene with the DARKO robot, gym style.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use m4d_controllers::{ControlOutput, JointVector, WholeBodyController, darko, panda};

use crate::action::{Action, EeGoalAction, JointVelocityAction};
use crate::collision::CollisionRules;
use crate::config::EnvConfig;
use crate::error::{EnvError, Result};
use crate::lidar;
use crate::observation::{ControllerInfo, Info, Observation, Step};
use crate::physics::Physics;
use crate::proximity::ProximityWatch;
use crate::render::{CameraImage, GlBackend, Renderer};
use crate::scene_start::{self, SceneStart};
use crate::task;

/// Progress of the current episode.
#[derive(Debug, Clone, Default)]
struct Episode {
    step: usize,
    collided: bool,
    ended: bool,
}

/// A simulated scene with the robot, stepped at the env rate with validated actions.
pub struct Env {
    config: EnvConfig,
    physics: Physics,
    start: SceneStart,
    collision_rules: CollisionRules,
    physics_steps_per_tick: usize,
    ticks_per_step: usize,
    renderer: Option<Renderer>,
    /// The renderer of [`Env::render_view`], made on first use, with its camera's name.
    view_renderer: Option<(String, Renderer)>,
    controller: WholeBodyController,
    proximity: Option<ProximityWatch>,
    episode: Option<Episode>,
    joint_command: JointVelocityAction,
}

/// Gain of the camera pan servo that turns an `ee_goal` pan angle into a rate (1/s).
const CAM_PAN_GAIN: f64 = 4.0;

impl std::fmt::Debug for Env {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Env")
            .field("scene", &self.config.scene)
            .field("physics", &self.physics)
            .field("renderer", &self.renderer)
            .finish()
    }
}

impl Env {
    /// Loads the scene, applies the visual profile and, if rendering, opens the GL context.
    pub fn new(config: EnvConfig) -> Result<Self> {
        let (physics_steps_per_tick, ticks_per_step) = config.substeps()?;
        let source = config.model_source();
        let mut model = source.load()?;
        config.profile.apply(&mut model);
        let mut physics = Physics::new(model, &source.display_name())?;
        physics.set_timestep(config.physics_dt);
        let cameras = config
            .cameras
            .iter()
            .map(|name| physics.robot().camera(name).map(|id| (name.clone(), id)))
            .collect::<Result<Vec<_>>>()?;
        let renderer = if config.render {
            let backend = match config.gl_backend {
                Some(backend) => backend,
                None => GlBackend::from_env()?,
            };
            Some(Renderer::new(
                physics.model(),
                backend,
                &cameras,
                config.image_width,
                config.image_height,
                config.depth,
            )?)
        } else {
            None
        };
        let mut controller = WholeBodyController::new(config.controller.clone())?;
        controller.set_period(config.control_dt)?;
        let proximity = config.collision_dampers.then(|| ProximityWatch::new(&physics));
        let collision_rules = match config.task {
            Some(task) => CollisionRules {
                allowed_targets: task.allowed_targets(config.object),
                ..CollisionRules::scene_default()
            },
            None => CollisionRules::scene_default(),
        };
        Ok(Self {
            controller,
            proximity,
            start: SceneStart::of(config.effective_scene()),
            collision_rules,
            config,
            physics,
            physics_steps_per_tick,
            ticks_per_step,
            renderer,
            view_renderer: None,
            episode: None,
            joint_command: JointVelocityAction::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// The simulation.
    pub fn physics(&self) -> &Physics {
        &self.physics
    }

    /// The simulation, mutable: changes take effect on the next step or observation.
    pub fn physics_mut(&mut self) -> &mut Physics {
        &mut self.physics
    }

    /// Physics steps per env step.
    pub fn physics_steps_per_env_step(&self) -> usize {
        self.physics_steps_per_tick * self.ticks_per_step
    }

    /// The renderer's backend, when rendering.
    pub fn gl_backend(&self) -> Option<GlBackend> {
        self.renderer.as_ref().map(Renderer::backend)
    }

    /// Starts an episode from the start state that `seed` draws.
    pub fn reset(&mut self, seed: u64) -> Result<(Observation, Info)> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        match self.config.task {
            Some(task) => task::reset(
                task,
                &mut self.physics,
                self.config.object,
                &self.config.reset_noise,
                self.config.placement,
                &mut rng,
            )?,
            None => scene_start::randomize(&mut self.physics, &self.config, &self.start, &mut rng)?,
        }
        self.episode = Some(Episode::default());
        // the robot starts at rest: the controller's first command ramps up from zero
        self.controller.reset_motion(JointVector::zeros());
        let obs = self.observe()?;
        let phase = match self.config.task {
            Some(task) => Some(task.status(&self.physics, self.config.object)?.phase.name().to_owned()),
            None => None,
        };
        let info = Info { time: self.physics.time(), phase, ..Info::default() };
        Ok((obs, info))
    }

    /// Advances one env step. A malformed action is rejected before anything changes; an
    /// out-of-range one is clipped and reported in `info.action_clipped`.
    pub fn step(&mut self, action: &Action) -> Result<Step> {
        self.check_episode_under_way()?;
        if action.mode() != self.config.action_mode {
            return Err(EnvError::ActionModeMismatch {
                sent: action.mode().name(),
                expects: self.config.action_mode.name(),
            });
        }
        action.check()?;
        let (action, action_clipped) = action.clipped();

        let mut collision_pairs = Vec::new();
        let mut truncation = None;
        let mut controller_info: Option<ControllerInfo> = None;
        let mut command_sum = JointVelocityAction::default();
        let mut ticks = 0;
        for _ in 0..self.ticks_per_step {
            let command = match &action {
                Action::JointVelocity(command) => {
                    self.apply_joint_velocity(command);
                    *command
                }
                Action::EeGoal(goal) => {
                    let (out, command) = self.goal_tick(goal);
                    record_tick(controller_info.get_or_insert_with(ControllerInfo::default), &out);
                    command
                }
                Action::EeTwist(command) => {
                    let q = self.physics.whole_body_q();
                    let near = self.nearby_obstacles();
                    let out = self.controller.tick_twist(&q, &m4d_controllers::Twist::from(command.twist), &near);
                    self.apply_whole_body(&out.qdot, command.gripper, command.cam_pan);
                    record_tick(controller_info.get_or_insert_with(ControllerInfo::default), &out);
                    self.as_joint_command(&out.qdot, command.gripper, command.cam_pan)
                }
            };
            add_command(&mut command_sum, &command);
            ticks += 1;
            self.physics.step(self.physics_steps_per_tick);
            if let Some(reason) = self.physics.divergence() {
                truncation = Some(reason);
                break;
            }
            for pair in self.collision_rules.collisions(&self.physics) {
                if !collision_pairs.contains(&pair) {
                    collision_pairs.push(pair);
                }
            }
        }
        self.physics.forward();
        self.joint_command = scale_command(&command_sum, 1.0 / ticks.max(1) as f64);

        let episode = self.episode.as_mut().expect("checked above");
        episode.step += 1;
        let collision = !collision_pairs.is_empty();
        episode.collided |= collision;
        let status = match (self.config.task, &truncation) {
            (Some(task), None) => Some(task.status(&self.physics, self.config.object)?),
            _ => None,
        };
        let success = status.as_ref().is_some_and(|s| s.success);
        let limit = self.config.episode_steps();
        if truncation.is_none() && !success && episode.step >= limit {
            truncation = Some(format!("time limit of {limit} steps"));
        }
        let truncated = truncation.is_some();
        episode.ended = truncated || success;
        let info = Info {
            step: episode.step,
            time: self.physics.time(),
            success,
            collision,
            collided: episode.collided,
            collision_pairs,
            phase: status.map(|s| s.phase.name().to_owned()),
            action_clipped,
            truncation,
            controller: controller_info,
        };
        let obs = self.observe()?;
        let reward = if success { 1.0 } else { 0.0 };
        Ok(Step { obs, reward, terminated: success, truncated, info })
    }

    /// Renders the configured cameras from the current state (an error when rendering is off).
    pub fn render(&mut self) -> Result<Vec<CameraImage>> {
        match &mut self.renderer {
            Some(renderer) => renderer.render(self.physics.data_mut()),
            None => Err(EnvError::RenderingOff),
        }
    }

    /// Renders `camera` (any camera of the model, such as the scenes' third-person `agentview`)
    /// at `width` x `height` from the current state, apart from the observation's cameras and
    /// whether or not the env renders those: for videos. Its renderer (and GL context) is made
    /// on first use and kept while the camera and size stay the same.
    pub fn render_view(&mut self, camera: &str, width: usize, height: usize) -> Result<CameraImage> {
        let fits = |(name, r): &(String, Renderer)| name == camera && r.size() == (width, height);
        if !self.view_renderer.as_ref().is_some_and(fits) {
            let id = self.physics.robot().camera(camera)?;
            let backend = match (self.config.gl_backend, self.gl_backend()) {
                (Some(backend), _) | (None, Some(backend)) => backend,
                (None, None) => GlBackend::from_env()?,
            };
            self.view_renderer = None;
            let renderer =
                Renderer::new(self.physics.model(), backend, &[(camera.to_owned(), id)], width, height, false)?;
            self.view_renderer = Some((camera.to_owned(), renderer));
        }
        let (_, renderer) = self.view_renderer.as_mut().expect("made above");
        let mut images = renderer.render(self.physics.data_mut())?;
        Ok(images.pop().expect("one camera"))
    }

    /// The observation of the current state.
    pub fn observe(&mut self) -> Result<Observation> {
        let images = match &mut self.renderer {
            Some(renderer) if self.config.observe_images => renderer.render(self.physics.data_mut())?,
            _ => Vec::new(),
        };
        let lidar = self.config.lidar.then(|| lidar::scan(&mut self.physics, self.config.lidar_beams));
        Ok(Observation { images, lidar, ..Observation::proprioceptive(&self.physics) })
    }

    /// Collision damper points of the base near obstacles (none when the dampers are off).
    fn nearby_obstacles(&mut self) -> Vec<m4d_controllers::constraints::CollisionPoint> {
        let influence = self.controller.config().constraints.collision_damper.influence;
        match &self.proximity {
            Some(watch) => watch.points(&mut self.physics, influence),
            None => Vec::new(),
        }
    }

    /// The joint-level command that `goal` would make over the next step from the current
    /// state, averaged over its control ticks as [`Env::last_joint_command`] reports a step's:
    /// the step is simulated and then undone (physics and controller as they were), so the
    /// episode goes on as if it had not been asked. It is what a demonstrator aiming at `goal`
    /// would have done where another action is executed instead: the `joint_velocity` label of
    /// noise-injected and DAgger episodes.
    pub fn joint_command_towards(&mut self, goal: &EeGoalAction) -> Result<JointVelocityAction> {
        self.check_episode_under_way()?;
        let action = Action::EeGoal(*goal);
        action.check()?;
        let goal = match action.clipped() {
            (Action::EeGoal(goal), _) => goal,
            _ => unreachable!("clipping keeps the action's mode"),
        };
        let (physics, memory) = (self.physics.snapshot(), self.controller.memory());
        let mut command_sum = JointVelocityAction::default();
        let mut ticks = 0;
        for _ in 0..self.ticks_per_step {
            add_command(&mut command_sum, &self.goal_tick(&goal).1);
            ticks += 1;
            self.physics.step(self.physics_steps_per_tick);
            if self.physics.divergence().is_some() {
                break;
            }
        }
        self.physics.restore(&physics)?;
        self.controller.restore_memory(memory);
        Ok(scale_command(&command_sum, 1.0 / ticks as f64))
    }

    /// An error unless an episode has been reset and has not ended.
    fn check_episode_under_way(&self) -> Result<()> {
        match &self.episode {
            None => Err(EnvError::StepBeforeReset),
            Some(e) if e.ended => Err(EnvError::EpisodeEnded),
            Some(_) => Ok(()),
        }
    }

    /// One control tick towards `goal`: the controller's output, written into the actuators,
    /// and the command in joint-level form.
    fn goal_tick(&mut self, goal: &EeGoalAction) -> (ControlOutput, JointVelocityAction) {
        let q = self.physics.whole_body_q();
        let near = self.nearby_obstacles();
        let out = self.controller.tick_to_goal(&q, &goal.pose.to_isometry(), &near);
        let pan_rate = (CAM_PAN_GAIN * (goal.cam_pan - self.physics.cam_angle()))
            .clamp(-darko::CAM_PAN_VEL_MAX, darko::CAM_PAN_VEL_MAX);
        self.apply_whole_body(&out.qdot, goal.gripper, pan_rate);
        let command = self.as_joint_command(&out.qdot, goal.gripper, pan_rate);
        (out, command)
    }

    /// The joint-level command of the last step, averaged over its control ticks: the
    /// `joint_velocity` form of whatever action was sent (base twist in the base frame).
    pub fn last_joint_command(&self) -> JointVelocityAction {
        self.joint_command
    }

    /// A whole-body command as a joint-level action at the current heading.
    fn as_joint_command(&self, qdot: &JointVector, gripper: f64, cam_pan_rate: f64) -> JointVelocityAction {
        let (s, c) = self.physics.base_pose()[2].sin_cos();
        JointVelocityAction {
            base: [c * qdot[0] + s * qdot[1], -s * qdot[0] + c * qdot[1], qdot[2]],
            arm: std::array::from_fn(|i| qdot[3 + i]),
            gripper,
            cam_pan: cam_pan_rate,
        }
    }

    /// The whole-body controller that executes `ee_goal` and `ee_twist` actions.
    pub fn controller(&self) -> &WholeBodyController {
        &self.controller
    }

    /// Writes a whole-body command (world-frame base velocities and arm joint velocities) into
    /// the actuators.
    fn apply_whole_body(&mut self, qdot: &JointVector, gripper: f64, cam_pan_rate: f64) {
        let robot = self.physics.robot();
        let (base_act, arm_act, gripper_act, cam_pan) =
            (robot.base_act, robot.arm_act, robot.gripper_act.id, robot.cam_pan_act.id);
        let ctrl = self.physics.data_mut().ctrl_mut();
        for (k, act) in base_act.iter().enumerate() {
            ctrl[act.id] = qdot[k];
        }
        for (i, act) in arm_act.iter().enumerate() {
            ctrl[act.id] = qdot[3 + i];
        }
        ctrl[gripper_act] = gripper * panda::FINGER_TRAVEL;
        ctrl[cam_pan] = cam_pan_rate;
    }

    /// Writes a joint-level command into the actuators; the base twist is turned from the base
    /// frame into world-frame slide velocities at the current heading.
    fn apply_joint_velocity(&mut self, command: &JointVelocityAction) {
        let robot = self.physics.robot();
        let (base_act, arm_act, gripper, cam_pan) =
            (robot.base_act, robot.arm_act, robot.gripper_act.id, robot.cam_pan_act.id);
        let yaw = self.physics.base_pose()[2];
        let (s, c) = yaw.sin_cos();
        let [vx, vy, wz] = command.base;
        let ctrl = self.physics.data_mut().ctrl_mut();
        ctrl[base_act[0].id] = c * vx - s * vy;
        ctrl[base_act[1].id] = s * vx + c * vy;
        ctrl[base_act[2].id] = wz;
        for (act, qd) in arm_act.iter().zip(command.arm) {
            ctrl[act.id] = qd;
        }
        ctrl[gripper] = command.gripper * panda::FINGER_TRAVEL;
        ctrl[cam_pan] = command.cam_pan;
    }
}

/// Adds one control tick to the step's controller account.
fn record_tick(info: &mut ControllerInfo, out: &ControlOutput) {
    info.solves.record(out);
    if !out.status.is_solved() {
        info.last_failure = Some(format!("{:?}", out.status));
    }
    info.position_error = out.servo.position_error;
    info.angle_error = out.servo.angle_error;
    info.arrived = out.servo.arrived;
    info.icn = out.icn;
}

/// Adds `command` to a running sum of commands.
fn add_command(sum: &mut JointVelocityAction, command: &JointVelocityAction) {
    for (a, b) in sum.base.iter_mut().zip(command.base) {
        *a += b;
    }
    for (a, b) in sum.arm.iter_mut().zip(command.arm) {
        *a += b;
    }
    sum.gripper += command.gripper;
    sum.cam_pan += command.cam_pan;
}

/// A command scaled by `factor`.
fn scale_command(command: &JointVelocityAction, factor: f64) -> JointVelocityAction {
    JointVelocityAction {
        base: command.base.map(|v| v * factor),
        arm: command.arm.map(|v| v * factor),
        gripper: command.gripper * factor,
        cam_pan: command.cam_pan * factor,
    }
}

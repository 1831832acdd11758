//! Arm motion of the decoupled planner, with the base held still: inverse kinematics on the
//! analytic model, a collision checker on a scratch copy of the simulation, and RRT-Connect
//! in joint space (the `rrt` crate), shortcut and densified into waypoints.

use std::cell::RefCell;

use m4d_controllers::kinematics::{ARM_START, DarkoKinematics, JointVector, Kinematics};
use m4d_controllers::panda;
use mujoco_rs::prelude::{MjData, MjModel, MjtObjBase};
use nalgebra::{Isometry3, SMatrix, SVector, Vector6};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use m4d_env::physics::Physics;

/// An arm configuration.
pub type ArmQ = [f64; 7];

/// Joint-space step between collision checks and of the RRT's extensions (rad).
const EXTEND: f64 = 0.08;
/// RRT-Connect sampling budget.
const MAX_TRIES: usize = 4000;
/// Margin kept from the joint limits by IK and sampling (rad).
const LIMIT_MARGIN: f64 = 0.05;

/// Solves the TCP pose `goal` for the arm with the base at `base` (x, y, yaw) by damped least
/// squares from `start`; None if it does not converge within 2 mm and 0.02 rad.
pub fn inverse_kinematics(base: [f64; 3], start: &ArmQ, goal: &Isometry3<f64>) -> Option<ArmQ> {
    let kinematics = DarkoKinematics::default();
    let mut q = JointVector::zeros();
    q[0] = base[0];
    q[1] = base[1];
    q[2] = base[2];
    for i in 0..7 {
        q[ARM_START + i] = start[i];
    }
    for _ in 0..300 {
        let state = kinematics.state(&q);
        let dp = goal.translation.vector - state.ee.translation.vector;
        let dr = (goal.rotation * state.ee.rotation.inverse()).scaled_axis();
        if dp.norm() < 0.002 && dr.norm() < 0.02 {
            return Some(std::array::from_fn(|i| q[ARM_START + i]));
        }
        let error = Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z);
        let jacobian: SMatrix<f64, 6, 7> = state.jacobian.fixed_columns::<7>(ARM_START).into_owned();
        let damping = 0.05f64.powi(2);
        let jjt = jacobian * jacobian.transpose() + SMatrix::<f64, 6, 6>::identity() * damping;
        let step: SVector<f64, 7> = jacobian.transpose() * jjt.try_inverse()? * error;
        let scale = (0.3 / step.amax()).min(1.0);
        for i in 0..7 {
            let lo = panda::Q_MIN[i] + LIMIT_MARGIN;
            let hi = panda::Q_MAX[i] - LIMIT_MARGIN;
            q[ARM_START + i] = (q[ARM_START + i] + scale * step[i]).clamp(lo, hi);
        }
    }
    None
}

/// Checks arm configurations for contacts between the robot and the scene on a scratch copy
/// of the current state (the base, the scene and every object stay where they are).
pub struct CollisionChecker<'a> {
    data: RefCell<MjData<&'a MjModel>>,
    arm_qpos: [usize; 7],
    robot_root: usize,
    /// Bodies whose contacts with the robot are allowed (the held or target object, the door).
    allowed_bodies: Vec<usize>,
}

impl<'a> CollisionChecker<'a> {
    /// A checker over the current state of `physics`; contacts with `allowed` bodies are
    /// ignored.
    pub fn new(physics: &'a Physics, allowed: &[&str]) -> Self {
        let model = physics.model();
        let mut data = MjData::new(model);
        data.qpos_mut().copy_from_slice(physics.data().qpos());
        data.mocap_pos_mut().copy_from_slice(physics.data().mocap_pos());
        data.mocap_quat_mut().copy_from_slice(physics.data().mocap_quat());
        let allowed_bodies = allowed.iter().filter_map(|n| model.name_to_id(MjtObjBase::mjOBJ_BODY, n)).collect();
        Self {
            data: RefCell::new(data),
            arm_qpos: physics.robot().arm.map(|j| j.qpos),
            robot_root: physics.robot().base_body,
            allowed_bodies,
        }
    }

    /// Whether configuration `q` touches nothing it should not.
    pub fn is_free(&self, q: &[f64]) -> bool {
        let mut data = self.data.borrow_mut();
        for (i, &adr) in self.arm_qpos.iter().enumerate() {
            data.qpos_mut()[adr] = q[i];
        }
        data.kinematics();
        data.collision();
        let model = data.model();
        let root = |g: i32| model.body_rootid()[model.geom_bodyid()[g as usize] as usize] as usize;
        let body = |g: i32| model.geom_bodyid()[g as usize] as usize;
        !data.contact().iter().any(|c| {
            let (r1, r2) = (root(c.geom1) == self.robot_root, root(c.geom2) == self.robot_root);
            if r1 == r2 {
                return false;
            }
            let other = if r1 { c.geom2 } else { c.geom1 };
            let floor = model.geom_bodyid()[other as usize] == 0
                && model.geom_type()[other as usize] == mujoco_rs::prelude::MjtGeomBase::mjGEOM_PLANE;
            let allowed =
                self.allowed_bodies.iter().any(|&b| b == body(other) || model.body_rootid()[body(other)] as usize == b);
            !floor && !allowed
        })
    }

    /// Whether the straight joint-space segment from `a` to `b` is free, checked every
    /// `EXTEND` radians.
    pub fn segment_is_free(&self, a: &ArmQ, b: &ArmQ) -> bool {
        let distance = a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        let n = (distance / EXTEND).ceil().max(1.0) as usize;
        (1..=n).all(|k| {
            let t = k as f64 / n as f64;
            let q: Vec<f64> = a.iter().zip(b).map(|(x, y)| x + t * (y - x)).collect();
            self.is_free(&q)
        })
    }
}

/// A collision-free joint path from `start` to `goal` (both included), densified to steps of
/// at most `EXTEND`; None if RRT-Connect finds none.
pub fn plan_arm_path(checker: &CollisionChecker, start: &ArmQ, goal: &ArmQ, rng: &mut ChaCha8Rng) -> Option<Vec<ArmQ>> {
    if !checker.is_free(goal) {
        return None;
    }
    let raw: Vec<ArmQ> = if checker.segment_is_free(start, goal) {
        vec![*start, *goal]
    } else {
        let rng = RefCell::new(rng);
        let sample = || -> Vec<f64> {
            let mut rng = rng.borrow_mut();
            (0..7).map(|i| rng.random_range(panda::Q_MIN[i] + LIMIT_MARGIN..panda::Q_MAX[i] - LIMIT_MARGIN)).collect()
        };
        let path =
            rrt::dual_rrt_connect(start, goal, |q: &[f64]| checker.is_free(q), sample, EXTEND, MAX_TRIES).ok()?;
        path.into_iter().map(|q| std::array::from_fn(|i| q[i])).collect()
    };
    // shortcut: from each kept waypoint jump to the farthest one reachable in a straight line
    let mut kept = vec![raw[0]];
    let mut i = 0;
    while i + 1 < raw.len() {
        let j = (i + 1..raw.len())
            .rev()
            .find(|&j| j == i + 1 || checker.segment_is_free(&raw[i], &raw[j]))
            .unwrap_or(i + 1);
        kept.push(raw[j]);
        i = j;
    }
    Some(densify(&kept))
}

/// The path with intermediate points every [`EXTEND`] radians at most.
pub fn densify(path: &[ArmQ]) -> Vec<ArmQ> {
    let mut out = vec![path[0]];
    for w in path.windows(2) {
        let distance = w[0].iter().zip(&w[1]).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        let n = (distance / EXTEND).ceil().max(1.0) as usize;
        for k in 1..n {
            let t = k as f64 / n as f64;
            out.push(std::array::from_fn(|i| w[0][i] + t * (w[1][i] - w[0][i])));
        }
        out.push(w[1]);
    }
    out
}

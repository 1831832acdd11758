//! Whole-body kinematics and control for the DARKO mobile manipulator.
//!
//! This crate knows nothing of MuJoCo: it takes a configuration and a goal and returns base and
//! joint velocities. It holds the robot's published parameters, an analytic kinematic model, the
//! position-based servoing law, the safety constraints and acceleration limits, the holistic (slack) and reduced QP
//! formulations with their manipulability preferences, and the QP solvers behind one trait.
//!
//! One control tick: from the ready pose, a TCP goal 0.3 m ahead moves the base forward.
//!
//! ```
//! use m4d_controllers::{JointVector, Kinematics, Preset, WholeBodyController, panda};
//! use nalgebra::Translation3;
//!
//! let mut controller = WholeBodyController::from_preset(Preset::RemQp);
//! // base at the origin facing +x, the arm in its ready pose
//! let mut q = JointVector::zeros();
//! for (joint, angle) in panda::READY.iter().enumerate() {
//!     q[3 + joint] = *angle;
//! }
//! let tcp = controller.kinematics().state(&q).ee;
//! let goal = Translation3::new(0.3, 0.0, 0.0) * tcp;
//! let out = controller.tick_to_goal(&q, &goal, &[]);
//! assert!(out.status.is_solved());
//! assert!(out.qdot[0] > 0.0, "the base drives towards the goal");
//! ```

pub mod acceleration;
pub mod benchmark;
pub mod constraints;
pub mod controller;
pub mod darko;
pub(crate) mod error;
pub mod formulation;
pub mod kinematics;
pub mod manipulability;
pub mod panda;
pub(crate) mod qp;
pub mod servo;
pub mod solvers;

pub use controller::{ControlOutput, ControllerConfig, ControllerMemory, PostureTask, Preset, WholeBodyController};
pub use error::ControllerError;
pub use kinematics::{DOF, DarkoKinematics, Jacobian, JointVector, Kinematics, Twist};
pub use qp::{QpProblem, QpSolution, QpSolver, SolveStatus};

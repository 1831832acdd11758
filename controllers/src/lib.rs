//! Whole-body kinematics and control for the DARKO mobile manipulator.
//!
//! This crate knows nothing of MuJoCo: it takes a configuration and a goal and returns base and
//! joint velocities. It holds the robot's published parameters, an analytic kinematic model, the
//! position-based servoing law, the safety constraints and acceleration limits, the holistic (slack) and reduced QP
//! formulations with their manipulability preferences, and the QP solvers behind one trait.

pub mod acceleration;
pub mod benchmark;
pub mod constraints;
pub mod controller;
pub mod darko;
pub mod error;
pub mod formulation;
pub mod kinematics;
pub mod manipulability;
pub mod panda;
pub mod qp;
pub mod servo;
pub mod solvers;

pub use controller::{ControlOutput, ControllerConfig, PostureTask, Preset, WholeBodyController};
pub use error::ControllerError;
pub use kinematics::{DOF, DarkoKinematics, Jacobian, JointVector, Kinematics, Twist};
pub use qp::{QpProblem, QpSolution, QpSolver, SolveStatus};

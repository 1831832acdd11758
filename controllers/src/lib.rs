//! Whole-body kinematics and control for the DARKO mobile manipulator.
//!
//! This crate knows nothing of MuJoCo: it holds the robot's published parameters and, as the
//! controller work lands, the kinematics model and QP formulations that turn end-effector goals
//! into base and joint velocities.

pub mod darko;
pub mod panda;

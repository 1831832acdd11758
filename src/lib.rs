//! The agents that the `m4d` command line and the Python package run by name: the built-in
//! expert and planner, and trained diffusion policies loaded from checkpoint folders.

pub mod agents;
pub mod policy_agent;

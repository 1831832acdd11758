//! The HoMeR baseline (Sundaresan et al. 2025): its point-cloud observation, the rule that
//! switches between its keypose and dense policies, and the agent that runs them. Its
//! whole-body controller is the `diff-ik` controller preset, its keypose network
//! `m4d_policy::nets::keypose` (trained by `m4d_policy::train::keypose`), its dense policy a
//! diffusion policy with the mode scalar, its labels `m4d_policy::dataset::keyposes`.

pub mod agent;
pub mod keyframes;
pub mod point_cloud;
pub mod switching;

pub use agent::{HomerAgent, is_homer_checkpoint};
pub use keyframes::{CLOUD_STRIDE, KeyframeClouds};
pub use point_cloud::{CLOUD_CAMERAS, CLOUD_POINTS, observed_cloud};
pub use switching::{DenseDecision, ModeSwitch};

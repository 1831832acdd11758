//! Parts of the HoMeR baseline (Sundaresan et al. 2025): the rule that switches between its
//! keypose and dense policies. Its whole-body controller is the `diff-ik` controller preset,
//! its keypose network `m4d_policy::nets::keypose`, its input `m4d_env::point_cloud`, its
//! labels `m4d_policy::dataset::keyposes`.

pub mod switching;

pub use switching::{DenseDecision, ModeSwitch};

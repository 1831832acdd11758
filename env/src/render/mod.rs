//! Headless multi-camera rendering: one offscreen OpenGL context per renderer, EGL first and
//! OSMesa as the software fallback, selected by `MUJOCO_GL` like MuJoCo's Python bindings.

mod backend;
mod culling;
mod egl;
mod osmesa;
mod profile;
mod renderer;

pub use backend::{GlBackend, GlContext};
pub use profile::VisualProfile;
pub use renderer::{CameraImage, Renderer};

/// The third-person camera of every scene (like robosuite's agentview): rendered for videos and
/// Gymnasium's `render()` by [`crate::Env::render_view`], never part of an observation.
pub const THIRD_PERSON_CAMERA: &str = "agentview";

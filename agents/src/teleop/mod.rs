//! Teleoperation: devices (keyboard, SpaceMouse, gamepad, script) turn a person's input into a
//! base-frame TCP twist, a gripper target and a camera pan rate each env step; a
//! [`TeleopSession`] executes them through the whole-body controller as `ee_twist` actions and
//! records the episodes in the dataset format, so they train like the expert's.

pub mod command;
#[cfg(feature = "devices")]
pub mod gamepad;
pub mod keyboard;
pub mod script;
pub mod session;
#[cfg(feature = "devices")]
pub mod spacemouse;

pub use command::{GripperToggle, HandInput, TeleopCommand, TeleopEvent, TeleopScale};
pub use keyboard::{KEY_BINDINGS, KeyboardMapper, bindings_help};
pub use script::ScriptDevice;
pub use session::{EpisodeEnd, TeleopSession, TeleopSpec, label_lookahead};

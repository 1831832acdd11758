//! The env crate's error type: one enum with structured variants.

use std::path::PathBuf;

/// Everything that can go wrong in the environment layer.
///
/// Physics blow-ups are not errors: they truncate the episode and are reported in
/// [`crate::Info::truncation`].
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    /// The MJCF file does not exist or cannot be read.
    #[error("cannot read MJCF file {path}: {reason}")]
    MjcfUnreadable {
        /// The file.
        path: PathBuf,
        /// Why it cannot be read.
        reason: String,
    },
    /// MuJoCo rejected the model.
    #[error("MuJoCo could not load {source_name}: {message}")]
    MjcfInvalid {
        /// The model's file or embedded name.
        source_name: String,
        /// MuJoCo's message.
        message: String,
    },
    /// The model lacks an element the robot or a scene needs.
    #[error("{source_name}: missing {kind} named '{name}'")]
    MissingElement {
        /// The model's file or embedded name.
        source_name: String,
        /// The kind of element (body, site, joint, ...).
        kind: &'static str,
        /// The name looked up.
        name: String,
    },
    /// A name (scene, camera, profile, agent, ...) is not one of the valid ones.
    #[error("unknown {kind} '{value}'; valid: {}", valid.join(", "))]
    UnknownName {
        /// What kind of name it is.
        kind: &'static str,
        /// The name given.
        value: String,
        /// The valid names.
        valid: Vec<String>,
    },
    /// An action holds a NaN or infinite value.
    #[error("action field '{field}'[{index}] is {value}, expected a finite number")]
    NonFiniteAction {
        /// The action's field.
        field: &'static str,
        /// The index within the field.
        index: usize,
        /// The value found.
        value: f64,
    },
    /// An action value is finite but unusable.
    #[error("action field '{field}': {reason}")]
    InvalidAction {
        /// The action's field.
        field: &'static str,
        /// Why it is unusable.
        reason: String,
    },
    /// A flat action vector has the wrong length for the action mode.
    #[error("action for mode '{mode}' has {got} values, expected {expected} ({layout})")]
    ActionLength {
        /// The action mode.
        mode: &'static str,
        /// The values given.
        got: usize,
        /// The values the mode takes.
        expected: usize,
        /// The mode's layout.
        layout: &'static str,
    },
    /// A configuration value is out of its valid range.
    #[error("config field '{field}' = {value}: {expected}")]
    InvalidConfig {
        /// The config field.
        field: &'static str,
        /// Its value.
        value: String,
        /// What it must be.
        expected: String,
    },
    /// The controller config (field `controller`) is invalid.
    #[error("config field 'controller': {0}")]
    Controller(#[from] m4d_controllers::ControllerError),
    /// The requested image is empty or larger than the model's offscreen buffer.
    #[error(
        "image size {width}x{height} is out of range: expected 1x1 to {max_width}x{max_height}, the offscreen buffer of the model (<visual><global offwidth offheight>)"
    )]
    ImageSize {
        /// The width asked for (px).
        width: usize,
        /// The height asked for (px).
        height: usize,
        /// The offscreen buffer's width (px).
        max_width: usize,
        /// The offscreen buffer's height (px).
        max_height: usize,
    },
    /// `MUJOCO_GL` names a backend this build does not offer.
    #[error("MUJOCO_GL='{value}' is not supported; valid: egl, osmesa")]
    UnknownGlBackend {
        /// The value of `MUJOCO_GL`.
        value: String,
    },
    /// The OpenGL context could not be created or made current.
    #[error("{backend} rendering is not available: {reason}")]
    GlUnavailable {
        /// The backend (egl or osmesa).
        backend: &'static str,
        /// Why it is not available.
        reason: String,
    },
    /// `step` was called before the first `reset`.
    #[error("step called before reset")]
    StepBeforeReset,
    /// `step` was called after the episode ended.
    #[error("the episode has ended; call reset")]
    EpisodeEnded,
    /// An action of another mode than the env's.
    #[error("action of mode '{sent}' sent to an env in mode '{expects}'")]
    ActionModeMismatch {
        /// The action's mode.
        sent: &'static str,
        /// The env's mode.
        expects: &'static str,
    },
    /// Camera images were asked of an env that does not render.
    #[error("rendering is off in this env (config.render = false)")]
    RenderingOff,
    /// A physics snapshot could not be restored.
    #[error("cannot restore physics state: {reason}")]
    Restore {
        /// What MuJoCo reported.
        reason: String,
    },
    /// The thread that owned an env (in a vector env) is gone.
    #[error("the env's worker thread ended")]
    WorkerEnded,
    /// MuJoCo reported a fatal error (instead of exiting the process).
    #[error("MuJoCo error while {what}: {message}")]
    Mujoco {
        /// What the env was doing.
        what: &'static str,
        /// MuJoCo's message.
        message: String,
    },
    /// A file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A config file does not parse.
    #[error("{}: {reason}", path.display())]
    ConfigFile {
        /// The file.
        path: PathBuf,
        /// The parser's message (line and column included).
        reason: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = EnvError> = std::result::Result<T, E>;

/// The item of `all` whose `name` is `value`, or an [`EnvError::UnknownName`] listing the valid
/// names.
pub(crate) fn parse_named<T: Copy>(
    kind: &'static str,
    value: &str,
    all: &[T],
    name: impl Fn(T) -> &'static str,
) -> Result<T> {
    all.iter().copied().find(|item| name(*item) == value).ok_or_else(|| EnvError::UnknownName {
        kind,
        value: value.to_owned(),
        valid: all.iter().map(|item| name(*item).to_owned()).collect(),
    })
}

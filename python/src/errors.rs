//! The Python exception tree: every error of the Rust layers arrives as a subclass of
//! `m4diffuser.M4DError`, with the Rust message.

use m4d_agents::AgentError;
use m4d_env::EnvError;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(m4diffuser, M4DError, PyException, "Base class of every m4diffuser error.");
pyo3::create_exception!(m4diffuser, ConfigError, M4DError, "An invalid configuration, name or file.");
pyo3::create_exception!(m4diffuser, RenderError, M4DError, "The OpenGL backend is unavailable or failed.");
pyo3::create_exception!(
    m4diffuser,
    EpisodeError,
    M4DError,
    "A call out of order: step before reset, or after the episode ended."
);

/// `ActionError` derives from both `M4DError` and `ValueError`, so that a bad action can be
/// caught either way; it is defined in Python (see `m4diffuser/errors.py`) and fetched here.
fn action_error(py: Python<'_>, message: String) -> PyErr {
    match py.import("m4diffuser.errors").and_then(|m| m.getattr("ActionError")) {
        Ok(class) => PyErr::from_type(class.cast_into().expect("a class"), message),
        Err(_) => PyValueError::new_err(message),
    }
}

/// The Python class an error arrives as.
#[derive(Clone, Copy)]
enum Kind {
    Action,
    Render,
    Episode,
    Config,
}

/// The class of an env error.
fn kind_of(error: &EnvError) -> Kind {
    match error {
        EnvError::NonFiniteAction { .. } | EnvError::ActionLength { .. } | EnvError::InvalidAction { .. } => {
            Kind::Action
        }
        EnvError::GlUnavailable { .. } | EnvError::ImageSize { .. } | EnvError::UnknownGlBackend { .. } => Kind::Render,
        EnvError::StepBeforeReset
        | EnvError::EpisodeEnded
        | EnvError::ActionModeMismatch { .. }
        | EnvError::RenderingOff
        | EnvError::Restore { .. }
        | EnvError::WorkerEnded
        | EnvError::Mujoco { .. } => Kind::Episode,
        EnvError::MjcfUnreadable { .. }
        | EnvError::MjcfInvalid { .. }
        | EnvError::MissingElement { .. }
        | EnvError::UnknownName { .. }
        | EnvError::InvalidConfig { .. }
        | EnvError::Controller(_)
        | EnvError::Io { .. }
        | EnvError::ConfigFile { .. } => Kind::Config,
    }
}

/// An exception of class `kind` with `message`.
fn raise(py: Python<'_>, kind: Kind, message: String) -> PyErr {
    match kind {
        Kind::Action => action_error(py, message),
        Kind::Render => RenderError::new_err(message),
        Kind::Episode => EpisodeError::new_err(message),
        Kind::Config => ConfigError::new_err(message),
    }
}

/// The Python exception for an env error.
pub fn to_py(py: Python<'_>, error: EnvError) -> PyErr {
    raise(py, kind_of(&error), error.to_string())
}

/// The Python exception for an agents error: an env error as [`to_py`] maps it, a failed
/// episode by what failed in it (with the episode named in the message), a failed worker as
/// an `EpisodeError`, everything else (names, options, checkpoints, folders, files) as a
/// `ConfigError`.
pub fn agent_to_py(py: Python<'_>, error: AgentError) -> PyErr {
    let mut cause = &error;
    while let AgentError::Episode { source, .. } = cause {
        cause = source;
    }
    let kind = match cause {
        AgentError::Env(env) => kind_of(env),
        AgentError::Worker(_) => Kind::Episode,
        _ => Kind::Config,
    };
    raise(py, kind, error.to_string())
}

/// Registers the exception classes on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("M4DError", py.get_type::<M4DError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("RenderError", py.get_type::<RenderError>())?;
    m.add("EpisodeError", py.get_type::<EpisodeError>())?;
    Ok(())
}

//! The controllers crate's error type.

/// What the controllers reject.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControllerError {
    /// A config field is out of its range.
    #[error("{field} = {value}: expected {expected}")]
    InvalidConfig {
        /// The field, as the config spells it (`icn.gain`, `servo.max_linear`, ...).
        field: String,
        /// The value given.
        value: String,
        /// The valid range.
        expected: &'static str,
    },
    /// A preset name is not one of the presets.
    #[error("unknown controller '{name}'; valid: {}", valid.join(", "))]
    UnknownPreset {
        /// The name given.
        name: String,
        /// The preset names.
        valid: Vec<&'static str>,
    },
    /// A QP problem is malformed: a matrix of the wrong shape, a value not finite, crossed
    /// bounds.
    #[error("QP {part}: {problem}")]
    InvalidProblem {
        /// The part of the problem (`hessian`, `bounds of x[3]`, ...).
        part: String,
        /// What is wrong with it.
        problem: String,
    },
}

impl ControllerError {
    /// An [`ControllerError::InvalidConfig`] of `field`.
    pub fn config(field: impl Into<String>, value: impl std::fmt::Display, expected: &'static str) -> Self {
        ControllerError::InvalidConfig { field: field.into(), value: value.to_string(), expected }
    }
}

//! Errors returned by the core: every failure is a value, never a panic.

use std::fmt;

#[derive(Debug, Clone, PartialEq)]
pub enum CoreError {
    /// An input array or parameter is malformed; the message names it.
    Input(String),
    /// The step produced a non-finite state (the state is left as before the step).
    NonFinite(String),
}

impl fmt::Display for CoreError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CoreError::Input(m) => write!(f, "invalid input: {m}"),
            CoreError::NonFinite(m) => write!(f, "non-finite state: {m}"),
        }
    }
}

impl std::error::Error for CoreError {}

pub(crate) fn input<T>(msg: impl Into<String>) -> Result<T, CoreError> {
    Err(CoreError::Input(msg.into()))
}

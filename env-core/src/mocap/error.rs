//! The one error type of the mocap parsers and of [`super::Motion`]'s checked operations.

use std::fmt;

/// A malformed file, or an invalid argument to a motion operation.
///
/// `source` names the file (or the shipped clip, or `"<string>"` for in-memory text), `line` is the
/// 1-based line for the line-oriented formats (BVH, ASF, AMC) and `None` where the format has no
/// useful lines (JSON errors carry serde's own line/column in the message).
#[derive(Clone, Debug, PartialEq)]
pub struct MocapError {
    pub source: String,
    pub line: Option<usize>,
    pub message: String,
}

impl MocapError {
    pub fn new(source: &str, line: Option<usize>, message: impl Into<String>) -> Self {
        MocapError {
            source: source.to_string(),
            line,
            message: message.into(),
        }
    }

    pub fn at(source: &str, line: usize, message: impl Into<String>) -> Self {
        Self::new(source, Some(line), message)
    }

    /// An invalid argument to a [`super::Motion`] operation; `source` is the parameter name.
    pub fn argument(param: &str, message: impl Into<String>) -> Self {
        MocapError {
            source: String::new(),
            line: None,
            message: format!("invalid {param}: {}", message.into()),
        }
    }
}

impl fmt::Display for MocapError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.source.is_empty(), self.line) {
            (true, _) => write!(f, "{}", self.message),
            (false, Some(line)) => write!(f, "{}:{line}: {}", self.source, self.message),
            (false, None) => write!(f, "{}: {}", self.source, self.message),
        }
    }
}

impl std::error::Error for MocapError {}

//! The errors of the renderer: bad frame sizes, bad scene or camera parameters, and I/O.

use std::fmt;

/// Largest accepted width or height of a frame, in pixels.
pub const MAX_SIDE: usize = 8192;

/// What the renderer refuses, with the parameter named and what is allowed.
#[derive(Debug)]
pub enum RenderError {
    /// A frame dimension outside `1..=MAX_SIDE`.
    InvalidSize { param: &'static str, value: usize },
    /// A scene or camera parameter that is not finite, not positive, or otherwise out of range.
    InvalidParameter { param: String, reason: String },
    /// A buffer whose length does not match the frame it is said to hold.
    BufferLength { expected: usize, got: usize },
    /// Writing a file failed.
    Io(std::io::Error),
}

impl RenderError {
    pub(crate) fn param(param: impl Into<String>, reason: impl Into<String>) -> Self {
        RenderError::InvalidParameter {
            param: param.into(),
            reason: reason.into(),
        }
    }
}

impl fmt::Display for RenderError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RenderError::InvalidSize { param, value } => write!(
                f,
                "{param} must be between 1 and {MAX_SIDE} pixels, got {value}"
            ),
            RenderError::InvalidParameter { param, reason } => write!(f, "{param} {reason}"),
            RenderError::BufferLength { expected, got } => write!(
                f,
                "rgb buffer must hold height*width*3 = {expected} bytes, got {got}"
            ),
            RenderError::Io(e) => write!(f, "could not write the image: {e}"),
        }
    }
}

impl std::error::Error for RenderError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            RenderError::Io(e) => Some(e),
            _ => None,
        }
    }
}

impl From<std::io::Error> for RenderError {
    fn from(e: std::io::Error) -> Self {
        RenderError::Io(e)
    }
}

/// Checks a frame size: each side in `1..=MAX_SIDE`.
pub(crate) fn check_size(width: usize, height: usize) -> Result<(), RenderError> {
    for (param, value) in [("width", width), ("height", height)] {
        if value == 0 || value > MAX_SIDE {
            return Err(RenderError::InvalidSize { param, value });
        }
    }
    Ok(())
}

//! Errors of URDF loading and model queries; each names the element or argument at fault.

use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub enum ModelError {
    /// The file could not be read.
    Io {
        path: String,
        reason: String,
    },
    /// The text is not well-formed XML, or has no `<robot>` root.
    Xml {
        reason: String,
    },
    /// A required attribute or child element is absent.
    Missing {
        element: String,
        what: String,
    },
    /// An attribute does not parse or is out of its domain.
    InvalidValue {
        element: String,
        attribute: String,
        value: String,
        expected: String,
    },
    DuplicateName {
        kind: &'static str,
        name: String,
    },
    UnknownJointType {
        joint: String,
        kind: String,
    },
    /// A joint refers to a link that is not declared.
    MissingLink {
        joint: String,
        link: String,
    },
    /// The link graph is not a tree: a link with two parents, no root, several roots, or a cycle.
    NotATree {
        reason: String,
    },
    /// An `<inertial>` with a non-positive mass or a rotational inertia that is not positive definite.
    Inertia {
        link: String,
        reason: String,
    },
    /// A query named a link that the model does not have.
    UnknownLink {
        name: String,
    },
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelError::Io { path, reason } => write!(f, "cannot read URDF {path:?}: {reason}"),
            ModelError::Xml { reason } => write!(f, "invalid URDF XML: {reason}"),
            ModelError::Missing { element, what } => write!(f, "{element}: missing {what}"),
            ModelError::InvalidValue {
                element,
                attribute,
                value,
                expected,
            } => write!(
                f,
                "{element}: attribute {attribute}={value:?} is invalid; expected {expected}"
            ),
            ModelError::DuplicateName { kind, name } => {
                write!(f, "duplicate {kind} name {name:?}")
            }
            ModelError::UnknownJointType { joint, kind } => write!(
                f,
                "joint {joint:?}: unknown type {kind:?}; supported: revolute, continuous, prismatic, fixed, \
                 spherical (expanded to three revolutes)"
            ),
            ModelError::MissingLink { joint, link } => {
                write!(f, "joint {joint:?} refers to missing link {link:?}")
            }
            ModelError::NotATree { reason } => {
                write!(f, "the links do not form a tree: {reason}")
            }
            ModelError::Inertia { link, reason } => {
                write!(f, "link {link:?}: invalid <inertial>: {reason}")
            }
            ModelError::UnknownLink { name } => write!(f, "unknown link {name:?}"),
        }
    }
}

impl std::error::Error for ModelError {}
